#!/usr/bin/env python3
"""Compares two evaluation folders' runs, timings aside: runs.csv byte for byte per cell
(the ms_* columns dropped) and, where both folders have runs.json, every field of every run
at full precision (stage_ms, total_ms and render_ms dropped; stage names kept).

    scripts/compare_runs.py BEFORE_DIR AFTER_DIR      (or the two runs.csv files)

Prints the first differences and a count; exit 0 when there are none, 1 otherwise.
Meant for refactors that must not change what the methods compute.
"""
import csv
import json
import os
import sys

TIMING_FIELDS = {"stage_ms", "total_ms", "render_ms"}


def load_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if not name.startswith("ms_")]
    return [rows[0][i] for i in keep], [[r[i] for i in keep] for r in rows[1:]]


def compare_csv(a, b, shown):
    ha, ra = load_csv(a)
    hb, rb = load_csv(b)
    # Columns of one file only (a newer version adds some) count as one difference; the
    # columns both have are compared.
    diffs = 0
    if ha != hb:
        print(f"runs.csv: columns only in {a}: {[n for n in ha if n not in hb]}, only in {b}: "
              f"{[n for n in hb if n not in ha]}")
        diffs += 1
    shared = [n for n in ha if n in hb]
    ia, ib = [ha.index(n) for n in shared], [hb.index(n) for n in shared]
    if len(ra) != len(rb):
        diffs += 1
        print(f"runs.csv: {len(ra)} vs {len(rb)} rows")
    for ka, (x, y) in enumerate(zip(ra, rb)):
        for name, u, v in zip(shared, [x[i] for i in ia], [y[i] for i in ib]):
            if u != v:
                diffs += 1
                if diffs <= shown:
                    print(f"runs.csv row {ka + 1} ({x[0]}, {x[2]}): {name}: {u!r} vs {v!r}")
    print(f"runs.csv: {min(len(ra), len(rb))} rows x {len(shared)} columns compared (ms_* dropped), {diffs} differences")
    return diffs


def compare_json(a, b, shown):
    ra = json.load(open(a))["runs"]
    rb = json.load(open(b))["runs"]
    diffs = int(len(ra) != len(rb))
    fields = 0
    # Fields that only one file's runs have (a newer version adds some): one difference.
    keys_a, keys_b = set().union(*ra), set().union(*rb)
    only_a, only_b = (keys_a - keys_b, keys_b - keys_a) if ra and rb else (set(), set())
    if only_a or only_b:
        diffs += 1
        print(f"runs.json: fields only in {a}: {sorted(only_a)}, only in {b}: {sorted(only_b)}")
    for x, y in zip(ra, rb):
        keys = (set(x) | set(y)) - TIMING_FIELDS - only_a - only_b
        fields += len(keys)
        for k in sorted(keys):
            if x.get(k) != y.get(k):
                diffs += 1
                if diffs <= shown:
                    print(f"runs.json {x.get('scene')} {x.get('method')}: {k}: {x.get(k)!r} vs {y.get(k)!r}")
        if [s for s, _ in x.get("stage_ms", [])] != [s for s, _ in y.get("stage_ms", [])]:
            diffs += 1
            if diffs <= shown:
                print(f"runs.json {x.get('scene')} {x.get('method')}: the stages differ")
    print(f"runs.json: {min(len(ra), len(rb))} runs, {fields} fields compared (timings dropped), {diffs} differences")
    return diffs


def main():
    if len(sys.argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    a, b = sys.argv[1:]
    if os.path.isdir(a) and os.path.isdir(b):
        diffs = compare_csv(os.path.join(a, "runs.csv"), os.path.join(b, "runs.csv"), 20)
        ja, jb = os.path.join(a, "runs.json"), os.path.join(b, "runs.json")
        if os.path.exists(ja) and os.path.exists(jb):
            diffs += compare_json(ja, jb, 20)
    else:
        diffs = compare_csv(a, b, 20)
    return 0 if diffs == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
