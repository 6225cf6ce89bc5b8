#!/bin/sh
# Install.PrefixRunsFromItsOwnDataFolder: `cmake --install BUILD --prefix TMP`,
# then TMP/bin/posetalk run from a folder outside the source tree with
# $POSETALK_MODELS unset must find its models in TMP/share/posetalk (not the
# source tree's models/, which the binary also knows as its last resort):
# it writes a video, `model info` describes every installed model, the
# installed scenes load, and with one installed model gone the error names
# the installed path.
# Usage: install_test.sh BUILD_DIR CMAKE_COMMAND
set -eu
build=$1
cmake=${2:-cmake}

tmp=$(mktemp -d "${TMPDIR:-/tmp}/posetalk-install-test.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
prefix=$(cd "$tmp" && pwd -P)/prefix
fail() { echo "Install test: $*" >&2; exit 1; }

"$cmake" --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 ||
  { cat "$tmp/install.log" >&2; fail "cmake --install failed"; }

bin=$prefix/bin/posetalk
share=$prefix/share/posetalk
[ -x "$bin" ] || fail "$bin is missing"
for f in models/posegan-ada.pose models/pgface.face models/cnn.pose models/posegan-pretrained.pose \
         models/vid2vid-ada.v2v scenes/default.json scenes/vid2vid-target.json data/speakers/ada.json; do
  [ -s "$share/$f" ] || fail "$share/$f is missing"
done
[ ! -e "$share/scenes/golden" ] || fail "the tests' scenes/golden was installed"

unset POSETALK_MODELS
mkdir "$tmp/elsewhere"
cd "$tmp/elsewhere"

# A video, with the shipped models found beside the binary.
"$bin" --quiet synth --text "Hello." -o x.mp4 -D camera.width=64 -D camera.height=64 -D samples=1 ||
  fail "installed synth failed"
[ -s x.mp4 ] || fail "synth wrote no x.mp4"
streams=$(ffprobe -v error -show_entries stream=codec_type,width -of csv=p=0 x.mp4 | sort | tr '\n' ' ')
[ "$streams" = "audio video,64 " ] || fail "x.mp4's streams are '$streams', expected audio and 64-wide video"

# Every installed model is one model info describes.
n=0
for m in "$share"/models/*; do
  out=$("$bin" model info "$m") || fail "model info $m failed"
  echo "$out" | grep -q "^  kind  " || fail "model info $m names no kind: $out"
  n=$((n + 1))
done
[ "$n" -ge 9 ] || fail "only $n models installed"

# The installed scenes load (one frame each, tiny).
"$bin" --quiet predict --text "Hi." -o take >/dev/null || fail "installed predict failed"
for s in "$share"/scenes/*.json; do
  "$bin" --quiet render --motion take --scene "$s" --frames 1 -D camera.width=32 -D camera.height=32 -D samples=1 \
    -o "frames/$(basename "$s" .json).####.png" || fail "render --scene $s failed"
done

# It looked in the installed folder first: with a model gone from there, the
# error names the installed path (the source tree's copy is not used).
mv "$share/models/pgface.face" "$tmp/"
err=$("$bin" --quiet predict --text "Hi." -o take2 2>&1) && fail "predict ran without the installed pgface.face"
echo "$err" | grep -qF "$share/models/pgface.face is missing" ||
  fail "the error names another models folder: $err"

# $POSETALK_MODELS still overrides.
mv "$tmp/pgface.face" "$share/models/"
mkdir "$tmp/empty"
err=$(POSETALK_MODELS="$tmp/empty" "$bin" --quiet predict --text "Hi." -o take3 2>&1) &&
  fail "predict ran with an empty \$POSETALK_MODELS"
echo "$err" | grep -qF "$tmp/empty/posegan-ada.pose is missing" || fail "\$POSETALK_MODELS was not used: $err"
echo "Install test: ok ($n models, $(ls "$share"/scenes/*.json | wc -l) scenes under $prefix)"
