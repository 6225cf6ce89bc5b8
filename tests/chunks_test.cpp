// synth --frames and mux --concat (issue 18 item 2): chunks of one timeline,
// joined without re-encoding, give the video one run makes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "src/audio/audio_decoder.h"
#include "src/video/video_reader.h"
#include "tests/test_support.h"

namespace posetalk::test {
namespace {

namespace fs = std::filesystem;

const char* kSmall = " -D camera.width=64 -D camera.height=64 -D samples=1";

std::vector<std::vector<uint8_t>> decodeFrames(const std::string& path) {
  VideoReader video(path);
  std::vector<std::vector<uint8_t>> frames;
  for (std::vector<uint8_t> rgb; video.next(rgb);) frames.push_back(rgb);
  return frames;
}

std::vector<float> decodeSound(const std::string& path) {
  AudioDecoder audio(path, AudioFormat{16000, 1});
  std::vector<float> all, buf(4096);
  for (size_t n; (n = audio.read(buf.data(), buf.size())) > 0;) all.insert(all.end(), buf.begin(), buf.begin() + long(n));
  return all;
}

// The lag (in samples, within +-max) at which b best matches a.
int bestLag(const std::vector<float>& a, const std::vector<float>& b, int max) {
  int best = 0;
  double bestScore = -1e300;
  for (int lag = -max; lag <= max; lag += 8) {
    double score = 0;
    for (size_t i = size_t(max); i + size_t(max) < std::min(a.size(), b.size()); i += 4) score += double(a[i]) * b[size_t(long(i) + lag)];
    if (score > bestScore) bestScore = score, best = lag;
  }
  return best;
}

class Chunks : public ::testing::Test {
 protected:
  void SetUp() override {
    // A chirp, so any shift of the sound shows in the correlation.
    ffmpeg("-f lavfi -i \"aevalsrc=0.5*sin(2*PI*(200+300*t)*t):s=44100:d=3.5\" " + quote(dir / "speech.wav"));
    speech = dir / "speech.wav";
  }
  std::string synth(const std::string& extra, const std::string& out) {
    const CommandResult r = posetalk("-q synth --audio " + quote(speech) + " -o " + quote(dir / out) + kSmall + extra);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return dir / out;
  }
  ScratchDir dir;
  std::string speech;
};

TEST_F(Chunks, LosslessChunksJoinIntoTheOneRunVideoFrameForFrameAndSampleForSample) {
  const std::string lossless = " --crf 0 --preset ultrafast";
  const std::string one = synth(lossless, "one.mp4");
  const std::string a = synth(lossless + " --frames 1-40", "a.mp4"), b = synth(lossless + " --frames 41-80", "b.mp4"),
                    c = synth(lossless + " --frames 81-", "c.mp4");
  EXPECT_EQ(decodeFrames(a).size(), 40u);
  const std::string joined = dir / "joined.mp4", withSpeech = dir / "with-speech.mp4";
  CommandResult r = posetalk("-q mux --concat " + quote(a) + " " + quote(b) + " " + quote(c) + " -o " + quote(joined));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = posetalk("-q mux --concat " + quote(a) + " " + quote(b) + " " + quote(c) + " --audio " + quote(speech) + " -o " +
               quote(withSpeech));
  ASSERT_EQ(r.exitCode, 0) << r.err;

  const auto frames = decodeFrames(one);
  ASSERT_EQ(frames.size(), 105u);  // 3.5 s at 30 fps
  EXPECT_TRUE(decodeFrames(joined) == frames);
  EXPECT_TRUE(decodeFrames(withSpeech) == frames);
  // From the speech, the sound is the one run's exactly; from the parts'
  // own sound (AAC decoded and encoded again) the same length and in sync.
  const std::vector<float> sound = decodeSound(one);
  EXPECT_TRUE(decodeSound(withSpeech) == sound);
  const std::vector<float> own = decodeSound(joined);
  EXPECT_NEAR(double(own.size()), double(sound.size()), 16000.0 / 30);
  EXPECT_LE(std::abs(bestLag(sound, own, 800)), 16) << "samples at 16 kHz";
  const MediaProbe p = probe(joined), q = probe(one);
  EXPECT_NEAR(p.find("video")->durationSeconds, q.find("video")->durationSeconds, 1e-6);
  EXPECT_NEAR(p.find("audio")->durationSeconds, q.find("audio")->durationSeconds, 1.0 / 30);
}

TEST_F(Chunks, DefaultEncodedChunksJoinWithinTheEncodersNoise) {
  const std::string one = synth("", "one.mp4");
  const std::string a = synth(" --frames 1-52", "a.mp4"), b = synth(" --frames 53-", "b.mp4");
  const std::string joined = dir / "joined.mp4";
  const CommandResult r =
      posetalk("-q mux --concat " + quote(a) + " " + quote(b) + " --audio " + quote(speech) + " -o " + quote(joined));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto x = decodeFrames(one), y = decodeFrames(joined);
  ASSERT_EQ(x.size(), y.size());
  double worst = 1e9;
  for (size_t f = 0; f < x.size(); ++f) {
    double se = 0;
    for (size_t i = 0; i < x[f].size(); ++i) se += (double(x[f][i]) - y[f][i]) * (double(x[f][i]) - y[f][i]);
    const double mse = se / double(x[f].size());
    worst = std::min(worst, mse == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse));
  }
  EXPECT_GE(worst, 35.0) << "the worst frame's PSNR (dB) against the one-run video";
}

TEST_F(Chunks, BadRangesAndPartsAreOneLine) {
  for (const char* bad : {"0-3", "5-2", "x", "1-2-3"}) {
    const CommandResult r = posetalk("synth --audio " + quote(speech) + " --frames " + bad + " -o " + quote(dir / "x.mp4"));
    EXPECT_EQ(r.exitCode, 2) << bad;
    ASSERT_EQ(r.errLines().size(), 1u) << r.err;
    EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
  }
  CommandResult r = posetalk("synth --audio " + quote(speech) + " --frames 200-300 -o " + quote(dir / "x.mp4") + kSmall);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("the speech has frames 1-105"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.mp4"));

  const std::string a = synth(" --frames 1-10", "a.mp4"), lossless = synth(" --frames 11-20 --crf 0", "b.mp4");
  r = posetalk("mux --concat " + quote(a) + " " + quote(lossless) + " -o " + quote(dir / "j.mp4"));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("not encoded like"), std::string::npos) << r.err;
  r = posetalk("mux --concat " + quote(a) + " " + quote(dir / "missing.mp4") + " -o " + quote(dir / "j.mp4"));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("missing.mp4: no such MP4"), std::string::npos) << r.err;
  r = posetalk("mux --concat " + quote(a) + " " + quote(speech) + " -o " + quote(dir / "j.mp4"));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("has no video stream"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "j.mp4"));
}

}  // namespace
}  // namespace posetalk::test
