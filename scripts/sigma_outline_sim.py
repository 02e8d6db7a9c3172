#!/usr/bin/env python3
"""A candidate calibration of the robust method's sigmas, simulated on evaluations.

  scripts/sigma_outline_sim.py --tune EVAL_DIR MEASURE_DIR DATASET_DIR
                               [--test EVAL_DIR MEASURE_DIR DATASET_DIR]
                               [--ci EVAL_DIR MEASURE_DIR DATASET_DIR]
                               [--scale K --c C --s0 S0 | --grid]

EVAL_DIR holds an evaluation's runs.csv; MEASURE_DIR one `stepover measure` output per pair,
named after the scene, from the same code and data:

  for p in DATASET_DIR/*/; do s=$(basename $p)
    stepover measure $p --method robust --threads 1 --out MEASURE_DIR/$s.json; done

(a run whose length differs from runs.csv's is left out and counted). The candidate: each
sigma that is not the "unknown" extent's (>= 160 mm) becomes

  hypot(K sigma, C sqrt(max(0, s^2 - S0^2)) Z / f)

on every axis, where s is the box fit's silhouette scale (px, 1.4826 x the median distance
of the outline to the fitted box), Z its mean depth and f the focal length (calib.yml's P1);
the second term only where the fit has no outline term of its own (`sigma_outline` 0: image
edges placed it). K shrinks the near-constant edge term that makes the bulk's sigmas too
wide; the second term widens the fits whose outline the box does not explain, where the
misses beyond 2 sigma lie. Prints, per half, the 1- and 2-sigma coverage per axis before and
with the candidate, and the bulk's and the tail's figures behind it. --grid searches K, C
and S0 on the tune half for the setting that meets the goals (eval/bounds/goals.json:
1-sigma 60-80 %, 2-sigma at least 93 %, every axis) or else comes nearest (fewest coverage points short of the goals,
summed over the axes), and reports that one on the test half. The decisions
(made on the upper bound with the sigmas) are not simulated. --ci adds a third set, the CI
sweep's draws (scenes/sweeps/ci_broad.json), reported like the test half. Each set also gets
the runs beyond 2 sigma and beyond 5 mm by silhouette-scale band, among the fits placed by
image edges: how well the scale tells the tail from the bulk, and the runs with another of
the box fit's solves (box_fit.solves) within 5 % of the kept one's cost and an extent more
than 3 mm from it. --alt-grid searches a term from that spread in place of the outline's."""
import argparse
import csv
import itertools
import json
import math
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_table import quantile, truthy  # noqa: E402

AXES = ("length", "width", "height")
UNKNOWN_MM = 160.0  # the "unknown" extent's sigma is 166.7 mm (its range / sqrt(12))
GOALS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "eval", "bounds", "goals.json")


def coverage_goals():
    """Per axis, (1-sigma min, 1-sigma max, 2-sigma min) in %, from eval/bounds/goals.json."""
    with open(GOALS) as f:
        bounds = [b for b in json.load(f)["bounds"] if b["method"] == "robust"]
    def bound(metric, axis):
        return next(b for b in bounds if b["metric"] == metric and b["axis"] == axis)
    return [(100 * bound("sigma_coverage.1", a)["min"], 100 * bound("sigma_coverage.1", a)["max"],
             100 * bound("sigma_coverage.2", a)["min"]) for a in AXES]


GOALS_PCT = coverage_goals()


def focal(dataset, scene):
    with open(os.path.join(dataset, scene, "calib.yml")) as f:
        m = re.search(r"P1:.*?data:\s*\[\s*([-0-9.eE+]+)", f.read(), re.S)
    return float(m.group(1))


def load(eval_dir, measure_dir, dataset):
    with open(os.path.join(eval_dir, "runs.csv"), newline="") as f:
        rows = [r for r in csv.DictReader(f)
                if r["method"] == "robust" and truthy(r["detected"]) and r["sigma_length_m"] not in ("", "nan")]
    out, missing, differ = [], 0, 0
    for r in rows:
        path = os.path.join(measure_dir, r["scene"] + ".json")
        if not os.path.exists(path):
            missing += 1
            continue
        with open(path) as f:
            m = json.load(f)
        if not m.get("obstacles") or abs(m["obstacles"][0]["length"] - float(r["meas_length_m"])) > 1e-6:
            differ += 1
            continue
        b = m["stages"]["box_fit"]
        out.append({"scene": r["scene"],
                    "e": [float(r["err_%s_mm" % a]) for a in AXES],
                    "s": [1000 * float(r["sigma_%s_m" % a]) for a in AXES],
                    "sil": b.get("silhouette_scale_px", 0.0), "outline": b.get("sigma_outline", 0.0),
                    "z": b.get("mean_depth", 0.0), "f": focal(dataset, r["scene"]),
                    "fit_sigma": [1000 * x for x in b.get("sigma", [0, 0, 0])],
                    "fit_cov": [1000 * x for x in b.get("sigma_cov", [0, 0, 0])],
                    "final_length": 1000 * m["obstacles"][0]["sigma_length"],
                    "before_free_space": 1000 * m["stages"].get("decision", {}).get("free_space", {}).get(
                        "sigma_before", [float("nan")])[0],
                    "alternatives": alternatives(b)})
    print("%s: %d runs (%d without a measurement, %d whose measurement differs from runs.csv)"
          % (eval_dir, len(out), missing, differ))
    return out


