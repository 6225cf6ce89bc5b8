// libFuzzer main for one format; the work is fuzz_targets.h's gltf().
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posetalk::fuzz::gltf(data, size);
  return 0;
}
