#include "src/audio/wav_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "src/core/atomic_output.h"
#include "src/core/error.h"

namespace posetalk {
namespace {

void put16(std::vector<unsigned char>& b, uint32_t v) {
  b.push_back(v & 0xff);
  b.push_back((v >> 8) & 0xff);
}
void put32(std::vector<unsigned char>& b, uint32_t v) {
  put16(b, v & 0xffff);
  put16(b, v >> 16);
}
void tag(std::vector<unsigned char>& b, const char* t) { b.insert(b.end(), t, t + 4); }

}  // namespace

void writeWav16(const std::string& path, const std::vector<float>& samples, int sampleRate,
                int channels) {
  POSETALK_CHECK(channels > 0 && sampleRate > 0);
  const auto dataBytes = static_cast<uint32_t>(samples.size() * 2);
  std::vector<unsigned char> b;
  b.reserve(44 + dataBytes);
  tag(b, "RIFF");
  put32(b, 36 + dataBytes);
  tag(b, "WAVE");
  tag(b, "fmt ");
  put32(b, 16);
  put16(b, 1);  // PCM
  put16(b, uint32_t(channels));
  put32(b, uint32_t(sampleRate));
  put32(b, uint32_t(sampleRate * channels * 2));
  put16(b, uint32_t(channels * 2));
  put16(b, 16);
  tag(b, "data");
  put32(b, dataBytes);
  for (float s : samples) {
    auto v = static_cast<int32_t>(std::lrint(std::clamp(s, -1.0f, 1.0f) * 32767.0f));
    put16(b, static_cast<uint32_t>(v) & 0xffff);
  }
  writeFileAtomically(path, std::string(b.begin(), b.end()));
}

}  // namespace posetalk
