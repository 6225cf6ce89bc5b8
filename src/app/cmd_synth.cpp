// posetalk synth: speech -> motion -> frames -> MP4, streaming.
//
// The renderer (issue 3) and the learned motion (issue 5) are not built yet.
// Until they are, synth writes the MP4 of the speech with frames that show
// what the pipeline hears: the 16 kHz analysis signal's waveform and loudness.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <vector>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/audio/audio_decoder.h"
#include "src/audio/wav_writer.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/data/speech_synthesizer.h"

namespace posetalk {
namespace {

// A temporary WAV for speech synthesized from text, removed when done.
class TemporarySpeechFile {
 public:
  explicit TemporarySpeechFile(const std::string& text) {
    Speech speech = synthesizeSpeech(text);
    std::string dir = std::filesystem::temp_directory_path().string();
    std::string tmpl = dir + "/posetalk-speech-XXXXXX.wav";
    int fd = mkstemps(tmpl.data(), 4);
    if (fd < 0) fail("cannot create a temporary file in {}", dir);
    close(fd);
    path_ = tmpl;
    writeWav16(path_, speech.samples, speech.sampleRate, 1);
  }
  ~TemporarySpeechFile() {
    if (!path_.empty()) unlink(path_.c_str());
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Draws the last 0.25 s of the analysis signal as a waveform, and the
// loudness of the frame's own 1/fps seconds as a bar.
class WaveformFrames {
 public:
  WaveformFrames(const std::string& audioPath, int width, int height, FrameRate fps)
      : audio_(audioPath), width_(width), height_(height), fps_(fps),
        rgb_(size_t(width) * size_t(height) * 3) {}

  const uint8_t* frame(int64_t i) {
    const int64_t end = ((i + 1) * kAnalysisSampleRate * fps_.den + fps_.num - 1) / fps_.num;
    float buf[1024];
    while (consumed_ < end) {
      size_t n = audio_.read(buf, size_t(std::min<int64_t>(1024, end - consumed_)));
      if (n == 0) break;
      window_.insert(window_.end(), buf, buf + n);
      consumed_ += int64_t(n);
    }
    const size_t keep = kAnalysisSampleRate / 4;
    while (window_.size() > keep) window_.pop_front();
    draw(size_t(std::ceil(kAnalysisSampleRate / fps_.value())));
    return rgb_.data();
  }

 private:
  void fill(int x0, int y0, int x1, int y1, uint8_t r, uint8_t g, uint8_t b) {
    x0 = std::max(x0, 0), y0 = std::max(y0, 0);
    x1 = std::min(x1, width_), y1 = std::min(y1, height_);
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        uint8_t* p = &rgb_[(size_t(y) * size_t(width_) + size_t(x)) * 3];
        p[0] = r, p[1] = g, p[2] = b;
      }
    }
  }

  void draw(size_t frameSamples) {
    fill(0, 0, width_, height_, 28, 32, 38);
    const int mid = height_ / 2;
    const size_t n = window_.size();
    for (int x = 0; x < width_ && n > 0; ++x) {
      size_t a = n * size_t(x) / size_t(width_), b = std::max(a + 1, n * size_t(x + 1) / size_t(width_));
      float lo = 0, hi = 0;
      for (size_t k = a; k < std::min(b, n); ++k) lo = std::min(lo, window_[k]), hi = std::max(hi, window_[k]);
      int y0 = mid - int(hi * float(height_) * 0.4f), y1 = mid - int(lo * float(height_) * 0.4f) + 1;
      fill(x, y0, x + 1, y1, 200, 210, 225);
    }
    double energy = 0;
    const size_t m = std::min(frameSamples, n);
    for (size_t k = n - m; k < n; ++k) energy += double(window_[k]) * window_[k];
    const double db = 10.0 * std::log10(energy / double(std::max<size_t>(m, 1)) + 1e-10);
    const double level = std::clamp((db + 60.0) / 60.0, 0.0, 1.0);  // -60 dBFS .. 0 dBFS
    const int barHeight = std::max(4, height_ / 24);
    fill(0, height_ - barHeight, int(level * width_), height_, 235, 150, 60);
  }

  AudioDecoder audio_;
  int width_, height_;
  FrameRate fps_;
  std::vector<uint8_t> rgb_;
  std::deque<float> window_;
  int64_t consumed_ = 0;
};

}  // namespace

void addSynthCommand(CLI::App& app) {
  struct Options {
    std::string audio, text, output;
    int width = 512, height = 512;
    EncodingOptions encoding;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "synth",
      "Speech in, talking-head MP4 out: audio -> head motion -> frames -> MP4, streamed.\n"
      "Without --audio it speaks the bundled sample speech (made with espeak-ng).\n"
      "Not built yet: the renderer (issue 3) and the learned motion (issue 5). Until then\n"
      "the frames show the waveform and loudness of the 16 kHz signal the models will hear.");
  auto* audio = cmd->add_option("--audio", o->audio, "Any audio or video file FFmpeg reads");
  cmd->add_option("--text", o->text, "Speak this text with espeak-ng instead of an audio file")
      ->excludes(audio);
  cmd->add_option("-o,--output", o->output, "The MP4 to write")->required();
  cmd->add_option("--width", o->width, "Frame width in pixels")->check(CLI::Range(16, 8192))->capture_default_str();
  cmd->add_option("--height", o->height, "Frame height in pixels")->check(CLI::Range(16, 8192))->capture_default_str();
  addEncodingOptions(*cmd, o->encoding);

  cmd->callback([o] {
    applyGlobalOptions();
    std::unique_ptr<TemporarySpeechFile> speech;
    std::string audioPath = o->audio;
    if (audioPath.empty()) {
      speech = std::make_unique<TemporarySpeechFile>(o->text.empty() ? sampleSpeechText() : o->text);
      audioPath = speech->path();
    }
    FrameRate fps = parseFrameRate(o->encoding.fps);
    WaveformFrames frames(audioPath, o->width, o->height, fps);
    MuxJob job;
    job.audioPath = audioPath;
    job.outputPath = o->output;
    job.width = o->width;
    job.height = o->height;
    job.encoding = o->encoding;
    job.progressLabel = "synth";
    job.frameAt = [&](int64_t i) { return frames.frame(i); };
    MuxResult r = runMux(job);
    if (!ProgressBar::quiet()) {
      std::fprintf(stderr,
                   "wrote %s: %lld frames, %.3f s (renderer not built yet: frames show the "
                   "speech's waveform)\n",
                   o->output.c_str(), static_cast<long long>(r.frames), r.videoSeconds);
    }
  });
}

}  // namespace posetalk