def extents_mm(box):
    x, y, z = box["size"]
    return (1000 * max(x, y), 1000 * min(x, y), 1000 * z)


def alternatives(box_fit):
    """The box fit's other solves (box_fit.solves, finite and run to the end): each one's cost
    over the kept fit's, and how far its length, width and height lie from the kept fit's (mm)."""
    kept, cost = extents_mm(box_fit["fitted"]), max(box_fit["final_cost"], 1e-300)
    return [(s["final_cost"] / cost, [abs(a - k) for a, k in zip(extents_mm(s["box"]), kept)])
            for s in box_fit.get("solves", []) if s["finite"] and not s["abandoned"]]


def spread(d, ratio):
    """Per axis, the largest distance of a solve costing at most `ratio` x the kept one's (mm)."""
    out = [0.0, 0.0, 0.0]
    for r, diff in d["alternatives"]:
        if r <= ratio:
            out = [max(o, x) for o, x in zip(out, diff)]
    return out


def sigma(d, ax, k, c, s0):
    """The outline candidate: hypot(K sigma, C sqrt(max(0, s^2 - S0^2)) Z / f)."""
    t = 0.0
    if d["outline"] == 0:
        t = c * math.sqrt(max(0.0, d["sil"] ** 2 - s0 ** 2)) * d["z"] / d["f"] * 1000
    return math.hypot(k * d["s"][ax], t)


def alt_sigma(d, ax, k, ratio, c):
    """The solves' candidate: hypot(K sigma, C x the spread of the solves within `ratio`)."""
    return math.hypot(k * d["s"][ax], c * spread(d, ratio)[ax])


def coverage(data, candidate=None, *params):
    """Per axis, the 1- and 2-sigma coverage (%) with the sigmas as reported, or as the
    candidate function (sigma or alt_sigma, with its params) makes them; the "unknown"
    extent's sigma is kept either way."""
    def s(d, ax):
        if candidate is None or d["s"][ax] >= UNKNOWN_MM:
            return d["s"][ax]
        return candidate(d, ax, *params)
    res = []
    for ax in range(3):
        within = [abs(d["e"][ax]) / s(d, ax) for d in data]
        res.append((100.0 * sum(x <= 1 for x in within) / len(within), 100.0 * sum(x <= 2 for x in within) / len(within)))
    return res


def shortfall(cov):
    """Coverage points short of the goals, summed over the axes."""
    return sum(max(0.0, a - hi1) + max(0.0, lo1 - a) + max(0.0, lo2 - b) for (a, b), (lo1, hi1, lo2) in zip(cov, GOALS_PCT))


def meets(cov):
    return shortfall(cov) == 0


def search(data, candidate, grid):
    """The setting of the grid (a product of value lists) that meets the goals on `data`, or
    else comes nearest: (meets, shortfall, setting, coverage)."""
    best = None
    for setting in itertools.product(*grid):
        cov = coverage(data, candidate, *setting)
        key = (meets(cov), -shortfall(cov))
        if best is None or key > best[0]:
            best = (key, setting, cov)
    (met, short), setting, cov = best
    return met, -short, setting, cov


def show(cov):
    return " / ".join("%.0f %% | %.0f %%" % (a, b) for a, b in cov)


