#!/usr/bin/env python3
"""Accuracy of two evaluations side by side (summary.json's `overall`, per method): mean and
p95 of |error| (mm) of height, length and width, detection rate, decision accuracy, unsafe
rate and disparity EPE, before -> after.

    scripts/summary_diff.py BEFORE/summary.json AFTER/summary.json
"""
import json
import sys

if len(sys.argv) != 3:
    sys.stderr.write(__doc__)
    sys.exit(2)
try:
    a, b = (json.load(open(p))["overall"] for p in sys.argv[1:])
except (OSError, ValueError, KeyError) as e:
    sys.stderr.write("summary_diff.py: %s\n" % e)
    sys.exit(2)
for m in sorted(set(a) & set(b)):
    print(m)
    for k in ("height", "length", "width"):
        ea, eb = a[m]["abs_error_mm"][k], b[m]["abs_error_mm"][k]
        print("  |error| %-6s mean %6.2f -> %6.2f mm   p95 %6.2f -> %6.2f mm" % (k, ea["mean"], eb["mean"], ea["p95"], eb["p95"]))
    for k in ("detection_rate", "decision_accuracy", "unsafe_rate", "disparity_epe_px"):
        if k in a[m] and k in b[m]:
            print("  %-18s %.4f -> %.4f" % (k, a[m][k], b[m][k]))
