find_package(ZLIB REQUIRED)  # inflating the start of compressed .mat elements (mat_reader.cpp)
find_package(TinyGLTF REQUIRED)  # glTF 2.0 avatars (gltf_importer.cpp)
find_package(TBB REQUIRED)  # the built-in head's modes and texture made in parallel (builtin_head.cpp)
# face: morphable models (Eq. 2), the head pose convention, importers, and
# posetalk's own model file.
add_library(posetalk_face head_pose.cpp morphable_model.cpp model_file.cpp obj_reader.cpp
            ict_importer.cpp builtin_head.cpp bfm_importer.cpp mat_reader.cpp arkit_blendshapes.cpp
            gltf_importer.cpp)
target_link_libraries(posetalk_face PUBLIC posetalk_core Eigen3::Eigen
                      PRIVATE nlohmann_json::nlohmann_json PkgConfig::MATIO ZLIB::ZLIB TinyGLTF::TinyGLTF TBB::tbb posetalk_warnings)
