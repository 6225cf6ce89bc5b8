#!/bin/sh
# Installs every Debian 12 package posetalk needs to build, run, test and
# benchmark. Idempotent and non-interactive: safe to run on a bare minbase
# system (as root, or as a user with sudo) and safe to run again.
set -eu

PACKAGES="
  build-essential cmake ninja-build pkg-config git ca-certificates
  libavformat-dev libavcodec-dev libavutil-dev libswresample-dev libswscale-dev
  ffmpeg
  libembree-dev libtbb-dev
  libopenimageio-dev libopenexr-dev openimageio-tools
  libtorch-dev libopenblas0-openmp libgloo-dev libdnnl-dev
  libeigen3-dev
  libespeak-ng-dev espeak-ng-data
  libpocketsphinx-dev pocketsphinx-en-us
  asterisk-core-sounds-en-wav asterisk-core-sounds-en-g722 asterisk-core-sounds-fr-wav fillets-ng-data-nl
  libmatio-dev libsvm-dev libfftw3-dev
  libdlib-dev libdlib-data
  libcairo2-dev fonts-dejavu-core
  libtinygltf-dev libstb-dev
  nlohmann-json3-dev libcli11-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev zlib1g-dev
  slurm-wlm munge
"

if [ "$(id -u)" -eq 0 ]; then
  SUDO=""
elif command -v sudo >/dev/null 2>&1; then
  SUDO="sudo"
else
  echo "install-deps: run as root or install sudo first" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive

# (openimageio-tools: Debian's OpenImageIO CMake config refers to its binaries.
# slurm-wlm, munge: scripts/farm-slurm.sh, tested on a private one-node cluster
# that tests/slurm_farm_test.sh starts and stops; the packages' own services are
# not needed, and without systemd their postinst starts none.)
# Skip the network when everything is already there (dpkg-query is cheap).
missing=""
for p in $PACKAGES; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $p"
  fi
done

if [ -n "$missing" ]; then
  echo "install-deps: installing:$missing" >&2
  # sudo resets the environment: pass DEBIAN_FRONTEND through env.
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q
  # shellcheck disable=SC2086
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $missing
fi

# The Khronos glTF-Validator (npm package gltf-validator), which the tests run
# on every exported .glb (scripts/validate-gltf.js). Node.js from Debian; npm
# too unless a node install brought its own (NodeSource's nodejs has npm
# inside and conflicts with Debian's npm package).
if ! command -v node >/dev/null 2>&1; then
  echo "install-deps: installing: nodejs" >&2
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends nodejs
fi
if ! command -v npm >/dev/null 2>&1; then
  echo "install-deps: installing: npm" >&2
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends npm
fi
# Pinned: a newer validator may add checks, and the tests want 0 warnings.
GLTF_VALIDATOR=2.0.0-dev.3.10
if ! grep -q "\"version\": \"$GLTF_VALIDATOR\"" "$(npm root -g)/gltf-validator/package.json" 2>/dev/null; then
  echo "install-deps: installing: gltf-validator@$GLTF_VALIDATOR (npm)" >&2
  $SUDO npm install -g --no-fund --no-audit "gltf-validator@$GLTF_VALIDATOR"
fi

# LibTorch on Debian's reference BLAS is 13-30x slower than on OpenBLAS:
# make the OpenMP OpenBLAS the provider of libblas.so.3 and liblapack.so.3.
arch=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)
for lib in libblas.so.3 liblapack.so.3; do
  alt="/usr/lib/$arch/openblas-openmp/$lib"
  if [ -e "$alt" ]; then
    $SUDO update-alternatives --set "$lib-$arch" "$alt" >/dev/null 2>&1 || true
  fi
done
echo "install-deps: all packages present" >&2
