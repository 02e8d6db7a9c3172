#!/usr/bin/env bash
# Configures and builds stepover (build log on stderr; prints the build folder on stdout).
# Usage: scripts/build.sh [release|sanitize|fuzz]
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-release}
jobs=${STEPOVER_JOBS:-$(nproc)}
case "$mode" in
  release)  dir=build;      args=(-DCMAKE_BUILD_TYPE=Release) ;;
  sanitize) dir=build-asan; args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DSTEPOVER_SANITIZE=ON -DSTEPOVER_BENCH=OFF) ;;
  fuzz)     dir=build-fuzz; args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DSTEPOVER_FUZZ=ON -DSTEPOVER_BENCH=OFF
                                  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14) ;;
  *) echo "usage: $0 [release|sanitize|fuzz]" >&2; exit 2 ;;
esac
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S . -B "$dir" "${gen[@]}" "${args[@]}" >&2
if [ "$mode" = fuzz ]; then
  cmake --build "$dir" -j "$jobs" --target fuzz_scene_parser >&2
else
  cmake --build "$dir" -j "$jobs" >&2
fi
echo "$dir"
