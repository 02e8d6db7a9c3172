#!/usr/bin/env python3
"""How well the robust fit's own figures flag its misses (results/accuracy.md, item 4).

  scripts/fit_figures_auc.py RUNS_CSV MEASUREMENTS_DIR [--scale K]

RUNS_CSV: an evaluation's runs.csv; MEASUREMENTS_DIR: one SCENE.json per pair, the
measurement.json of `stepover measure --method robust DATASET/SCENE --out DIR/SCENE.json`.
Over the detected robust runs with a sigma, per axis (length, width): the runs missed by more
than 2 sigma and 3 mm against the rest, and for each figure of the fit the area under the ROC
curve of telling them apart (0.5: not at all, 1: perfectly). Then the 1- and 2-sigma coverage
with K times the disagreement of the initial box (the points' minimum-area rectangle) and the
fit added to each sigma in quadrature (default K 0.5)."""
import argparse
import csv
import json
import math
import os


def runs(runs_csv, folder):
    out = []
    for r in csv.DictReader(open(runs_csv, newline="")):
        if r["method"] != "robust" or r["detected"] not in ("1", "true") or r["sigma_length_m"] in ("", "nan"):
            continue
        path = os.path.join(folder, r["scene"] + ".json")
        if not os.path.exists(path):
            continue
        m = json.load(open(path))
        if not m["obstacles"]:
            continue
        b, ob = m["stages"]["box_fit"], m["obstacles"][0]
        ini = sorted(b["initial"]["size"][:2], reverse=True)
        fit = sorted(b["fitted"]["size"][:2], reverse=True)
        out.append({
            "e": {"L": float(r["err_length_mm"]), "W": float(r["err_width_mm"])},
            "s": {"L": 1000 * ob["sigma_length"], "W": 1000 * ob["sigma_width"]},
            "disagreement": {"L": 1000 * abs(ini[0] - fit[0]), "W": 1000 * abs(ini[1] - fit[1])},
            "silhouette RMS": b.get("silhouette_rms_px", 0), "residual scale": b.get("residual_scale", 0),
            "edge RMS": b.get("edge_rms_px", 0), "calib floor": m["stages"]["floor_fit"].get("source", "") != "fitted",
        })
    return out


def auc(pos, neg):
    if not pos or not neg:
        return float("nan")
    return sum(sum((p > n) + 0.5 * (p == n) for n in neg) / len(neg) for p in pos) / len(pos)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs_csv")
    ap.add_argument("measurements")
    ap.add_argument("--scale", type=float, default=0.5)
    a = ap.parse_args()
    R = runs(a.runs_csv, a.measurements)
    print(f"{len(R)} detected robust runs with a sigma and a measurement.json")
    for ax in ("L", "W"):
        miss = [r for r in R if abs(r["e"][ax]) > max(3.0, 2 * r["s"][ax])]
        rest = [r for r in R if r not in miss]
        figs = [("disagreement", lambda r: r["disagreement"][ax])] + [
            (k, (lambda k: lambda r: float(r[k]))(k)) for k in ("silhouette RMS", "residual scale", "edge RMS", "calib floor")]
        print(f"  {ax}: {len(miss)} missed; AUC " + ", ".join(
            f"{name} {auc([f(r) for r in miss], [f(r) for r in rest]):.2f}" for name, f in figs))
        def within(k):
            return sum(abs(r["e"][ax]) <= k * math.hypot(r["s"][ax], a.scale * r["disagreement"][ax]) for r in R) / len(R)
        print(f"     with {a.scale:g} x the disagreement: 1-sigma {100 * within(1):.0f} %, 2-sigma {100 * within(2):.0f} %")


if __name__ == "__main__":
    main()
