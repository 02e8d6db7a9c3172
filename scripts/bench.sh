#!/usr/bin/env bash
# Every benchmark of results/bench_*.md, re-run at one revision on this machine (issue 10):
#   scripts/bench.sh [OUT]        (OUT defaults to results/)
#   STEPOVER_BENCH_ONLY="render blender" scripts/bench.sh   runs a subset
# Parts: render (bench/render_bench, 1 and 2 threads: renderer vs Embree alone, ms per
# megapixel at 640x480 .. 1920x1080), blender (`stepover dataset` of bench/render8.json vs
# Blender Cycles on the same 8 pairs, when `blender` is installed), scaling (render and
# measure wall time per megapixel and peak memory per pair, one process per run), measure
# (bench/measure_vs_sgbm: robust and paper vs one full-frame SGBM_3WAY and QuasiDenseStereo, one thread),
# pipeline (bench/bench_pipeline), eval (`stepover bench-eval`), sweep (`stepover eval` of
# the default sweep on 2 threads, STEPOVER_BENCH_SWEEP_RUNS times (default 3): wall and CPU
# time, the fastest wall taken; its runs.csv and summary.json compared with
# STEPOVER_BENCH_BASELINE's, default results/).
# Each file records the machine, the git revision (refused if the tree is dirty unless
# STEPOVER_BENCH_DIRTY=1) and the load average (uptime) before and after: the machine may be
# shared, so compare ratios measured in one run, not absolute times across runs.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results}
mkdir -p "$out"
only=${STEPOVER_BENCH_ONLY:-"render blender scaling measure pipeline eval sweep"}
want() { [[ " $only " == *" $1 "* ]]; }

rev=$(git rev-parse --short=12 HEAD)
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
  if [ "${STEPOVER_BENCH_DIRTY:-0}" != 1 ]; then
    echo "bench.sh: the work tree has uncommitted changes; commit them (results name a clean revision)" \
         "or set STEPOVER_BENCH_DIRTY=1" >&2
    exit 2
  fi
  rev="$rev-dirty"
fi
dir=$(scripts/build.sh release | tail -n 1)
bin="$dir/app/stepover"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
load() { uptime | sed 's/.*load average: //'; }
machine() {
  echo "Machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) hardware threads," \
       "$(uname -sr). Revision: $rev."
}
# Atomic write of stdin to $1.
write() { cat > "$1.tmp.$$" && mv "$1.tmp.$$" "$1"; echo "wrote $1" >&2; }
secs() { python3 -c 'import sys; print("%.2f" % (float(sys.argv[2]) - float(sys.argv[1])))' "$1" "$2"; }
now() { date +%s.%N; }

if want render; then
  l0=$(load)
  "$dir/bench/render_bench" --threads 1 --md "$tmp/r1.md" > /dev/null
  "$dir/bench/render_bench" --threads 2 --md "$tmp/r2.md" > /dev/null
  { echo "# Render benchmark: paper_box, one stereo pair"; echo
    echo "\`scripts/bench.sh\` (build/bench/render_bench --threads 1, then 2). Load average before: $l0; after: $(load)."
    echo; echo "## 1 thread"; echo; cat "$tmp/r1.md"; echo; echo "## 2 threads"; echo; cat "$tmp/r2.md"; } \
    | write "$out/bench_render.md"
fi

