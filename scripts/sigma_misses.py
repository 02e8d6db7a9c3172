#!/usr/bin/env python3
"""Where an evaluation's robust sigmas miss, from its runs.csv.

  scripts/sigma_misses.py EVAL_DIR [EVAL_DIR ...] [--thin LO HI]

Over the detected robust runs that report a sigma, per axis (length, width): the runs
whose |error| exceeds 2 sigma, how many of them are fits too large (error > 0) or too
small, and how many are over 30 mm, 5-30 mm, under 5 mm off. Then the thin fits: runs whose
fitted length or width lies in [LO, HI) m (default 0.005-0.03), with the error of their
largest extent and the sigma of their thin one. Tabulates results/accuracy.md's figures on
collapsed fits and on the misses."""
import argparse
import csv


def truthy(v):
    return v in ("1", "true", "True")


def runs(folder):
    with open(folder + "/runs.csv", newline="") as f:
        return [r for r in csv.DictReader(f)
                if r["method"] == "robust" and truthy(r["detected"]) and r["sigma_length_m"] not in ("", "nan")]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("eval_dirs", nargs="+")
    ap.add_argument("--thin", type=float, nargs=2, default=[0.005, 0.03])
    a = ap.parse_args()
    lo, hi = a.thin
    for d in a.eval_dirs:
        R = runs(d)
        print(f"{d}: {len(R)} detected robust runs with a sigma")
        for ax in ("length", "width"):
            miss = [r for r in R if abs(float(r[f"err_{ax}_mm"])) > 2000 * float(r[f"sigma_{ax}_m"])]
            e = [float(r[f"err_{ax}_mm"]) for r in miss]
            print(f"  {ax}: {len(miss)} outside 2 sigma; too large {sum(x > 0 for x in e)}, too small "
                  f"{sum(x < 0 for x in e)}; over 30 mm {sum(abs(x) > 30 for x in e)}, 5-30 mm "
                  f"{sum(5 < abs(x) <= 30 for x in e)}, under 5 mm {sum(abs(x) <= 5 for x in e)}")
        thin = []
        for r in R:
            L, W = float(r["meas_length_m"]), float(r["meas_width_m"])
            if lo <= min(L, W) < hi:
                t = "length" if L < W else "width"
                worst = max(abs(float(r["err_length_mm"])), abs(float(r["err_width_mm"])))
                thin.append((r["scene"], 1000 * min(L, W), worst, 1000 * float(r[f"sigma_{t}_m"])))
        print(f"  fits with an extent of {1000 * lo:g}-{1000 * hi:g} mm: {len(thin)}")
        for scene, ext, worst, sig in thin:
            print(f"    {scene}: {ext:.0f} mm; largest extent {worst:.0f} mm off; thin extent's sigma {sig:.1f} mm")


if __name__ == "__main__":
    main()
