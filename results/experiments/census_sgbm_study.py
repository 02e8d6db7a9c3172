#!/usr/bin/env python3
"""Pools census_sgbm_study.cc's per-pair counts over a split and by noise and exposure.

  census_sgbm_study.py STUDY_OUTPUT EVAL_DIR/runs.csv

runs.csv (an evaluation of the same pairs) gives each pair's factors."""
import collections
import csv
import sys

rows = {r["scene"]: r for r in csv.DictReader(open(sys.argv[2])) if r["method"] == "robust"}
# Per group and matcher: the six pixel counts, the ms, the pairs.
acc = collections.defaultdict(lambda: collections.defaultdict(lambda: [0.0] * 8))
pairs = collections.Counter()
for line in open(sys.argv[1]):
    path, name, *c = line.split()
    scene = path.rstrip("/").split("/")[-1]
    if scene not in rows:
        continue
    pairs[name] += 1
    for group in ("all", "noise: " + rows[scene]["noise"], "exposure: " + rows[scene]["exposure"]):
        a = acc[group][name]
        for i, x in enumerate(map(float, c)):
            a[i] += x
        a[7] += 1
print("%d pairs per matcher. Pixel counts pooled over the pairs.\n" % max(pairs.values()))
print("| pairs | matcher | box covered | box within 1 px | floor covered | floor within 1 px | ms per pair |")
print("|---|---|---|---|---|---|---|")
for group in sorted(acc, key=lambda g: (g != "all", g)):
    for name, a in sorted(acc[group].items(), reverse=True):
        print("| %s | %s | %.1f %% | %.1f %% | %.1f %% | %.1f %% | %.0f |"
              % (group, name, 100 * a[1] / a[0], 100 * a[2] / a[0], 100 * a[4] / a[3], 100 * a[5] / a[3], a[6] / a[7]))
