// posetalk's own morphable-model file (.ptm): loads in milliseconds.
//
// Layout, little-endian:
//   "PTMODEL\0" | u32 version | u32 json bytes | JSON metadata |
//   zero padding to 16 bytes | arrays in the order the JSON lists them
//   ("arrays": [{name, type, count}...]) each padded to 16 bytes |
//   u64 FNV-1a hash of everything before it.
// The JSON records the format version, names, sizes and provenance
// ("source"); a file from another version, truncated or altered, is an Error
// naming the file and what is wrong. Arrays a reader does not know are
// skipped and arrays a file lacks are empty, so an optional array (the
// per-vertex "gloss") needs no new version: older files load without it.
#pragma once

#include <string>

#include "src/face/morphable_model.h"

namespace posetalk {

constexpr uint32_t kModelFileVersion = 1;

void saveModel(const MorphableModel& model, const std::string& path);
MorphableModel loadModel(const std::string& path);
// "builtin" (the generated head), a .ptm file, or a glTF 2.0 avatar (.glb,
// .gltf: gltf_importer.h).
MorphableModel loadModelNamed(const std::string& name);

}  // namespace posetalk
