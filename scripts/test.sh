#!/usr/bin/env bash
# Quickstart 2: install dependencies, build, and run the test suite.
#   scripts/test.sh            release build, all tests but the `slurm` ones
#   scripts/test.sh sanitize   clang AddressSanitizer (+ LeakSanitizer) + UBSan build, the same
#                              tests, every error fatal; the fuzz targets' corpora replayed once
#   scripts/test.sh fuzz       every libFuzzer target for STEPOVER_FUZZ_SECONDS (default 30) each
#   scripts/test.sh slurm      release build, the tests labelled `slurm`: a one-node Slurm
#                              cluster runs an array job (root; installs slurm-wlm, munge)
#   scripts/test.sh package    release build, `cpack -G DEB`, the package installed (dpkg -i as
#                              root, else unpacked into a temporary prefix), then the installed
#                              `stepover render` and `measure` run on a shipped scene elsewhere
# Extra arguments go to ctest (e.g. -R pipeline/). STEPOVER_TEST_RENDER_CACHE (a folder)
# lets test binaries share their rendered scenes (tests/render_cache.h).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-release}
[ $# -gt 0 ] && shift
labels=(-LE slurm)
# The sanitizer pass leaves out the accuracy gate (eval/ci_broad_check): numbers, not memory.
[ "$mode" = sanitize ] && labels=(-LE 'slurm|accuracy')
if [ "$mode" = slurm ]; then
  scripts/setup.sh slurm
  dir=$(scripts/build.sh release | tail -n 1)
  labels=(-L slurm)
else
  scripts/setup.sh
  dir=$(scripts/build.sh "$([ "$mode" = package ] && echo release || echo "$mode")" | tail -n 1)
fi
# Sanitizer errors are fatal; leaks are reported for our code (suppressions: third-party
# runtimes only, see scripts/lsan.supp).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=0}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/scripts/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
if [ "$mode" = package ]; then
  exec scripts/package_test.sh "$dir"
fi
if [ "$mode" = fuzz ]; then
  seconds=${STEPOVER_FUZZ_SECONDS:-30}
  # A fixed seed: the same mutations on every machine, so that a run that passed here
  # passes in CI (a slower machine runs a prefix of the same sequence). 0: a new seed
  # each run, for exploring.
  seed=${STEPOVER_FUZZ_SEED:-1}
  jobs=${STEPOVER_FUZZ_JOBS:-$(nproc)}
  work="$dir/fuzz_work"
  mkdir -p "$work"
  targets=()
  for f in "$dir"/fuzz/fuzz_*; do [ -x "$f" ] && targets+=("$(basename "$f")"); done
  [ ${#targets[@]} -gt 0 ] || { echo "fuzz: no fuzz targets in $dir/fuzz" >&2; exit 1; }
  run_one() {
    local t=$1 name=${1#fuzz_}
    local corpus="$work/corpus_$name"
    mkdir -p "$corpus"
    [ -d "fuzz/corpus/$name" ] && cp -n fuzz/corpus/"$name"/* "$corpus"/ 2>/dev/null || true
    local dict=()
    [ -f "fuzz/$name.dict" ] && dict=(-dict="fuzz/$name.dict")
    if "$dir/fuzz/$t" -seed="$seed" -max_total_time="$seconds" -max_len=8192 -timeout=10 -rss_limit_mb=2048 "${dict[@]}" \
         -artifact_prefix="$work/$name-" -print_final_stats=1 "$corpus" > "$work/$name.log" 2>&1; then
      echo "fuzz $name: ok ($(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$name.log" | grep -o '[0-9]*$') runs)"
    else
      echo "fuzz $name: FAILED (log $work/$name.log)"; tail -n 40 "$work/$name.log"; return 1
    fi
  }
  failed=0
  pids=()
  for t in "${targets[@]}"; do
    run_one "$t" &
    pids+=($!)
    if [ ${#pids[@]} -ge "$jobs" ]; then wait "${pids[0]}" || failed=1; pids=("${pids[@]:1}"); fi
  done
  for p in "${pids[@]}"; do wait "$p" || failed=1; done
  echo "fuzz: ${#targets[@]} targets, $([ $failed = 0 ] && echo 'no failure' || echo 'FAILED')"
  exit $failed
fi
ctest --test-dir "$dir" --output-on-failure -j "${STEPOVER_TEST_JOBS:-2}" --timeout 900 "${labels[@]}" "$@"
