#include "src/pipeline/mux.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "src/audio/audio_decoder.h"
#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/input_file.h"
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
  int64_t total = estimate > 0 ? int64_t(std::ceil(estimate * settings.fps.value())) : 0;
  if (job.frames.end != INT64_MAX || job.frames.first > 0) {
    total = std::max<int64_t>(0, std::min(total, job.frames.end) - job.frames.first);
  }
  ProgressBar progress(job.progressLabel, total, "frames", !job.progressLabel.empty());
  SyncedWriteStats stats = writeSynchronized(
      writer, [&](float* buf, size_t n) { return audio.read(buf, n); }, job.frameAt,
      [&](int64_t done) { progress.update(done); }, job.frames);
  if (stats.frames == 0 && job.frames.first > 0) {
    // The range starts after the sound ends: say how long the timeline is.
    const int64_t samples = audio.framesRead(), per = int64_t(settings.audioSampleRate) * settings.fps.den;
    failUsage("--frames {}: the speech has frames 1-{} ({:.2f} s)", job.frames.first + 1,
              (samples * settings.fps.num + per - 1) / per, double(samples) / settings.audioSampleRate);
  }
  if (job.beforeFinish) job.beforeFinish();
  writer.finish();
  progress.finish();

  MuxResult result;
  result.frames = stats.frames;
  result.audioSeconds = double(stats.audioFrames) / settings.audioSampleRate;
  result.videoSeconds = double(stats.frames) / settings.fps.value();
  return result;
}

MuxResult concatenateVideos(const ConcatJob& job) {
  if (job.parts.empty()) failUsage("--concat: give the MP4s to join, in order");
  // Every part is checked before anything is written.
  std::vector<std::unique_ptr<EncodedVideoReader>> parts;
  for (const std::string& path : job.parts) {
    requireRegularFile(path, "MP4", "--concat");
    auto reader = std::make_unique<EncodedVideoReader>(path);
    if (!parts.empty()) {
      const EncodedVideoReader& first = *parts.front();
      if (reader->parameterSets() != first.parameterSets() || reader->width() != first.width() ||
          reader->height() != first.height()) {
        fail("--concat {}: not encoded like {} (other H.264 parameters: size, --crf, --preset or --encoder-threads); "
             "make every part with the same settings",
             path, first.path());
      }
      if (reader->fps().num != first.fps().num || reader->fps().den != first.fps().den) {
        fail("--concat {}: {}/{} fps, but {} has {}/{}", path, reader->fps().num, reader->fps().den, first.path(),
             first.fps().num, first.fps().den);
      }
    }
    if (!reader->next() || !reader->keyframe()) fail("--concat {}: does not start with a keyframe", path);
    parts.push_back(std::move(reader));
  }
  const EncodedVideoReader& first = *parts.front();
  Mp4WriterSettings settings;
  settings.copyVideoFrom = &first;
  settings.fps = first.fps();
  settings.audioBitrate = job.audioBitrateKbps * 1000;
  // The sound: one decoder over the given speech, or one per part in turn.
  auto audio = std::make_unique<AudioDecoder>(job.audioPath.empty() ? job.parts.front() : job.audioPath, kMp4SoundTrack);
  const AudioFormat format = audio->outputFormat();
  settings.audioSampleRate = format.sampleRate;
  settings.audioChannels = format.channels;
  Mp4Writer writer(job.outputPath, settings);

  const int64_t rate = format.sampleRate, num = settings.fps.num, den = settings.fps.den;
  auto startOf = [&](int64_t i) { return (i * rate * den + num - 1) / num; };  // as writeSynchronized cuts
  std::vector<float> buffer(4096 * size_t(format.channels));
  int64_t written = 0;  // audio samples written
  // Writes the sound up to sample `until`; a part's sound ends where its
  // frames' share does (padded with silence if its AAC comes up short).
  auto writeAudioUpTo = [&](int64_t until, bool pad) {
    while (written < until) {
      const size_t want = size_t(std::min<int64_t>(4096, until - written));
      size_t got = audio->read(buffer.data(), want);
      if (got == 0) {
        if (!pad) return;
        got = want;
        std::fill(buffer.begin(), buffer.begin() + std::ptrdiff_t(got * size_t(format.channels)), 0.0f);
      }
      writer.writeAudio(buffer.data(), got);
      written += int64_t(got);
    }
  };
  ProgressBar progress(job.progressLabel, int64_t(parts.size()), "parts", !job.progressLabel.empty());
  int64_t frames = 0;
  for (size_t k = 0; k < parts.size(); ++k) {
    const bool ownSound = job.audioPath.empty();
    // A part's own sound starts at the timeline's sample startOf(its first frame): where the last part's ended.
    if (ownSound && k > 0) audio = std::make_unique<AudioDecoder>(job.parts[k], format);
    const int64_t partStart = frames;  // the part's frames are numbered from here on
    do {
      writer.writeVideoPacket(*parts[k], partStart);
      ++frames;
      // The sound up to this frame's end; within a part that comes up short, silence. The
      // last frame of all may end after the sound, as in a video made in one run.
      writeAudioUpTo(startOf(frames), ownSound && k + 1 < parts.size());
    } while (parts[k]->next());
    progress.update(int64_t(k + 1));
  }
  writer.finish();
  progress.finish();
  MuxResult result;
  result.frames = frames;
  result.audioSeconds = double(written) / double(rate);
  result.videoSeconds = double(frames) * den / num;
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
