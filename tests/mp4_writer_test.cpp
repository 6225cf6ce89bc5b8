// Mp4Writer and writeSynchronized: H.264 + AAC in MP4 with +faststart, video
// and audio durations equal within a frame at any length, odd sizes, colours,
// atomic output, and the same bytes every time.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "src/audio/audio_decoder.h"
#include "src/core/error.h"
#include "src/video/av_sync.h"
#include "src/video/mp4_writer.h"
#include "src/video/video_reader.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

using test::ScratchDir;

Mp4WriterSettings smallSettings(int width, int height, FrameRate fps, int rate) {
  Mp4WriterSettings s;
  s.width = width;
  s.height = height;
  s.fps = fps;
  s.preset = "ultrafast";
  s.audioSampleRate = rate;
  s.audioChannels = 1;
  return s;
}

// Writes `audioFrames` samples of a tone with frames in lockstep; returns the stats.
SyncedWriteStats writeTone(const std::string& path, const Mp4WriterSettings& s,
                           int64_t audioFrames) {
  Mp4Writer writer(path, s);
  std::vector<uint8_t> rgb(size_t(s.width) * size_t(s.height) * 3);
  int64_t given = 0;
  auto readAudio = [&](float* out, size_t max) {
    size_t n = size_t(std::min<int64_t>(int64_t(max), audioFrames - given));
    for (size_t k = 0; k < n; ++k) {
      out[k] = 0.5f * float(std::sin(2 * M_PI * 440.0 * double(given + int64_t(k)) / s.audioSampleRate));
    }
    given += int64_t(n);
    return n;
  };
  auto frameAt = [&](int64_t i) {
    std::fill(rgb.begin(), rgb.end(), uint8_t(i * 7));
    return rgb.data();
  };
  SyncedWriteStats stats = writeSynchronized(writer, readAudio, frameAt);
  writer.finish();
  return stats;
}

struct LengthCase {
  const char* name;
  FrameRate fps;
  int64_t frames;  // of video wanted; the audio is a fraction of a frame shorter
};

void PrintTo(const LengthCase& c, std::ostream* os) { *os << c.name; }

class DurationTest : public ::testing::TestWithParam<LengthCase> {};

TEST_P(DurationTest, VideoAndAudioAgreeWithinOneFrame) {
  const LengthCase& c = GetParam();
  ScratchDir dir;
  const std::string path = dir / "out.mp4";
  const int rate = 16000;
  // Audio that ends 40% into the last frame: the video must still cover it.
  const double seconds = (double(c.frames) - 0.6) / c.fps.value();
  const auto audioFrames = int64_t(std::llround(seconds * rate));
  SyncedWriteStats stats = writeTone(path, smallSettings(32, 32, c.fps, rate), audioFrames);
  EXPECT_EQ(stats.frames, c.frames);
  EXPECT_EQ(stats.audioFrames, audioFrames);

  test::MediaProbe p = test::probe(path);
  ASSERT_EQ(p.streams.size(), 2u);
  const test::StreamProbe* v = p.find("video");
  const test::StreamProbe* a = p.find("audio");
  ASSERT_TRUE(v && a);
  EXPECT_EQ(v->codec, "h264");
  EXPECT_EQ(v->pixelFormat, "yuv420p");
  EXPECT_EQ(a->codec, "aac");
  const double frame = 1.0 / c.fps.value();
  EXPECT_NEAR(v->durationSeconds, double(c.frames) * frame, 1e-6);
  EXPECT_NEAR(a->durationSeconds, seconds, frame);
  EXPECT_NEAR(v->durationSeconds, a->durationSeconds, frame);
  // Read back, the sound is as long as what was written (AAC's priming is trimmed).
  std::vector<float> back = AudioDecoder::decodeAll(path);
  EXPECT_NEAR(double(back.size()) / rate, seconds, frame);
}

