// AudioDecoder: every format users bring decodes to 16 kHz mono with the
// right length and pitch; long files stream.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <utility>
#include <cmath>

#include "src/audio/audio_decoder.h"
#include "src/audio/wav_writer.h"
#include "src/core/error.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

using test::ScratchDir;

struct FormatCase {
  const char* name;
  const char* file;     // output name; its extension picks the container
  const char* encode;   // ffmpeg output options
  int rate;             // of the generated tone
  int channels;
  double pitchTolerance;  // Hz
};

// Inputs are made by FFmpeg's own encoders from a 2 s, 440 Hz tone.
const FormatCase kFormats[] = {
    {"wav_u8_8k", "t.wav", "-c:a pcm_u8", 8000, 1, 0.5},
    {"wav_s16_11k", "t.wav", "-c:a pcm_s16le", 11025, 1, 0.5},
    {"wav_s16_stereo_44k", "t.wav", "-c:a pcm_s16le -ac 2", 44100, 2, 0.5},
    {"wav_s24_96k", "t.wav", "-c:a pcm_s24le", 96000, 1, 0.5},
    {"wav_s32_192k", "t.wav", "-c:a pcm_s32le", 192000, 1, 0.5},
    {"wav_f32_48k", "t.wav", "-c:a pcm_f32le", 48000, 1, 0.5},
    {"wav_f64_22k", "t.wav", "-c:a pcm_f64le", 22050, 1, 0.5},
    {"flac", "t.flac", "-c:a flac", 44100, 1, 0.5},
    {"mp3", "t.mp3", "-c:a libmp3lame -b:a 128k", 44100, 2, 1.0},
    {"ogg_vorbis", "t.ogg", "-c:a libvorbis -q:a 4", 44100, 2, 1.0},
    {"ogg_opus", "t.opus", "-c:a libopus -b:a 64k", 48000, 1, 1.0},
    {"m4a_aac", "t.m4a", "-c:a aac -b:a 128k", 44100, 2, 1.0},
};

void PrintTo(const FormatCase& c, std::ostream* os) { *os << c.name; }

class FormatTest : public ::testing::TestWithParam<FormatCase> {};

TEST_P(FormatTest, DecodesToSixteenKilohertzMonoWithLengthAndPitch) {
  const FormatCase& c = GetParam();
  ScratchDir dir;
  const std::string file = dir / c.file;
  test::ffmpeg("-f lavfi -i sine=frequency=440:sample_rate=" + std::to_string(c.rate) +
               ":duration=2 -ac " + std::to_string(c.channels) + " " + c.encode + " " +
               test::quote(file));
  AudioDecoder decoder(file);
  EXPECT_EQ(decoder.info().channels, c.channels);
  EXPECT_EQ(decoder.info().sampleRate, c.rate);
  std::vector<float> pcm = AudioDecoder::decodeAll(file);
  // Lossy codecs' encoder delay and padding are undone by FFmpeg (LAME tag,
  // Opus pre-skip, MP4 edit list): the length is the tone's within a few ms.
  EXPECT_NEAR(double(pcm.size()) / kAnalysisSampleRate, 2.0, 0.03) << c.name;
  EXPECT_NEAR(test::measureFrequency(pcm, kAnalysisSampleRate), 440.0, c.pitchTolerance) << c.name;
  const float peak = *std::max_element(pcm.begin(), pcm.end());
  EXPECT_GT(peak, 0.05f);
  EXPECT_LE(peak, 1.0f);
}

INSTANTIATE_TEST_SUITE_P(AllFormats, FormatTest, ::testing::ValuesIn(kFormats),
                         [](const auto& p) { return std::string(p.param.name); });

// The sound track of a video file, in each container users have.
class VideoContainerTest : public ::testing::TestWithParam<const char*> {};

TEST_P(VideoContainerTest, DecodesTheAudioTrack) {
  ScratchDir dir;
  const std::string file = dir / (std::string("clip.") + GetParam());
  const std::string audioCodec = std::string(GetParam()) == "mkv" ? "libopus" : "aac";
  test::ffmpeg("-f lavfi -i testsrc=size=64x48:rate=25:duration=2 -f lavfi -i "
               "sine=frequency=440:sample_rate=48000:duration=2 -c:v libx264 -preset ultrafast "
               "-pix_fmt yuv420p -c:a " + audioCodec + " -shortest " + test::quote(file));
  std::vector<float> pcm = AudioDecoder::decodeAll(file);
  EXPECT_NEAR(double(pcm.size()) / kAnalysisSampleRate, 2.0, 0.05);
  EXPECT_NEAR(test::measureFrequency(pcm, kAnalysisSampleRate), 440.0, 1.0);
}

