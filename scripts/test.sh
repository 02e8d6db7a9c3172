#!/usr/bin/env bash
# Quickstart 2: install dependencies, build, and run the test suite.
#   scripts/test.sh            release build, all tests but the `slurm` ones
#   scripts/test.sh sanitize   AddressSanitizer + UBSan build, the same tests
#   scripts/test.sh fuzz       clang libFuzzer build of the scene parser, a short run
#   scripts/test.sh slurm      release build, the tests labelled `slurm`: a one-node Slurm
#                              cluster runs an array job (root; installs slurm-wlm, munge)
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-release}
labels=(-LE slurm)
if [ "$mode" = slurm ]; then
  scripts/setup.sh slurm
  dir=$(scripts/build.sh release | tail -n 1)
  labels=(-L slurm)
else
  scripts/setup.sh
  dir=$(scripts/build.sh "$mode" | tail -n 1)
fi
if [ "$mode" = fuzz ]; then
  mkdir -p "$dir/fuzz_corpus"
  cp fuzz/corpus/*.json scenes/*.json "$dir/fuzz_corpus/" 2>/dev/null || true
  "$dir/fuzz/fuzz_scene_parser" -max_total_time="${STEPOVER_FUZZ_SECONDS:-60}" -max_len=4096 \
      -dict=fuzz/scene.dict -artifact_prefix="$dir/" "$dir/fuzz_corpus"
  echo "fuzz: 1 passed, 0 failed"
  exit 0
fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$dir" --output-on-failure -j "${STEPOVER_TEST_JOBS:-2}" --timeout 900 "${labels[@]}"
