#!/usr/bin/env python3
"""Per-run changes of |error| between two evaluations of the same scenes (results/accuracy.md).

  scripts/axis_changes.py BEFORE AFTER [--method robust] [--by 3] [--list 8]

BEFORE, AFTER: evaluation folders (or their runs.csv). An axis-run is one run's length, width or
height; it is better (worse) when its |error| fell (rose) by more than --by mm. Prints the counts,
how many runs changed detection or crossing decision, and the --list largest changes each way."""
import argparse
import csv
import os


def load(path, method):
    if os.path.isdir(path):
        path = os.path.join(path, "runs.csv")
    with open(path, newline="") as f:
        return {r["scene"]: r for r in csv.DictReader(f) if r["method"] == method}


def number(x):
    try:
        return float(x)
    except ValueError:
        return float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--method", default="robust")
    ap.add_argument("--by", type=float, default=3.0)
    ap.add_argument("--list", type=int, default=8)
    a = ap.parse_args()
    before, after = load(a.before, a.method), load(a.after, a.method)
    changes, detection, decision = [], 0, 0
    for scene, x in before.items():
        y = after.get(scene)
        if y is None:
            continue
        detection += x["detected"] != y["detected"]
        decision += x["crossable"] != y["crossable"]
        for ax in ("length", "width", "height"):
            ea, eb = abs(number(x[f"err_{ax}_mm"])), abs(number(y[f"err_{ax}_mm"]))
            if ea == ea and eb == eb and abs(eb - ea) > a.by:
                changes.append((eb - ea, scene, ax, ea, eb))
    changes.sort()
    better = [c for c in changes if c[0] < 0]
    worse = [c for c in changes if c[0] > 0]
    print(f"{len(before)} runs: better {len(better)}, worse {len(worse)} (axis-runs, by > {a.by:g} mm); "
          f"detection changed {detection}; decision changed {decision}")
    for c in better[:a.list] + worse[::-1][:a.list]:
        print("  %+8.1f %s %s %.1f -> %.1f" % c)


if __name__ == "__main__":
    main()