def bulk_and_tail(data):
    bulk, tail = [], []
    for d in data:
        beyond = any(abs(d["e"][ax]) > 2 * d["s"][ax] and d["s"][ax] < UNKNOWN_MM for ax in range(3))
        (tail if beyond else bulk).append(d)
    print("  runs within 2 sigma on every axis: %d; beyond on one: %d" % (len(bulk), len(tail)))
    for ax, name in enumerate(AXES):
        r = [abs(d["e"][ax]) / d["s"][ax] for d in bulk if d["s"][ax] < UNKNOWN_MM]
        print("  %s, the former: |error| / sigma median %.2f, 68th percentile %.2f; sigma median %.2f mm, |error| median %.2f mm"
              % (name, quantile(sorted(r), 0.5), quantile(sorted(r), 0.68),
                 statistics.median(d["s"][ax] for d in bulk if d["s"][ax] < UNKNOWN_MM),
                 statistics.median(abs(d["e"][ax]) for d in bulk)))
        print("    the box fit's sigma median %.2f mm, of it the covariance's %.2f mm"
              % (statistics.median(d["fit_sigma"][ax] for d in bulk), statistics.median(d["fit_cov"][ax] for d in bulk)))
    # The decision's free-space bound: sigma >= room / 3, the room in 5 mm bands.
    raised = [d for d in data if d["final_length"] > d["before_free_space"] + 1e-9]
    banded = [d for d in data
              if round(3 * d["final_length"]) > 0 and abs(3 * d["final_length"] - 5 * round(3 * d["final_length"] / 5)) < 1e-6]
    print("  length sigmas raised after the box fit: %d of %d; a multiple of 5 mm / 3: %d"
          % (len(raised), len(data), len(banded)))
    if tail:
        print("  silhouette scale median: %.1f px within 2 sigma, %.1f px beyond"
              % (statistics.median(d["sil"] for d in bulk), statistics.median(d["sil"] for d in tail)))
    if any(d["alternatives"] for d in data):
        far = [d for d in data if max(spread(d, 1.05)) > 3]
        print("  another solve within 5 %% of the kept fit's cost, an extent > 3 mm off: %d of the %d runs beyond 2 sigma, "
              "%d of the %d within" % (sum(d in far for d in tail), len(tail), sum(d in far for d in bulk), len(bulk)))
    for lo, hi in ((0.0, 1.5), (1.5, 3.5), (3.5, math.inf)):
        band = [d for d in data if lo <= d["sil"] < hi and d["outline"] == 0]
        beyond = sum(any(abs(d["e"][ax]) > 2 * d["s"][ax] for ax in range(3)) for d in band)
        large = sum(max(abs(x) for x in d["e"]) > 5 for d in band)
        print("  silhouette scale %.1f-%s px, edge-placed fits: %d runs, beyond 2 sigma on an axis %d (%.0f %%), "
              "|error| > 5 mm on an axis %d (%.0f %%)"
              % (lo, "%.1f" % hi if hi < math.inf else "", len(band), beyond, 100.0 * beyond / max(1, len(band)),
                 large, 100.0 * large / max(1, len(band))))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tune", nargs=3, required=True, metavar=("EVAL_DIR", "MEASURE_DIR", "DATASET_DIR"))
    ap.add_argument("--test", nargs=3, metavar=("EVAL_DIR", "MEASURE_DIR", "DATASET_DIR"))
    ap.add_argument("--ci", nargs=3, metavar=("EVAL_DIR", "MEASURE_DIR", "DATASET_DIR"))
    ap.add_argument("--scale", type=float, default=0.6)
    ap.add_argument("--c", type=float, default=2.0)
    ap.add_argument("--s0", type=float, default=1.5)
    ap.add_argument("--grid", action="store_true")
    ap.add_argument("--alt-grid", action="store_true",
                    help="also search hypot(K sigma, C x the spread of the box fit's other solves) on the tune half "
                         "(needs measurements whose box_fit has `solves`)")
    a = ap.parse_args()
    tune = load(*a.tune)
    test = load(*a.test) if a.test else None
    ci = load(*a.ci) if a.ci else None
    k, c, s0 = a.scale, a.c, a.s0
    if a.grid:
        met, _, (k, c, s0), _ = search(tune, sigma, ((0.4, 0.45, 0.5, 0.55, 0.6, 0.7, 0.8, 0.9, 1.0),
                                                     (0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0), (1.5, 2.5, 4.0)))
        print("grid on the tune half: K %.2f, C %.1f, S0 %.1f px (%s the goals there)"
              % (k, c, s0, "meets" if met else "does not meet"))
    if a.alt_grid:
        met, short, setting, _ = search(tune, alt_sigma, ((0.4, 0.5, 0.6, 0.7, 0.8, 1.0), (1.05, 1.2, 1.5, 2.0, 3.0),
                                                          (0.25, 0.5, 0.75, 1.0, 1.5)))
        print("the solves' spread in place of the outline term, grid on the tune half: K %.2f, solves within %.2f x "
              "the kept cost, C %.2f: %s the goals there (%.1f coverage points short; the outline term's nearest: %.1f)"
              % (setting + ("meets" if met else "does not meet", short, shortfall(coverage(tune, sigma, k, c, s0)))))
        for name, data in (("tune", tune), ("test", test), ("ci", ci)):
            if data:
                print("  %s: %s" % (name, show(coverage(data, alt_sigma, *setting))))
    print("\n1- and 2-sigma coverage per axis (length / width / height), before and with K %.2f, C %.1f, S0 %.1f px:"
          % (k, c, s0))
    for name, data in (("tune", tune), ("test", test), ("ci", ci)):
        if not data:
            continue
        before, after = coverage(data), coverage(data, sigma, k, c, s0)
        print("%s, %d runs: before %s; with it %s%s" % (name, len(data), show(before), show(after),
                                                         " (meets the goals)" if meets(after) else ""))
        bulk_and_tail(data)


if __name__ == "__main__":
    main()