if want blender; then
  {
    echo "# Render speed vs Blender Cycles: the 8 pairs of bench/render8.json"; echo
    machine; echo
    if command -v blender > /dev/null; then
      l0=$(load)
      # Ours: the whole `stepover dataset` (render, sensor, every ground-truth file, checksums), 2 threads.
      t0=$(now); "$bin" dataset bench/render8.json --out "$tmp/ds1" --threads 2 --quiet > /dev/null; t1=$(now)
      ours1=$(secs "$t0" "$t1")
      t0=$(now)
      blender -b --factory-startup -noaudio --python scripts/bench_render_blender.py -- "$tmp/ds1" "$tmp/bl" 2 \
        > "$tmp/blender.log" 2>&1
      t1=$(now)
      bl_total=$(secs "$t0" "$t1")
      bl_render=$(grep -o 'BLENDER_RENDER_SECONDS [0-9.]*' "$tmp/blender.log" | cut -d' ' -f2)
      t0=$(now); "$bin" dataset bench/render8.json --out "$tmp/ds2" --threads 2 --quiet > /dev/null; t1=$(now)
      ours2=$(secs "$t0" "$t1")
      ours=$(python3 -c "print(min($ours1, $ours2))")
      # The process's start-up alone (the dynamic loader on the program's shared libraries;
      # PCL and OpenCV's imgcodecs, ximgproc and stereo are modules it loads when a run needs
      # them, core/module.h).
      su=()
      for _ in 1 2 3; do t0=$(now); "$bin" --version > /dev/null; t1=$(now); su+=("$(secs "$t0" "$t1")"); done
      startup=$(python3 -c "print(min(${su[0]}, ${su[1]}, ${su[2]}))")
      echo "$(blender --version 2>/dev/null | head -n 1), Cycles on the CPU, 2 threads, the scene's 4 samples," \
           "1 bounce, no denoiser, no adaptive sampling, both eyes of each pair as PNG" \
           "(scripts/bench_render_blender.py; textures are procedural stand-ins of similar cost)." \
           "stepover: \`stepover dataset bench/render8.json --threads 2\` (process wall, everything it writes)," \
           "run before and after Blender, the faster taken. Load average before: $l0; after: $(load)."
      echo
      echo "| | wall s (8 pairs) | s per pair | Blender / stepover |"
      echo "|---|---:|---:|---:|"
      echo "| stepover dataset (runs: $ours1, $ours2) | $ours | $(python3 -c "print('%.3f' % ($ours / 8))") | |"
      echo "| Blender, render calls only | $bl_render | $(python3 -c "print('%.3f' % ($bl_render / 8))") | $(python3 -c "print('%.1fx' % ($bl_render / $ours))") |"
      echo "| Blender, whole process (start-up, scene set-up) | $bl_total | $(python3 -c "print('%.3f' % ($bl_total / 8))") | $(python3 -c "print('%.1fx' % ($bl_total / $ours))") |"
      echo
      echo "Of stepover's wall, $startup s is the process start-up alone (\`stepover --version\`, fastest of 3:" \
           "the dynamic loader on its $(ldd "$bin" | wc -l) shared libraries; \`dataset\` loads no module). Without it: Blender's render calls / stepover's $(python3 -c "print('%.2f' % ($ours - $startup))") s =" \
           "$(python3 -c "print('%.1fx' % ($bl_render / ($ours - $startup)))")."
      echo
      echo "Target (issue 10): Blender / stepover >= 25x."
    else
      echo "blender is not installed here (Debian: apt-get install blender; it stays out of setup.sh): not run."
    fi
  } | write "$out/bench_blender.md"
fi

