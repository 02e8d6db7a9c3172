#!/usr/bin/env bash
# Installs every Debian 12 package stepover needs (idempotent: does nothing when all
# are present). Run as root, or with sudo available.
# `scripts/setup.sh slurm` also installs Slurm and MUNGE, for the one-node cluster of
# scripts/slurm-local.sh (`scripts/test.sh slurm`); they stay out of a plain setup.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build git pkg-config
  clang-14 libclang-rt-14-dev         # libFuzzer target and sanitizers
  lld                                 # LLVM's linker: links the ~70 test binaries 5x faster than ld.bfd
  libembree-dev                       # Embree 3 ray tracing
  libopencv-dev                       # OpenCV 4 (SIFT in features2d, calib3d, SGBM)
  libopencv-contrib-dev               # OpenCV contrib (ximgproc WLS filter, QuasiDenseStereo: eval-real peers)
  libpng-dev libjpeg62-turbo-dev      # PNG and JPEG codecs (core/image_codecs.h; OpenCV's own libraries)
  libeigen3-dev                       # Eigen 3
  libopenexr-dev                      # OpenEXR 3 (depth maps)
  libceres-dev                        # Ceres Solver (box fit, covariance)
  libpcl-dev                          # PCL (point clouds, RANSAC floor, clustering)
  libtbb-dev                          # TBB (tiles, sweeps)
  nlohmann-json3-dev libcli11-dev     # JSON and command line
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox                         # plots in the evaluation report
)
if [ "${1:-}" = slurm ]; then
  PACKAGES+=(slurm-wlm munge)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# One `apt-get update` per machine (stamp file), then install.
stamp=/var/lib/apt/periodic/stepover-update-stamp
if [ ! -f "$stamp" ] || ! $SUDO apt-get install -y --no-install-recommends "${missing[@]}"; then
  $SUDO apt-get update
  $SUDO mkdir -p "$(dirname "$stamp")" && $SUDO touch "$stamp"
  $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
