#!/usr/bin/env python3
"""Re-decide an evaluation's robust runs at other decision margins, and the height's tails.

  scripts/redecide.py EVAL_DIR DATASET_DIR [--height-sigmas K ...] [--extent-sigmas K]

EVAL_DIR holds a `stepover eval` runs.csv; DATASET_DIR the pairs it measured (each pair's
robot.json). Over the detected robust runs, with the same measurements and sigmas: the
planned step height (height + K_h sigma_h + clearance) and step length (extent along the
walk + K_x max(sigma_l, sigma_w) + foot + 2 clearance) are rebuilt from runs.csv's, which
used `decision_sigmas_height` and `decision_sigmas` (--was-height, --was-extent); a run is
unsafe as eval/metrics.cc counts it (crossable said where the truth is not, or a step below
the true height + clearance). Prints, per height margin, the unsafe runs and the crossable
boxes called not crossable; then how many runs have height error / sigma below -2 .. -6."""
import argparse
import csv
import json
import os


def truthy(v):
    return v in ("1", "true", "True")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("eval_dir")
    ap.add_argument("dataset_dir")
    ap.add_argument("--height-sigmas", type=float, nargs="+", default=[3.0, 3.5, 4.0, 4.5, 5.0])
    ap.add_argument("--extent-sigmas", type=float, default=3.0)
    ap.add_argument("--was-height", type=float, default=4.5)
    ap.add_argument("--was-extent", type=float, default=3.0)
    a = ap.parse_args()
    runs = [r for r in csv.DictReader(open(os.path.join(a.eval_dir, "runs.csv")))
            if r["method"] == "robust" and truthy(r["detected"]) and r["sigma_height_m"] not in ("", "nan")]
    robots = {r["scene"]: json.load(open(os.path.join(a.dataset_dir, r["scene"], "robot.json"))) for r in runs}
    for kh in a.height_sigmas:
        unsafe, called_not, crossable = [], 0, 0
        for r in runs:
            rob = robots[r["scene"]]
            sh = float(r["sigma_height_m"])
            sx = max(float(r["sigma_length_m"]), float(r["sigma_width_m"]))
            h = float(r["step_height_m"]) + (kh - a.was_height) * sh
            l = float(r["step_length_m"]) + (a.extent_sigmas - a.was_extent) * sx
            c = h <= rob["max_step_height"] and l <= rob["max_step_length"]
            gt = truthy(r["gt_crossable"])
            crossable += gt
            called_not += gt and not c
            if c and (not gt or h < float(r["gt_step_height_m"])):
                unsafe.append(r["scene"])
        print("height %.1f sigma, extent %.1f: unsafe %d %s, crossable called not %d of %d"
              % (kh, a.extent_sigmas, len(unsafe), unsafe, called_not, crossable))
    z = sorted(float(r["err_height_mm"]) / 1000 / float(r["sigma_height_m"]) for r in runs)
    print("%d runs; height error / sigma below: " % len(z)
          + ", ".join("%g: %d" % (k, sum(x < k for x in z)) for k in (-2, -3, -3.5, -4, -4.5, -6)))
    print("lowest:", ", ".join("%.1f" % x for x in z[:5]))


if __name__ == "__main__":
    main()
