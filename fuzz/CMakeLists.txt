# libFuzzer targets for every file format posetalk reads (scripts/fuzz.sh
# builds and runs them). Configured only with -DPOSETALK_FUZZ=ON and clang,
# which builds the whole tree with AddressSanitizer, UndefinedBehaviorSanitizer
# and libFuzzer's coverage instrumentation (top-level CMakeLists.txt).
set(targets npy pose_csv ptm model_header deep3d_mat scene gltf)
# model_info.cpp is part of the posetalk binary, not of a library.
add_library(fuzz_readers STATIC ${PROJECT_SOURCE_DIR}/src/app/model_info.cpp)
target_link_libraries(fuzz_readers PUBLIC posetalk_core posetalk_face posetalk_data posetalk_renderer nlohmann_json::nlohmann_json)
foreach(t IN LISTS targets)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${t} PRIVATE fuzz_readers)
endforeach()
# The glTF importer's parsers instrumented too (tinygltf_impl.cpp says why).
find_package(TinyGLTF REQUIRED)
find_path(STB_IMAGE_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)
add_library(fuzz_tinygltf OBJECT tinygltf_impl.cpp)
target_include_directories(fuzz_tinygltf PRIVATE ${STB_IMAGE_INCLUDE_DIR})
target_link_libraries(fuzz_tinygltf PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
# Line tables are enough for a report's stack; full debug info of nlohmann's
# templates costs CI a fifth more compile time.
target_compile_options(fuzz_tinygltf PRIVATE -gline-tables-only)
target_link_libraries(fuzz_gltf PRIVATE fuzz_tinygltf)

# Writes the seed corpora in fuzz/corpus (committed; run again after a format changes).
add_executable(fuzz_make_seeds make_seeds.cpp)
# The glTF seeds' PNG: stb_image_write, from fuzz_tinygltf.
target_link_libraries(fuzz_make_seeds PRIVATE posetalk_face posetalk_data PkgConfig::MATIO nlohmann_json::nlohmann_json fuzz_tinygltf)
target_include_directories(fuzz_make_seeds PRIVATE ${STB_IMAGE_INCLUDE_DIR})
target_compile_definitions(fuzz_make_seeds PRIVATE POSETALK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