INSTANTIATE_TEST_SUITE_P(Containers, VideoContainerTest, ::testing::Values("mp4", "mkv", "mov"));

TEST(AudioDecoder, StereoOutputKeepsChannelsApart) {
  ScratchDir dir;
  const std::string file = dir / "lr.wav";
  test::ffmpeg("-f lavfi -i sine=frequency=440:sample_rate=44100:duration=1 -f lavfi -i "
               "sine=frequency=660:sample_rate=44100:duration=1 -filter_complex "
               "\"[0:a][1:a]amerge=inputs=2\" -c:a pcm_s16le " + test::quote(file));
  AudioFormat stereo{48000, 2};
  std::vector<float> pcm = AudioDecoder::decodeAll(file, stereo);
  EXPECT_NEAR(double(pcm.size()) / 2 / 48000, 1.0, 0.01);
  EXPECT_NEAR(test::measureFrequency(pcm, 48000, 2, 0), 440.0, 0.5);
  EXPECT_NEAR(test::measureFrequency(pcm, 48000, 2, 1), 660.0, 0.5);
}

TEST(AudioDecoder, DownmixAveragesChannelsWithoutClipping) {
  ScratchDir dir;
  const std::string file = dir / "loud.wav";
  // The same full-scale square wave in both channels: a summing downmix would reach 2.0.
  std::vector<float> loud;
  for (int i = 0; i < 16000; ++i) {
    float v = (i / 20) % 2 ? 1.0f : -1.0f;
    loud.push_back(v);
    loud.push_back(v);
  }
  writeWav16(file, loud, 16000, 2);
  std::vector<float> mono = AudioDecoder::decodeAll(file);
  const float peak = *std::max_element(mono.begin(), mono.end());
  EXPECT_GT(peak, 0.9f);
  EXPECT_LE(peak, 1.01f);
}

TEST(AudioDecoder, ChunkSizeDoesNotChangeTheSamples) {
  ScratchDir dir;
  const std::string file = dir / "t.flac";
  test::ffmpeg("-f lavfi -i sine=frequency=300:sample_rate=44100:duration=1 -c:a flac " +
               test::quote(file));
  std::vector<float> whole = AudioDecoder::decodeAll(file);
  AudioDecoder decoder(file);
  std::vector<float> bySample;
  float s;
  while (decoder.read(&s, 1) == 1) bySample.push_back(s);
  EXPECT_EQ(bySample, whole);
  EXPECT_EQ(decoder.framesRead(), int64_t(whole.size()));
}

long maxRssKiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

TEST(AudioDecoder, AnHourStreamsInBoundedMemory) {
  ScratchDir dir;
  const std::string file = dir / "hour.wav";
  // One hour at 8 kHz, 16-bit: 57.6 MB on disk; 230 MB as 16 kHz float.
  test::ffmpeg("-f lavfi -i sine=frequency=440:sample_rate=8000:duration=3600 -c:a pcm_s16le " +
               test::quote(file));
  const long before = maxRssKiB();
  AudioDecoder decoder(file);
  std::vector<float> chunk(16000);
  int64_t total = 0;
  while (size_t n = decoder.read(chunk.data(), chunk.size())) total += int64_t(n);
  const long grewMiB = (maxRssKiB() - before) / 1024;
  EXPECT_EQ(total, int64_t(3600) * kAnalysisSampleRate);
  EXPECT_LT(grewMiB, 32) << "decoding an hour held " << grewMiB << " MiB";
}

TEST(AudioDecoder, Mp4FormatKeepsAacRatesAndStereo) {
  AudioInfo info;
  info.sampleRate = 44100;
  info.channels = 6;
  EXPECT_EQ(AudioDecoder::mp4FormatFor(info).sampleRate, 44100);
  EXPECT_EQ(AudioDecoder::mp4FormatFor(info).channels, 2);
  info.sampleRate = 192000;
  info.channels = 1;
  EXPECT_EQ(AudioDecoder::mp4FormatFor(info).sampleRate, 48000);
  EXPECT_EQ(AudioDecoder::mp4FormatFor(info).channels, 1);
}

