// Writes float PCM as a 16-bit PCM WAV file (the sample speech, test signals).
#pragma once

#include <string>
#include <vector>

namespace posetalk {

// `samples` are interleaved, in [-1, 1] (clipped). The file appears at `path`
// only when complete (AtomicOutput).
void writeWav16(const std::string& path, const std::vector<float>& samples, int sampleRate,
                int channels);

}  // namespace posetalk
