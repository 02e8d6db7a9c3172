#!/usr/bin/env python3
"""Where an evaluation's robust sigmas miss, from its runs.csv.

  scripts/sigma_misses.py EVAL_DIR [EVAL_DIR ...] [--thin LO HI]

Over the detected robust runs that report a sigma, per axis (length, width): the runs
whose |error| exceeds 2 sigma, how many of them are fits too large (error > 0) or too
small, and how many are over 30 mm, 5-30 mm, under 5 mm off. Then the thin fits: runs whose
fitted length or width lies in [LO, HI) m (default 0.005-0.03), with the error of their
largest extent and the sigma of their thin one. Then the runs over 5 mm off on length or
width, by whether the miss is beyond 2 sigma and by the box's dense-disparity coverage
(10 %) and segmentation IoU (0.5); the scale of the sigmas that would put 93 % within 2 sigma,
the ratio of the 93rd to the 80th percentile of |error| / sigma (no scale meets both coverage
goals above 2), and the coverage by quarter of sigma;
the runs the unrefined fallback measured against the others (where runs.csv has
ms_refined_attempt); and, where runs.csv has floor_source and prior, the 2-sigma coverage by both. Tabulates
results/accuracy.md's figures on collapsed fits and on the misses."""
import argparse
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_table import quantile, truthy  # noqa: E402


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
        classes(R)


def z(r, ax):
    return abs(float(r[f"err_{ax}_mm"])) / (1000 * float(r[f"sigma_{ax}_m"]))


def classes(R):
    off = [r for r in R if max(abs(float(r["err_length_mm"])), abs(float(r["err_width_mm"]))) > 5]
    beyond = [r for r in off if max(z(r, "length"), z(r, "width")) > 2]
    within = [r for r in off if r not in beyond]

    def low_cov(r):
        return float(r["disp_coverage"] or "nan") < 0.1

    def found(r):
        return not low_cov(r) and float(r["seg_iou"] or "nan") >= 0.5

    print(f"  over 5 mm off on length or width: {len(off)}; beyond 2 sigma on one of them {len(beyond)} "
          f"(box coverage >= 10 % and IoU >= 0.5: {sum(found(r) for r in beyond)}; coverage < 10 %: "
          f"{sum(low_cov(r) for r in beyond)}); within 2 sigma {len(within)} (coverage < 10 %: "
          f"{sum(low_cov(r) for r in within)})")
    for ax in ("length", "width", "height"):
        zs = sorted(z(r, ax) for r in R)
        q80, q93 = (zs[min(len(zs) - 1, int(q * len(zs)))] for q in (0.80, 0.93))
        print(f"  {ax}: |e| / sigma at the 93rd percentile {q93:.2f}: a sigma scale of {q93 / 2:.2f} holds "
              f"93 % within 2 sigma, and then {100 * sum(x <= q93 / 2 for x in zs) / len(zs):.0f} % lie within 1; "
              f"at the 80th {q80:.2f}: both goals (1 sigma <= 80 %, 2 sigma >= 93 %) need q93 / q80 <= 2, "
              f"here {q93 / q80:.2f}")
        by_sigma = sorted(R, key=lambda r: float(r[f"sigma_{ax}_m"]))
        quarters = [by_sigma[k * len(R) // 4:(k + 1) * len(R) // 4] for k in range(4)]
        print(f"    by quarter of sigma, within 1 / 2 sigma: " + ", ".join(
            f"{100 * sum(z(r, ax) <= 1 for r in g) / len(g):.0f} / {100 * sum(z(r, ax) <= 2 for r in g) / len(g):.0f} %"
            for g in quarters if g))
    if R and "ms_refined_attempt" in R[0]:
        # The robust method's unrefined fallback (a refined_attempt stage: the refined
        # disparities left no obstacle, SGBM's own sub-pixel ones measured).
        def fallback(r):
            return r["ms_refined_attempt"] not in ("", "0", "nan")

        def larger(r):
            return max(abs(float(r["err_length_mm"])), abs(float(r["err_width_mm"])))

        for name, g in (("unrefined fallback", [r for r in R if fallback(r)]),
                        ("refined", [r for r in R if not fallback(r)])):
            if not g:
                continue
            m = [larger(r) for r in g]
            print(f"  {name}: {len(g)} runs, over 5 mm off on length or width {sum(x > 5 for x in m)}, median of "
                  f"the larger miss {quantile(m, 0.5):.1f} mm; beyond 2 sigma L / W / H "
                  + " / ".join(str(sum(z(r, ax) > 2 for r in g)) for ax in ("length", "width", "height")))
    if R and "floor_source" in R[0] and "prior" in R[0]:
        for src in ("fitted", "calib_updated", "calib"):
            for prior in ("exact", "typical", "poor"):
                g = [r for r in R if r["floor_source"] == src and r["prior"] == prior]
                if g:
                    cov = " ".join(f"{ax[0].upper()} {100 * sum(z(r, ax) <= 2 for r in g) / len(g):.0f} %"
                                   for ax in ("length", "width"))
                    print(f"  floor {src}, prior {prior}: {len(g)} runs, within 2 sigma {cov}")


if __name__ == "__main__":
    main()