TEST(AudioDecoder, BadInputsNameTheFile) {
  ScratchDir dir;
  auto expectError = [](const std::string& path, const std::string& words) {
    try {
      AudioDecoder decoder(path);
      ADD_FAILURE() << path << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  expectError(dir / "missing.wav", "no such file");
  expectError(dir.path(), "is a folder");
  writeWav16(dir / "silent.wav", {}, 16000, 1);
  expectError(dir / "silent.wav", "no audio samples");
}

}  // namespace
}  // namespace posetalk

#include "src/audio/speech_features.h"

namespace posetalk {
namespace {

// Features of 16 kHz samples through the streaming extractor, pushed in `chunk`s.
std::vector<SpeechFeatureFrame> featuresOf(const std::vector<float>& pcm, int num, int den, size_t chunk) {
  SpeechFeatureExtractor x(num, den);
  std::vector<SpeechFeatureFrame> frames;
  SpeechFeatureFrame f;
  for (size_t i = 0; i < pcm.size(); i += chunk) {
    x.push(pcm.data() + i, std::min(chunk, pcm.size() - i));
    while (x.next(f)) frames.push_back(f);
  }
  x.finish();
  while (x.next(f)) frames.push_back(f);
  return frames;
}

TEST(SpeechFeatures, FrameIIsCentredAtIOverFpsForAnyRate) {
  // Silence with a 10 ms burst at 1.0 s: the loudest frame is the one at 1.0 s.
  std::vector<float> pcm(16000 * 2 + 123, 0.0f);
  for (int k = -80; k < 80; ++k) pcm[size_t(16000 + k)] = (k % 2 ? 0.8f : -0.8f);
  for (auto [num, den] : {std::pair{30, 1}, {25, 1}, {30000, 1001}, {60, 1}}) {
    const double fps = double(num) / den;
    const auto frames = featuresOf(pcm, num, den, 1000);
    EXPECT_EQ(frames.size(), size_t(std::ceil(double(pcm.size()) / 16000 * fps))) << fps;
    size_t loudest = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
      if (frames[i][26] > frames[loudest][26]) loudest = i;
    }
    EXPECT_EQ(loudest, size_t(std::lround(1.0 * fps))) << fps;
  }
}

TEST(SpeechFeatures, PitchAndVoicing) {
  std::vector<float> tone(16000), noise(16000);
  uint32_t state = 12345;
  for (size_t i = 0; i < tone.size(); ++i) {
    tone[i] = 0.5f * float(std::sin(2 * M_PI * 200.0 * double(i) / 16000));
    state = state * 1664525u + 1013904223u;
    noise[i] = float(int32_t(state) / 2147483648.0) * 0.5f;
  }
  const auto t = featuresOf(tone, 30, 1, 4096), n = featuresOf(noise, 30, 1, 4096);
  const float semitones200 = float(12.0 * std::log2(2.0));
  for (size_t i = 5; i < 25; ++i) {
    EXPECT_NEAR(t[i][27], semitones200, 0.2f) << i;  // F0 200 Hz
    EXPECT_GT(t[i][28], 0.8f);
    EXPECT_LT(n[i][28], 0.6f);
  }
  // Louder is a larger log energy and c0.
  std::vector<float> quiet(tone);
  for (float& s : quiet) s *= 0.1f;
  const auto q = featuresOf(quiet, 30, 1, 4096);
  EXPECT_NEAR(t[10][26] - q[10][26], 20.0f, 0.1f);  // dB
  EXPECT_GT(t[10][0], q[10][0]);
}

TEST(SpeechFeatures, ChunkingDoesNotChangeThem) {
  std::vector<float> pcm(20000);
  for (size_t i = 0; i < pcm.size(); ++i) pcm[i] = 0.3f * float(std::sin(0.01 * double(i) * double(i % 97)));
  const auto a = featuresOf(pcm, 30, 1, 1), b = featuresOf(pcm, 30, 1, 7777);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << i;
}

TEST(SpeechFeatures, PrecomputedFeaturesAreResampled) {
  NpyArray ramp;  // 50 fps, value = time in seconds
  ramp.shape = {100, 2};
  for (size_t i = 0; i < 100; ++i) ramp.data.insert(ramp.data.end(), {float(i) / 50.0f, 1.0f});
  NpyArray r = resampleFeatures(ramp, 50, 30);
  ASSERT_EQ(r.rows(), 60u);
  for (size_t i = 0; i < 59; ++i) EXPECT_NEAR(r.data[2 * i], float(i) / 30.0f, 1e-5) << i;
}

}  // namespace
}  // namespace posetalk
