#!/usr/bin/env bash
# Configures and builds stepover (build log on stderr; prints the build folder on stdout).
# Usage: scripts/build.sh [release|sanitize|fuzz]
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-release}
jobs=${STEPOVER_JOBS:-$(nproc)}
# The sanitized tree is clang's (-O1, line tables: half the compile time of -O2 -g) and
# holds the libFuzzer targets too, so one build serves the sanitizer tests and the fuzzers.
san=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only"
     "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only" -DSTEPOVER_SANITIZE=ON -DSTEPOVER_FUZZ=ON
     -DSTEPOVER_BENCH=OFF -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14)
case "$mode" in
  release)  dir=build;      args=(-DCMAKE_BUILD_TYPE=Release) ;;
  sanitize) dir=build-asan; args=("${san[@]}") ;;
  fuzz)     dir=build-asan; args=("${san[@]}") ;;
  *) echo "usage: $0 [release|sanitize|fuzz]" >&2; exit 2 ;;
esac
# A tree configured by an older version with another compiler: start it afresh.
if [ "$dir" = build-asan ] && [ -f "$dir/CMakeCache.txt" ] && ! grep -q '^CMAKE_CXX_COMPILER:.*clang' "$dir/CMakeCache.txt"; then
  rm -rf "$dir"
fi
# The real stereo data the tests read lies at ../shared/data/real beside the project (or
# wherever $STEPOVER_REAL_DATA says). A clone made elsewhere from a local checkout finds it
# beside the checkout it was cloned from.
if [ -z "${STEPOVER_REAL_DATA:-}" ] && [ ! -f ../shared/data/real/SOURCES.md ]; then
  origin=$(git remote get-url origin 2>/dev/null || true)
  if [ -n "$origin" ] && [ -f "$origin/../shared/data/real/SOURCES.md" ]; then
    STEPOVER_REAL_DATA=$(cd "$origin/../shared/data/real" && pwd)
    export STEPOVER_REAL_DATA
    echo "build.sh: real data beside the repository this clone came from: $STEPOVER_REAL_DATA" >&2
  fi
fi
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S . -B "$dir" "${gen[@]}" "${args[@]}" >&2
if [ "$mode" = fuzz ]; then
  cmake --build "$dir" -j "$jobs" --target fuzz >&2
else
  cmake --build "$dir" -j "$jobs" >&2
fi
echo "$dir"
