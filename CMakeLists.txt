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

# Where `cmake --install` (and the .deb) put things: PREFIX/bin/posetalk and
# PREFIX/share/posetalk/{models,scenes,data}. The binary finds its data folder
# relative to itself (src/pipeline/defaults.h), so the prefix can move.
include(GNUInstallDirs)
set(POSETALK_INSTALL_DATADIR "${CMAKE_INSTALL_DATADIR}/posetalk")
file(RELATIVE_PATH POSETALK_DATA_FROM_BIN "${CMAKE_INSTALL_FULL_BINDIR}"
     "${CMAKE_INSTALL_FULL_DATADIR}/posetalk")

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

# ---------------------------------------------------------------------------
# Installing: `cmake --install build --prefix P`, and `cpack` (in build/) for a .deb.
install(TARGETS posetalk RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
# The shipped models, which synth, predict, eval and finetune default to.
install(DIRECTORY models/ DESTINATION "${POSETALK_INSTALL_DATADIR}/models")
# The speaker styles (built into the binary too; here as examples for --style FILE).
install(DIRECTORY data/ DESTINATION "${POSETALK_INSTALL_DATADIR}/data")
# The scene files (not scenes/golden/: the tests'), and every file a scene
# names by a path relative to itself (background, material.texture, head.model),
# at the same place relative to it.
file(GLOB posetalk_scenes CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/scenes/*.json")
foreach(scene IN LISTS posetalk_scenes)
  install(FILES "${scene}" DESTINATION "${POSETALK_INSTALL_DATADIR}/scenes")
  file(READ "${scene}" scene_json)
  set(referenced "")
  string(JSON background ERROR_VARIABLE err GET "${scene_json}" background)
  string(JSON type ERROR_VARIABLE err TYPE "${scene_json}" background)
  if(type STREQUAL "STRING")
    list(APPEND referenced "${background}")
  endif()
  string(JSON texture ERROR_VARIABLE err GET "${scene_json}" material texture)
  if(NOT err)
    list(APPEND referenced "${texture}")
  endif()
  string(JSON model ERROR_VARIABLE err GET "${scene_json}" head model)
  if(NOT err AND NOT model STREQUAL "builtin")
    list(APPEND referenced "${model}")
  endif()
  foreach(ref IN LISTS referenced)
    if(IS_ABSOLUTE "${ref}")
      message(WARNING "${scene}: ${ref} is an absolute path; it is not installed with the scene")
      continue()
    endif()
    get_filename_component(file "${PROJECT_SOURCE_DIR}/scenes/${ref}" ABSOLUTE)
    file(RELATIVE_PATH rel "${PROJECT_SOURCE_DIR}" "${file}")
    get_filename_component(rel_dir "${rel}" DIRECTORY)
    if(NOT EXISTS "${file}" OR rel MATCHES "^\\.\\./")
      message(WARNING "${scene}: ${ref} is not a file in the source tree; it is not installed with the scene")
      continue()
    endif()
    install(FILES "${file}" DESTINATION "${POSETALK_INSTALL_DATADIR}/${rel_dir}")
  endforeach()
endforeach()
install(FILES README.md DESTINATION "${CMAKE_INSTALL_DOCDIR}")

# The .deb: `cd build && cpack` writes posetalk_VERSION_ARCH.deb, installed to
# /usr. Its Depends are the libraries the binary links (dpkg-shlibdeps) plus the
# data and BLAS it needs at run time; `apt-get install ./posetalk_*.deb` pulls them.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME posetalk)
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "speech in, a ray-traced talking head that moves like a person out (MP4)")
set(CPACK_PACKAGE_DESCRIPTION
    "posetalk turns speech into an MP4 of a ray-traced 3D head whose lips follow the words and whose head moves the way one particular person moves when they talk (PoseGAN and PGFace in LibTorch, Embree). It runs on a CPU with its shipped models and needs no downloads at run time.")
set(CPACK_PACKAGE_CONTACT "posetalk maintainers <maintainers@users.noreply.posetalk.example>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION graphics)
set(CPACK_DEBIAN_COMPRESSION_TYPE xz)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Not found by dpkg-shlibdeps: the phone recognizer's acoustic model and
# espeak-ng's voices (read at run time), and OpenBLAS, because LibTorch on the
# reference BLAS that libblas.so.3 would otherwise pull is 13-30x slower.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "pocketsphinx-en-us, espeak-ng-data, libopenblas0-openmp")
# `eval video` (dlib's landmark model) and `figures` (the font).
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libdlib-data, fonts-dejavu-core")
include(CPack)

if(POSETALK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POSETALK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