if want scaling; then
  l0=$(load)
  {
    echo "# Scaling: render and measure time per megapixel, peak memory per pair"; echo
    machine
    echo "paper_box at each size (the 640 px field of view kept, square pixels), one process per run:" \
         "\`stepover render\` (1 and 2 threads), \`stepover measure\` (1 thread) of that pair. Wall s and peak" \
         "resident memory of the process (/usr/bin/time), process start-up and file I/O included." \
         "Load average before: $l0."
    echo
    echo "| size | Mpx | render 1 thr s | per Mpx | render 2 thr s | per Mpx | peak MB | robust s | per Mpx | peak MB | paper s | per Mpx | peak MB |"
    echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    for size in 640x480 1280x720 1920x1080; do
      w=${size%x*} h=${size#*x}
      python3 - "$w" "$h" > "$tmp/s_$size.json" <<'EOF'
import json, sys
w, h = int(sys.argv[1]), int(sys.argv[2])
s = json.load(open("scenes/paper_box.json"))
c = s["camera"]; f = w / c["width"]
c.update(width=w, height=h, fx=c["fx"] * f, fy=c["fy"] * f, cx=(w - 1) / 2, cy=(h - 1) / 2)
s["name"] = "paper_box_%dx%d" % (w, h)
print(json.dumps(s))
EOF
      mpx=$(python3 -c "print('%.3f' % ($w * $h / 1e6))")
      row="| $size | $mpx"
      for thr in 1 2; do
        /usr/bin/time -f "%e %M" -o "$tmp/t" "$bin" render "$tmp/s_$size.json" --out "$tmp/p_$size" --threads $thr --quiet > /dev/null
        read -r s kb < "$tmp/t"
        row="$row | $s | $(python3 -c "print('%.2f' % ($s / $mpx))")"
      done
      row="$row | $((kb / 1024))"
      for m in robust paper; do
        /usr/bin/time -f "%e %M" -o "$tmp/t" "$bin" measure "$tmp/p_$size" --method $m --threads 1 --quiet \
          --out "$tmp/m.json" > /dev/null || true
        read -r s kb < "$tmp/t"
        row="$row | $s | $(python3 -c "print('%.2f' % ($s / $mpx))") | $((kb / 1024))"
      done
      echo "$row |"
    done
    echo
    echo "Load average after: $(load). Target (issue 10): time per Mpx within 1.5x of the 640x480 figure."
  } | write "$out/bench_scaling.md"
fi

if want measure; then
  "$dir/bench/measure_vs_sgbm" --reps 7 --out "$tmp/mv.md" > /dev/null
  { cat "$tmp/mv.md"; echo "Load average at the end: $(load)."; } | write "$out/bench_measure.md"
fi

if want pipeline; then
  "$dir/bench/bench_pipeline" --reps 3 --out "$tmp/bp.md" > /dev/null
  { cat "$tmp/bp.md"; echo; echo "Load average at the end: $(load)."; } | write "$out/bench_pipeline.md"
fi

if want eval; then
  "$bin" bench-eval scenes/sweeps/default.json --threads-list 1,2,1,2 --pairs 72 --out "$tmp/be.md" > /dev/null
  write "$out/bench_eval.md" < "$tmp/be.md"
fi

if want sweep; then
  # Several runs (STEPOVER_BENCH_SWEEP_RUNS, default 3), each timed for wall and for the
  # process's CPU (user + system, children included): on a shared machine other work only
  # adds wall time, so the fastest run is the sweep's own; CPU / 2 is the wall two free
  # cores would need. Every run's runs.csv must be the first's (determinism).
  runs=${STEPOVER_BENCH_SWEEP_RUNS:-3}
  timed() {  # timed OUTFILE CMD...: runs CMD, appends "wall cpu" (s) to OUTFILE
    python3 - "$@" <<'PY'
import resource, subprocess, sys, time
out, cmd = sys.argv[1], sys.argv[2:]
t0 = time.monotonic()
subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
wall = time.monotonic() - t0
ru = resource.getrusage(resource.RUSAGE_CHILDREN)
with open(out, "a") as f:
    f.write("%.2f %.2f\n" % (wall, ru.ru_utime + ru.ru_stime))
PY
  }
  rows=""
  : > "$tmp/sweep_times"
  for ((k = 1; k <= runs; k++)); do
    lk=$(load)
    rm -rf "$tmp/sweep$k"
    timed "$tmp/sweep_times" "$bin" eval scenes/sweeps/default.json --out "$tmp/sweep$k" --threads 2
    read -r w c < <(tail -n 1 "$tmp/sweep_times")
    rows+="| $k | $w | $c | $(python3 -c 'import sys; print("%.2f" % (float(sys.argv[1]) / 2))' "$c") | $lk |"$'\n'
  done
  best=$(sort -n "$tmp/sweep_times" | head -n 1 | cut -d' ' -f1)
  {
    echo "# Default sweep: \`stepover eval scenes/sweeps/default.json --threads 2\`"; echo
    machine
    echo "Wall: **$best s** for the sweep (render, both methods, every output), the fastest of $runs runs. Target (issue 10): <= 60 s."
    echo
    echo "Each run timed for its wall and its process CPU (user + system). The machine is shared: other work only adds"
    echo "wall time, so the fastest run is the sweep's own; CPU / 2 is the wall two free cores would need."
    echo
    echo "| run | wall s | CPU s | CPU / 2 s | load average before |"
    echo "|---|---:|---:|---:|---|"
    printf '%s' "$rows"
    echo
    echo "Load average after: $(load)."
    echo
    same=0
    for ((k = 2; k <= runs; k++)); do
      cmp_out=$(python3 scripts/compare_runs.py "$tmp/sweep1" "$tmp/sweep$k" 2>&1 || true)
      if [[ "$cmp_out" == *"columns compared"*", 0 differences"* ]]; then same=$((same + 1)); fi
    done
    echo "Runs 2..$runs against run 1 (scripts/compare_runs.py, timings aside): $same of $((runs - 1)) with 0 differences in runs.csv."
    echo
    base=${STEPOVER_BENCH_BASELINE:-results}
    if [ -f "$base/runs.csv" ]; then
      echo "Run 1's runs.csv against $base/runs.csv (the committed evaluation; scripts/compare_runs.py, timings aside):"
      echo; echo '```'
      # (the temporary folder's name, which differs per run, written as <bench tmpdir>)
      python3 scripts/compare_runs.py "$base" "$tmp/sweep1" 2>&1 | tail -n 12 | sed "s#$tmp/#<bench tmpdir>/#g" || true
      echo '```'; echo
      echo "Accuracy (summary.json, per method: median and p95 of |error| of H, L, W in mm; before -> after):"
      echo; echo '```'
      python3 scripts/summary_diff.py "$base/summary.json" "$tmp/sweep1/summary.json" 2>&1 || true
      echo '```'
    fi
    cp "$tmp/sweep1/runs.csv" "$out/bench_sweep_runs.csv"
  } | write "$out/bench_sweep.md"
fi

# The revision named above must be the one that ran (nothing committed meanwhile).
if [ "$(git rev-parse --short=12 HEAD)" != "${rev%-dirty}" ]; then
  echo "bench.sh: HEAD moved during the run (started at $rev): the results name the wrong revision" >&2
  exit 1
fi
