# posetalk: audio-driven 3D talking heads with personalized head motion.
# One library per module (see docs/DESIGN-map in README), one binary `posetalk`.
cmake_minimum_required(VERSION 3.25)
project(posetalk VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(POSETALK_BUILD_TESTS "Build the GoogleTest suites" ON)
option(POSETALK_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(POSETALK_WERROR "Treat warnings as errors" OFF)
option(POSETALK_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; scripts/fuzz.sh)" OFF)
if(POSETALK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "POSETALK_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Everything the targets link is instrumented for coverage and checked by
  # AddressSanitizer (with LeakSanitizer) and UndefinedBehaviorSanitizer.
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings on and clean, for the project's own targets only.
add_library(posetalk_warnings INTERFACE)
target_compile_options(posetalk_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wunused
                       -Woverloaded-virtual -Wformat=2)
if(POSETALK_WERROR)
  target_compile_options(posetalk_warnings INTERFACE -Werror)
endif()

find_package(PkgConfig REQUIRED)
# FFmpeg: decoding any audio (libavformat/libavcodec), resampling (libswresample),
# RGB -> YUV (libswscale) and H.264/AAC/MP4 writing.
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET
                  libavformat libavcodec libavutil libswresample libswscale)
# espeak-ng: the sample speech and, later, synthetic speakers with phoneme timings.
pkg_check_modules(ESPEAK REQUIRED IMPORTED_TARGET espeak-ng)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

# OpenImageIO: reading and writing frames (PNG, JPEG, EXR).
find_package(OpenImageIO CONFIG REQUIRED)
# Debian's OpenImageIO target lists /usr/include/opencv4, which does not exist
# unless OpenCV is installed; CMake refuses a missing include directory.
get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
if(_oiio_inc)
  list(FILTER _oiio_inc EXCLUDE REGEX "opencv4")
  set_target_properties(OpenImageIO::OpenImageIO PROPERTIES
                        INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")
endif()
foreach(_t OpenImageIO::OpenImageIO_Util)
  if(TARGET ${_t})
    get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(_inc)
      list(FILTER _inc EXCLUDE REGEX "opencv4")
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
    endif()
  endif()
endforeach()

# Eigen: geometry and morphable-model algebra; nlohmann-json: metadata, scenes.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
# libmatio: Deep3DFaceRecon's BFM .mat files (and the tests that write them).
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

include_directories(${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(src/core)
add_subdirectory(src/audio)
add_subdirectory(src/video)
add_subdirectory(src/face)
add_subdirectory(src/export)
add_subdirectory(src/data)
add_subdirectory(src/motion)
add_subdirectory(src/eval)
add_subdirectory(renderer)
add_subdirectory(vid2vid)
add_subdirectory(src/pipeline)
add_subdirectory(src/app)

if(POSETALK_FUZZ)
  add_subdirectory(fuzz)
endif()

if(POSETALK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POSETALK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
