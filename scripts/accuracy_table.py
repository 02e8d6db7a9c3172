#!/usr/bin/env python3
"""The accuracy table of results/accuracy.md from evaluation folders' runs.csv.

  scripts/accuracy_table.py LABEL=DIR [LABEL=DIR ...] [--split test]

Per folder and method: runs, detected, |error| p95 / max per axis (mm, detected runs),
runs within 5 mm on both length and width, 1-sigma and 2-sigma coverage per axis (runs
reporting a sigma), unsafe decisions. p95 interpolates linearly between order statistics
(as numpy and stepover's summary.json)."""
import csv
import sys


def quantile(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    k = q * (len(xs) - 1)
    lo = int(k)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def p95(xs):
    return quantile(xs, 0.95)


def truthy(v):
    return v in ("1", "true", "True")


def main(argv):
    split = None
    folders = []
    i = 0
    while i < len(argv):
        if argv[i] == "--split":
            split = argv[i + 1]
            i += 2
            continue
        label, _, d = argv[i].partition("=")
        folders.append((label, d))
        i += 1
    print("| evaluation | method | runs | detected | L p95 / max mm | W p95 / max mm | H p95 / max mm "
          "| within 5 mm on L and W | 1-sigma coverage L/W/H | 2-sigma coverage L/W/H | unsafe |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for label, d in folders:
        rows = list(csv.DictReader(open(d + "/runs.csv")))
        if split:
            rows = [r for r in rows if r.get("split") == split]
        for method in sorted({r["method"] for r in rows}):
            rs = [r for r in rows if r["method"] == method]
            det = [r for r in rs if truthy(r["detected"])]
            cells = []
            for ax in ("length", "width", "height"):
                e = [abs(float(r["err_%s_mm" % ax])) for r in det]
                cells.append("%.1f / %.1f" % (p95(e), max(e)) if e else "-")
            within = sum(1 for r in det if abs(float(r["err_length_mm"])) <= 5 and abs(float(r["err_width_mm"])) <= 5)
            cov = {1: [], 2: []}
            for ax in ("length", "width", "height"):
                z = []
                for r in det:
                    try:
                        s = float(r["sigma_%s_m" % ax]) * 1000
                    except ValueError:
                        continue
                    if s > 0:
                        z.append(abs(float(r["err_%s_mm" % ax])) / s)
                for k in (1, 2):
                    cov[k].append("%.0f %%" % (100.0 * sum(1 for x in z if x <= k) / len(z)) if z else "-")
            unsafe = sum(1 for r in rs if truthy(r["unsafe"]))
            print("| %s | %s | %d | %.1f %% | %s | %s | %s | %d of %d | %s | %s | %d |" % (
                label, method, len(rs), 100.0 * len(det) / max(1, len(rs)), cells[0], cells[1], cells[2],
                within, len(rs), " / ".join(cov[1]), " / ".join(cov[2]), unsafe))


if __name__ == "__main__":
    main(sys.argv[1:])
