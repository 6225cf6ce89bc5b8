#!/bin/sh
# Builds posetalk's libFuzzer targets (fuzz/, clang with AddressSanitizer,
# LeakSanitizer and UndefinedBehaviorSanitizer) and runs each for SECONDS
# (default 60) from its committed seed corpus (fuzz/corpus/, copied: new
# inputs go to a scratch corpus, not into the tree). Exits nonzero at the
# first crash, leak, sanitizer report or exception other than posetalk's own
# error, leaving the input that caused it in the build folder.
#
#   scripts/fuzz.sh [SECONDS] [TARGET ...]     e.g. scripts/fuzz.sh 600 npy scene
#   POSETALK_FUZZ_BUILD=DIR  the build folder (default: build-fuzz)
#   POSETALK_FUZZ_SEED=N     libFuzzer's random seed (default: from the clock);
#                            ctest fixes it, so a run explores what the last did
#
# Targets: npy pose_csv ptm model_header deep3d_mat scene gltf. ctest runs every
# target for 30 s (Fuzz.EveryFormatFor30sUnderSanitizers), and replays the
# committed corpus (inputs that once failed among them) through the normal
# build (fuzz_corpus_test).
set -eu
cd "$(dirname "$0")/.."
seconds=${1:-60}
[ $# -gt 0 ] && shift
case "$seconds" in
  ''|*[!0-9]*) echo "fuzz.sh: SECONDS must be a whole number of seconds, not '$seconds'" >&2; exit 2 ;;
esac
targets=${*:-"npy pose_csv ptm model_header deep3d_mat scene gltf"}
build=${POSETALK_FUZZ_BUILD:-build-fuzz}
for t in $targets; do
  [ -d "fuzz/corpus/$t" ] || { echo "fuzz.sh: no target '$t' (fuzz/corpus/$t does not exist)" >&2; exit 2; }
done

command -v clang++ >/dev/null 2>&1 || { echo "fuzz.sh: clang++ is missing: run scripts/install-deps.sh" >&2; exit 1; }
generator=""
command -v ninja >/dev/null 2>&1 && generator="-G Ninja"
mkdir -p "$build"
# shellcheck disable=SC2086
cmake -S . -B "$build" $generator -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DPOSETALK_FUZZ=ON -DPOSETALK_BUILD_TESTS=OFF -DPOSETALK_BUILD_BENCH=OFF >"$build/configure.log" 2>&1 ||
  { cat "$build/configure.log" >&2; exit 1; }
names=""
for t in $targets; do names="$names fuzz_$t"; done
# shellcheck disable=SC2086
cmake --build "$build" --target $names

status=0
for t in $targets; do
  work="$build/corpus-$t"
  rm -rf "$work"
  mkdir -p "$work" "$build/artifacts"
  cp fuzz/corpus/"$t"/* "$work"/
  echo "fuzz.sh: $t for ${seconds} s" >&2
  # One process per target, so a report names its target; the scratch corpus
  # lets a later run start from what this one found.
  if ! "$build/fuzz/fuzz_$t" -seed="${POSETALK_FUZZ_SEED:-0}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$build/artifacts/$t-" "$work" >"$build/fuzz-$t.log" 2>&1; then
    echo "fuzz.sh: $t FAILED; the report and input:" >&2
    grep -E "ERROR|SUMMARY|runtime error|Test unit written|deadly signal|uncaught" "$build/fuzz-$t.log" | head -20 >&2
    status=1
    continue
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$build/fuzz-$t.log")
  echo "fuzz.sh: $t clean: ${runs:-?} inputs in ${seconds} s" >&2
done
exit $status
