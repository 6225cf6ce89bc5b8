# One GoogleTest binary per area, each test run by ctest as its own process.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(posetalk_test_support STATIC test_support.cpp)
target_compile_definitions(posetalk_test_support PUBLIC POSETALK_BIN="$<TARGET_FILE:posetalk>")
target_link_libraries(posetalk_test_support PUBLIC GTest::gtest PkgConfig::FFMPEG
                      OpenImageIO::OpenImageIO PRIVATE posetalk_warnings)
add_dependencies(posetalk_test_support posetalk)

# ctest's bound on one test (it catches hangs); scripts/check-sanitizers.sh
# widens it, since under ASan and UBSan the longest tests ran past 600 s.
set(POSETALK_TEST_TIMEOUT 600 CACHE STRING "Seconds ctest allows one test")
function(posetalk_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE posetalk_test_support posetalk_audio posetalk_video
                        posetalk_data posetalk_face posetalk_renderer posetalk_app_support posetalk_core GTest::gtest_main posetalk_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${POSETALK_TEST_TIMEOUT})
endfunction()

posetalk_test(core_test core_test.cpp)
posetalk_test(audio_test audio_decoder_test.cpp phonetic_features_test.cpp)
posetalk_test(video_test mp4_writer_test.cpp av_sync_test.cpp)
posetalk_test(cli_test cli_test.cpp newcomer_test.cpp usage_errors_test.cpp thread_counts_test.cpp batch_test.cpp chunks_test.cpp)
target_compile_definitions(cli_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The README's "Using it" section, top to bottom on a fresh clone: about 5
# minutes on 2 cores (half of it scripts/evaluate-human-speech.sh), so a longer timeout.
add_executable(readme_test readme_test.cpp)
target_link_libraries(readme_test PRIVATE posetalk_test_support GTest::gtest_main posetalk_warnings)
target_compile_definitions(readme_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(readme_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1500)
posetalk_test(face_test face_test.cpp)
posetalk_test(data_test data_test.cpp)
posetalk_test(dataset_test dataset_test.cpp)
target_link_libraries(dataset_test PRIVATE posetalk_eval PkgConfig::MATIO)
posetalk_test(motion_test motion_test.cpp)
target_link_libraries(motion_test PRIVATE posetalk_motion posetalk_eval posetalk_figures)
posetalk_test(renderer_test renderer_test.cpp)
target_compile_definitions(renderer_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
posetalk_test(golden_test golden_test.cpp)
target_compile_definitions(golden_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           POSETALK_BINARY_DIR="${CMAKE_BINARY_DIR}")
target_compile_definitions(face_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(face_test PRIVATE PkgConfig::MATIO)
posetalk_test(figures_test figures_test.cpp)
target_link_libraries(figures_test PRIVATE posetalk_figures OpenImageIO::OpenImageIO)
posetalk_test(vid2vid_test vid2vid_test.cpp)
find_package(Torch REQUIRED)
target_link_libraries(vid2vid_test PRIVATE posetalk_vid2vid ${TORCH_LIBRARIES})
target_compile_definitions(vid2vid_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
posetalk_test(video_eval_test video_eval_test.cpp)
target_link_libraries(video_eval_test PRIVATE posetalk_video_eval)
target_compile_definitions(video_eval_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Exports and glTF avatars in (docs/exports.md): read back with tinygltf, judged by the Khronos
# glTF-Validator (node + npm's gltf-validator, from scripts/install-deps.sh).
posetalk_test(export_test export_test.cpp avatar_test.cpp)
find_package(TinyGLTF REQUIRED)
target_link_libraries(export_test PRIVATE TinyGLTF::TinyGLTF)
target_compile_definitions(export_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The fuzz targets' committed corpora through the normal build, and every
# target fuzzed for 30 s under ASan+UBSan (scripts/fuzz.sh: a clang build of
# the readers in the build folder, then 7 x 30 s; about 9.5 minutes on 2
# cores, of which glTF's 80 s: 45 s compiling tinygltf and stb_image
# instrumented, 30 s fuzzing).
posetalk_test(fuzz_corpus_test fuzz_corpus_test.cpp ${CMAKE_SOURCE_DIR}/src/app/model_info.cpp)
target_compile_definitions(fuzz_corpus_test PRIVATE POSETALK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_test(NAME Fuzz.EveryFormatFor30sUnderSanitizers
         COMMAND sh ${CMAKE_SOURCE_DIR}/scripts/fuzz.sh 30 npy pose_csv ptm model_header deep3d_mat scene gltf)
set_tests_properties(Fuzz.EveryFormatFor30sUnderSanitizers PROPERTIES
                     ENVIRONMENT "POSETALK_FUZZ_BUILD=${CMAKE_BINARY_DIR}/fuzz-build;POSETALK_FUZZ_SEED=1" TIMEOUT 2400)

# Installed like a tool: `cmake --install` into a scratch prefix, and the
# installed binary run from elsewhere finds its models and scenes in
# PREFIX/share/posetalk (tests/install_test.sh; about 20 s).
add_test(NAME Install.PrefixRunsFromItsOwnDataFolder
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_COMMAND})
set_tests_properties(Install.PrefixRunsFromItsOwnDataFolder PROPERTIES TIMEOUT 120)

# scripts/farm-slurm.sh on a real one-node Slurm cluster that the test starts
# on localhost (private munged, slurmctld and slurmd on free ports) and stops
# again: 10 minutes of speech in 4 lossless chunks against one process (every
# frame and the sound identical), 3 chunks at --crf 18 within the encoder's
# noise, a batch CSV in 2 sub-batches, and failing chunks
# (tests/slurm_farm_test.sh; about 4 minutes on 2 cores;
# POSETALK_FARM_TEST_SECONDS sets another length). Fails, naming
# scripts/install-deps.sh, without Slurm.
add_test(NAME Farm.SlurmChunksJoinIntoTheOneProcessVideo
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/slurm_farm_test.sh $<TARGET_FILE:posetalk> ${CMAKE_SOURCE_DIR})
set_tests_properties(Farm.SlurmChunksJoinIntoTheOneProcessVideo PROPERTIES TIMEOUT 1800 LABELS "farm;slurm")
