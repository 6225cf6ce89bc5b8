#include "src/pipeline/mux.h"

#include <cmath>
#include <vector>

#include "src/audio/audio_decoder.h"
#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/video/av_sync.h"

namespace posetalk {

MuxResult runMux(const MuxJob& job) {
  Mp4WriterSettings settings;
  settings.fps = parseFrameRate(job.encoding.fps);
  settings.crf = job.encoding.crf;
  settings.preset = job.encoding.preset;
  settings.encoderThreads = job.encoding.encoderThreads;
  settings.audioBitrate = job.encoding.audioBitrateKbps * 1000;
  settings.width = job.width;
  settings.height = job.height;
  validateEncoderSettings(settings);

  // The sound track keeps the file's own rate (and stereo), not the 16 kHz
  // mono the models listen to.
  AudioDecoder audio(job.audioPath, kMp4SoundTrack);
  settings.audioSampleRate = audio.outputFormat().sampleRate;
  settings.audioChannels = audio.outputFormat().channels;

  Mp4Writer writer(job.outputPath, settings);
  const double estimate = audio.info().durationSeconds;
  ProgressBar progress(job.progressLabel,
                       estimate > 0 ? int64_t(std::ceil(estimate * settings.fps.value())) : 0,
                       "frames", !job.progressLabel.empty());
  SyncedWriteStats stats = writeSynchronized(
      writer, [&](float* buf, size_t n) { return audio.read(buf, n); }, job.frameAt,
      [&](int64_t done) { progress.update(done); });
  if (job.beforeFinish) job.beforeFinish();
  writer.finish();
  progress.finish();

  MuxResult result;
  result.frames = stats.frames;
  result.audioSeconds = double(stats.audioFrames) / settings.audioSampleRate;
  result.videoSeconds = double(stats.frames) / settings.fps.value();
  return result;
}

TemporarySoundTrack::TemporarySoundTrack(const std::string& audioPath, const EncodingOptions& encoding) {
  MuxJob job;
  job.audioPath = audioPath;
  job.outputPath = file_.path();
  job.width = job.height = 16;
  job.encoding = encoding;
  job.encoding.preset = "ultrafast";  // the picture is thrown away; the AAC does not depend on it
  const std::vector<uint8_t> black(16 * 16 * 3, 0);
  job.frameAt = [&](int64_t) { return black.data(); };
  try {
    runMux(job);
  } catch (const Error& e) {
    // The writer names its target as -o; this one is not the user's.
    const std::string what = e.what(), asOutput = "-o " + file_.path();
    if (what.rfind(asOutput, 0) == 0) fail("the temporary sound track {}{}", file_.path(), what.substr(asOutput.size()));
    throw;
  }
}

}  // namespace posetalk
