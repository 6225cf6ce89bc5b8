// tinygltf and stb_image compiled into fuzz_gltf from the headers the
// importer is built against. Debian ships both as shared libraries built
// without the fuzz build's instrumentation, so without this the fuzzer would
// see no coverage in, and the sanitizers would not check, the parsers that
// meet a hostile file first. The executable's definitions take precedence
// over libtinygltf.so's and libstb.so's (ELF symbol interposition).
#define TINYGLTF_IMPLEMENTATION
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <tiny_gltf.h>
