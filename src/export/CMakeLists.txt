# export: a take's motion out to the tools animators use: glTF 2.0 (tinygltf),
# Live Link Face CSV, OBJ and PLY sequences, OpenFace CSV and Deep3DFaceRecon
# 257-vectors (docs/exports.md). Never links torch.
find_package(TinyGLTF REQUIRED)
# stb_image_write: the .glb's PNG texture (the library tinygltf itself uses).
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
add_library(posetalk_export take.cpp gltf_export.cpp live_link_csv.cpp obj_sequence.cpp tracker_exports.cpp
            motion_exports.cpp)
target_link_libraries(posetalk_export PUBLIC posetalk_face posetalk_core
                      PRIVATE TinyGLTF::TinyGLTF PkgConfig::STB posetalk_warnings)
