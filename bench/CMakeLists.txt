# Benchmarks: programs that print ratios against a reference measured in the
# same run (these machines are noisy); never run by ctest.
add_executable(bench_mux bench_mux.cpp)
target_compile_definitions(bench_mux PRIVATE POSETALK_BIN="$<TARGET_FILE:posetalk>")
target_link_libraries(bench_mux PRIVATE posetalk_audio OpenImageIO::OpenImageIO posetalk_warnings)
add_dependencies(bench_mux posetalk)

add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE posetalk_app_support posetalk_face posetalk_renderer posetalk_core
                      posetalk_warnings)

pkg_check_modules(BENCH_FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
add_executable(bench_dataset bench_dataset.cpp)
target_link_libraries(bench_dataset PRIVATE posetalk_data posetalk_audio posetalk_face posetalk_core PkgConfig::BENCH_FFTW3F
                      posetalk_warnings)

# The plain LibTorch references of the learned models' benchmarks: the one
# translation unit of bench/ that includes torch (~16 s and 1 GB to compile).
find_package(Torch REQUIRED)
add_library(bench_plain_reference STATIC plain_reference.cpp)
target_link_libraries(bench_plain_reference PUBLIC posetalk_core PRIVATE ${TORCH_LIBRARIES} posetalk_warnings)

add_executable(bench_motion bench_motion.cpp)
target_compile_definitions(bench_motion PRIVATE POSETALK_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
target_link_libraries(bench_motion PRIVATE bench_plain_reference posetalk_motion posetalk_data posetalk_audio posetalk_face
                      posetalk_core posetalk_warnings)

add_executable(bench_vid2vid bench_vid2vid.cpp)
target_link_libraries(bench_vid2vid PRIVATE bench_plain_reference posetalk_vid2vid posetalk_app_support posetalk_core
                      posetalk_warnings)

add_executable(bench_features bench_features.cpp)
target_link_libraries(bench_features PRIVATE posetalk_data posetalk_audio posetalk_core posetalk_warnings)

add_executable(bench_human_motion bench_human_motion.cpp)
target_compile_definitions(bench_human_motion PRIVATE POSETALK_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
target_link_libraries(bench_human_motion PRIVATE posetalk_motion posetalk_data posetalk_audio posetalk_core
                      posetalk_warnings)

add_executable(bench_synth bench_synth.cpp)
target_compile_definitions(bench_synth PRIVATE POSETALK_BIN="$<TARGET_FILE:posetalk>"
                           POSETALK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_synth PRIVATE posetalk_warnings)
add_dependencies(bench_synth posetalk)

add_executable(bench_data_parallel bench_data_parallel.cpp)
target_compile_definitions(bench_data_parallel PRIVATE POSETALK_BIN="$<TARGET_FILE:posetalk>")
target_link_libraries(bench_data_parallel PRIVATE posetalk_warnings)
add_dependencies(bench_data_parallel posetalk)