INSTANTIATE_TEST_SUITE_P(
    Lengths, DurationTest,
    ::testing::Values(LengthCase{"one_frame", {30, 1}, 1}, LengthCase{"two_frames", {30, 1}, 2},
                      LengthCase{"one_second_and_a_frame", {30, 1}, 31},
                      LengthCase{"ten_seconds_ntsc", {30000, 1001}, 300},
                      LengthCase{"one_minute_25fps", {25, 1}, 1500},
                      LengthCase{"ten_minutes", {30, 1}, 18000}),
    [](const auto& p) { return std::string(p.param.name); });

// A/V sync by content, not by durations: clicks in the sound at the times of
// frames 15, 46 and 77, and only those frames white. Read back, both streams
// start at 0, each click is heard within 2 ms of its frame's time, and the
// white frames are those frames (at 25 fps with a 44.1 kHz sound, whose
// frame boundaries never fall on a sample, and at 30 fps with 48 kHz).
TEST(Mp4Writer, AClickLandsOnItsFrame) {
  for (const auto& [fps, rate] : {std::pair<FrameRate, int>{{30, 1}, 48000}, {{25, 1}, 44100}}) {
    ScratchDir dir;
    const std::string path = dir / "clicks.mp4";
    const std::vector<int64_t> clicks = {15, 46, 77};
    const int64_t frames = 100;
    const int64_t samples = frames * rate * fps.den / fps.num;
    auto clickSample = [&](int64_t frame) { return frame * rate * fps.den / fps.num; };  // exact here
    Mp4WriterSettings s = smallSettings(64, 64, fps, rate);
    Mp4Writer writer(path, s);
    int64_t given = 0;
    auto readAudio = [&](float* out, size_t max) {
      const size_t n = size_t(std::min<int64_t>(int64_t(max), samples - given));
      for (size_t k = 0; k < n; ++k) {
        const int64_t at = given + int64_t(k);
        bool on = false;
        for (int64_t c : clicks) on = on || (at >= clickSample(c) && at < clickSample(c) + rate / 1000);  // 1 ms
        out[k] = on ? 0.9f : 0.0f;
      }
      given += int64_t(n);
      return n;
    };
    std::vector<uint8_t> black(64 * 64 * 3, 0), white(64 * 64 * 3, 255);
    auto frameAt = [&](int64_t i) {
      return std::find(clicks.begin(), clicks.end(), i) != clicks.end() ? white.data() : black.data();
    };
    writeSynchronized(writer, readAudio, frameAt);
    writer.finish();

    const test::MediaProbe p = test::probe(path);
    ASSERT_TRUE(p.find("video") && p.find("audio"));
    EXPECT_DOUBLE_EQ(p.find("video")->startSeconds, 0.0);
    EXPECT_NEAR(p.find("audio")->startSeconds, 0.0, 1e-9) << "the AAC priming is an edit, not a delay";
    // Heard: the first sample of each burst well above AAC's ringing.
    const std::vector<float> sound = AudioDecoder::decodeAll(path, {rate, 1});
    std::vector<double> heard;
    for (size_t i = 0; i < sound.size(); ++i) {
      if (std::fabs(sound[i]) > 0.45f && (heard.empty() || double(i) / rate > heard.back() + 0.1)) {
        heard.push_back(double(i) / rate);
      }
    }
    ASSERT_EQ(heard.size(), clicks.size());
    for (size_t k = 0; k < clicks.size(); ++k) {
      EXPECT_NEAR(heard[k], double(clicks[k]) / fps.value(), 0.002) << "click " << k << " at " << fps.value() << " fps";
    }
    // Seen: frame i in presentation order is the i-th decoded.
    VideoReader video(path);
    std::vector<int64_t> seen;
    std::vector<uint8_t> rgb;
    for (int64_t i = 0; video.next(rgb); ++i) {
      if (rgb[3 * (32 * 64 + 32)] > 128) seen.push_back(i);
    }
    EXPECT_EQ(seen, clicks);
  }
}

