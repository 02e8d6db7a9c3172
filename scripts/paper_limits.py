#!/usr/bin/env python3
"""The paper method by kind of box, from an evaluation folder's runs.csv (results/accuracy.md,
"What limits the paper method").

  scripts/paper_limits.py DIR [DIR ...]

Per folder: the paper method's runs in issue 12's envelope (saturated box colour, textured
box, at most 0.8 m ahead: the "where" of eval/bounds/goals.json's paper detection bound), detected and |error| p95 per axis (% of
the true extent, detected runs); then every run by kind of box (the envelope, saturated
plain, saturated textured beyond 0.8 m, muted, grey): runs, detected, masks with IoU below
0.5, |error| median and p95 per axis (%), the stages the undetected stopped at; then the
envelope's runs with a mask of IoU >= 0.5, split at 10 SIFT matches after RANSAC.
Medians and p95 interpolate linearly (as numpy and scripts/accuracy_table.py)."""
import collections
import csv
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_table import quantile, truthy  # noqa: E402

AXES = ("length", "width", "height")
GOALS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "eval", "bounds", "goals.json")


def envelope_where():
    """The paper method's envelope as the goals define it: the "where" of its detection bound."""
    with open(GOALS) as f:
        bounds = json.load(f)["bounds"]
    return next(b["where"] for b in bounds if b["method"] == "paper" and b["metric"] == "detection_rate")


ENVELOPE = envelope_where()


def in_envelope(r):
    """A row inside ENVELOPE: each key's value one of the listed, or within [lo, hi] for numbers."""
    for key, allowed in ENVELOPE.items():
        v = r[key]
        if isinstance(allowed[0], str):
            if v not in allowed:
                return False
        elif not allowed[0] <= float(v) <= allowed[1]:
            return False
    return True


def kind(r):
    if in_envelope(r):
        return 0, "the envelope: saturated, textured, <= 0.8 m"
    if r["box_colour"].startswith("sat_"):
        return (1, "saturated, plain") if r["box_texture"] == "plain" else (2, "saturated, textured, > 0.8 m")
    return (3, "muted colour") if r["box_colour"].startswith("muted") else (4, "grey")


def errors(rs, ax):
    return [abs(float(r["err_%s_pct" % ax])) for r in rs if truthy(r["detected"])]


def iou(r):
    return float(r["seg_iou"]) if r["seg_iou"] else 0.0


def main(argv):
    for d in argv:
        rows = [r for r in csv.DictReader(open(d + "/runs.csv")) if r["method"] == "paper"]
        env = [r for r in rows if in_envelope(r)]
        det = [r for r in env if truthy(r["detected"])]
        print("%s: envelope %d runs, detected %.1f %%, |error| p95 L / W / H %s %%" % (
            d, len(env), 100.0 * len(det) / max(1, len(env)),
            " / ".join("%.1f" % quantile(errors(env, ax), 0.95) for ax in AXES)))
        print()
        print("| boxes | runs | detected | mask IoU < 0.5 | L / W / H median % | L / W / H p95 % | undetected at |")
        print("|---|---|---|---|---|---|---|")
        groups = collections.defaultdict(list)
        for r in rows:
            groups[kind(r)].append(r)
        for (_, name), rs in sorted(groups.items()):
            n_det = sum(1 for r in rs if truthy(r["detected"]))
            stops = collections.Counter(r["reason"].split(":")[0] for r in rs if not truthy(r["detected"]))
            print("| %s | %d | %.0f %% | %d | %s | %s | %s |" % (
                name, len(rs), 100.0 * n_det / len(rs), sum(1 for r in rs if iou(r) < 0.5),
                " / ".join("%.1f" % quantile(errors(rs, ax), 0.5) for ax in AXES),
                " / ".join("%.0f" % quantile(errors(rs, ax), 0.95) for ax in AXES),
                ", ".join("%s %d" % kv for kv in stops.most_common(3))))
        print()
        good = [r for r in det if iou(r) >= 0.5]
        for name, rs in (("< 10 RANSAC inliers", [r for r in good if int(r["inliers"] or 0) < 10]),
                         (">= 10 RANSAC inliers", [r for r in good if int(r["inliers"] or 0) >= 10])):
            print("envelope, mask IoU >= 0.5, %s: %d runs, |error| median L / W / H %s %%, p95 %s %%" % (
                name, len(rs), " / ".join("%.1f" % quantile(errors(rs, ax), 0.5) for ax in AXES),
                " / ".join("%.1f" % quantile(errors(rs, ax), 0.95) for ax in AXES)))
        und = [r for r in env if not truthy(r["detected"])]
        print("envelope: %d undetected, %d of them with a mask of IoU < 0.5" % (
            len(und), sum(1 for r in und if iou(r) < 0.5)))
        print()


if __name__ == "__main__":
    main(sys.argv[1:])
