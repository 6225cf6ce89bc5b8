#!/bin/sh
# Builds posetalk and its whole test suite with AddressSanitizer (leak checks
# included) and UndefinedBehaviorSanitizer (GCC) in build-asan/, then runs
# the suite there: any sanitizer report fails the test it happens in.
# About an hour on 2 cores (the build ~25 min, the suite 2-3x its usual time).
#
#   scripts/check-sanitizers.sh [CTEST ARGS ...]    e.g. -R 'BadInput|Inputs'
#   POSETALK_ASAN_BUILD=DIR  the build folder (default: build-asan)
set -eu
cd "$(dirname "$0")/.."
build=${POSETALK_ASAN_BUILD:-build-asan}
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOSETALK_BUILD_BENCH=OFF -DPOSETALK_TEST_TIMEOUT=3600 \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined"
cmake --build "$build"
# LibTorch, OpenMP and TBB keep allocations alive until exit by design; the
# suppressions name those libraries only, never posetalk's own code. They are
# not listed at exit (print_suppressions=0): the tests count stderr's lines.
supp="$(pwd)/scripts/lsan-suppressions.txt"
# The tests' bounds on a command's time (they catch hangs) are 6 times as
# wide: instrumented code runs 2-3x slower, more on a busy machine.
# A 4 MB quarantine (ASan's default is 256 MB): freed memory ASan holds back
# to catch late uses would otherwise count as held memory in the tests that
# check decoding streams in bounded memory (an hour of audio "held" 109 MiB).
ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:detect_odr_violation=0:quarantine_size_mb=4} \
UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
POSETALK_TEST_TIME_SCALE=${POSETALK_TEST_TIME_SCALE:-6} \
LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$supp:print_suppressions=0} \
  ctest --test-dir "$build" --output-on-failure -j2 -E 'Fuzz\.|Readme\.' "$@"
