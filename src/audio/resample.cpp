#include "src/audio/resample.h"

extern "C" {
#include <libavutil/channel_layout.h>
#include <libavutil/samplefmt.h>
#include <libswresample/swresample.h>
}

#include "src/core/av_error.h"
#include "src/core/error.h"

namespace posetalk {

std::vector<float> resampleMono(const std::vector<float>& samples, int fromRate, int toRate) {
  POSETALK_CHECK(fromRate > 0 && toRate > 0);
  if (fromRate == toRate || samples.empty()) return samples;
  AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
  SwrContext* swr = nullptr;
  int rc = swr_alloc_set_opts2(&swr, &mono, AV_SAMPLE_FMT_FLT, toRate, &mono, AV_SAMPLE_FMT_FLT, fromRate, 0, nullptr);
  if (rc >= 0) rc = swr_init(swr);
  if (rc < 0) {
    swr_free(&swr);
    fail("resampling {} Hz to {} Hz: {}", fromRate, toRate, avError(rc));
  }
  std::vector<float> out(size_t(swr_get_out_samples(swr, int(samples.size()))) + 64);
  auto* dst = reinterpret_cast<uint8_t*>(out.data());
  const auto* src = reinterpret_cast<const uint8_t*>(samples.data());
  int got = swr_convert(swr, &dst, int(out.size()), &src, int(samples.size()));
  size_t total = got > 0 ? size_t(got) : 0;
  while (got > 0) {  // flush the filter's delay line
    if (out.size() - total < 256) out.resize(out.size() + 4096);
    dst = reinterpret_cast<uint8_t*>(out.data() + total);
    got = swr_convert(swr, &dst, int(out.size() - total), nullptr, 0);
    if (got > 0) total += size_t(got);
  }
  swr_free(&swr);
  if (got < 0) fail("resampling {} Hz to {} Hz: {}", fromRate, toRate, avError(got));
  // The length the rate change implies, so durations stay exact.
  out.resize(size_t((int64_t(samples.size()) * toRate + fromRate / 2) / fromRate));
  return out;
}

}  // namespace posetalk
