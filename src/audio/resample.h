// Sample-rate conversion of a whole mono signal held in memory (espeak-ng's
// 22.05 kHz speech to the 16 kHz analysis rate), with libswresample's
// default filter: the same conversion the decoder applies to files.
#pragma once

#include <vector>

namespace posetalk {

std::vector<float> resampleMono(const std::vector<float>& samples, int fromRate, int toRate);

}  // namespace posetalk