TEST(Mp4Writer, IndexIsAtTheFront) {
  ScratchDir dir;
  writeTone(dir / "out.mp4", smallSettings(32, 32, {30, 1}, 16000), 16000);
  std::vector<std::string> boxes = test::mp4TopLevelBoxes(dir / "out.mp4");
  auto moov = std::find(boxes.begin(), boxes.end(), "moov");
  auto mdat = std::find(boxes.begin(), boxes.end(), "mdat");
  ASSERT_NE(moov, boxes.end());
  ASSERT_NE(mdat, boxes.end());
  EXPECT_LT(moov, mdat) << "+faststart: moov must precede mdat";
}

TEST(Mp4Writer, OddSizesArePaddedToEvenAndKeepTheirColour) {
  ScratchDir dir;
  const std::string path = dir / "odd.mp4";
  Mp4WriterSettings s = smallSettings(63, 47, {30, 1}, 16000);
  s.crf = 10;
  {
    Mp4Writer writer(path, s);
    std::vector<uint8_t> rgb(63 * 47 * 3);
    for (size_t i = 0; i < rgb.size(); i += 3) rgb[i] = 200, rgb[i + 1] = 60, rgb[i + 2] = 30;
    std::vector<float> silence(16000 / 30, 0.0f);
    for (int i = 0; i < 10; ++i) {
      writer.writeFrame(rgb.data(), 63 * 3);
      writer.writeAudio(silence.data(), silence.size());
    }
    writer.finish();
  }
  test::MediaProbe p = test::probe(path);
  const test::StreamProbe* v = p.find("video");
  ASSERT_TRUE(v);
  EXPECT_EQ(v->width, 64);
  EXPECT_EQ(v->height, 48);
  // Decode frame 5 back to RGB (as BT.709 limited range, as tagged).
  const std::string raw = dir / "frame.rgb";
  test::ffmpeg("-i " + test::quote(path) +
               " -vf 'select=eq(n\\,5),scale=in_color_matrix=bt709:in_range=tv,format=rgb24'"
               " -frames:v 1 -f rawvideo " + test::quote(raw));
  std::string px = test::readFile(raw);
  ASSERT_EQ(px.size(), 64u * 48 * 3);
  for (size_t at : {size_t(0), size_t(64 * 24 + 32), size_t(64 * 48 - 1)}) {  // corner, centre, padded corner
    EXPECT_NEAR(uint8_t(px[at * 3]), 200, 6) << at;
    EXPECT_NEAR(uint8_t(px[at * 3 + 1]), 60, 6) << at;
    EXPECT_NEAR(uint8_t(px[at * 3 + 2]), 30, 6) << at;
  }
}

TEST(Mp4Writer, NothingAppearsUnlessFinished) {
  ScratchDir dir;
  {
    Mp4Writer writer(dir / "out.mp4", smallSettings(32, 32, {30, 1}, 16000));
    std::vector<uint8_t> rgb(32 * 32 * 3, 128);
    for (int i = 0; i < 30; ++i) writer.writeFrame(rgb.data(), 32 * 3);
    // A failure here (an exception) destroys the writer without finish().
  }
  EXPECT_TRUE(dir.list().empty()) << "left: " << (dir.list().empty() ? "" : dir.list()[0]);
}

TEST(Mp4Writer, SameInputSameBytes) {
  ScratchDir dir;
  Mp4WriterSettings s = smallSettings(48, 32, {30, 1}, 16000);
  writeTone(dir / "a.mp4", s, 40000);
  writeTone(dir / "b.mp4", s, 40000);
  const std::string a = test::readFile(dir / "a.mp4"), b = test::readFile(dir / "b.mp4");
  EXPECT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "two runs of the same input differ";
}

TEST(FrameRate, ParsesCommonForms) {
  EXPECT_EQ(parseFrameRate("30").num, 30);
  FrameRate ntsc = parseFrameRate("30000/1001");
  EXPECT_EQ(ntsc.num, 30000);
  EXPECT_EQ(ntsc.den, 1001);
  EXPECT_NEAR(parseFrameRate("29.97").value(), 29.97, 1e-3);
  EXPECT_THROW(parseFrameRate("fast"), Error);
  EXPECT_THROW(parseFrameRate("0"), Error);
  EXPECT_THROW(parseFrameRate("-30"), Error);
}

}  // namespace
}  // namespace posetalk
