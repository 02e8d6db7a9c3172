#!/usr/bin/env python3
"""The robust fits' yaw errors (results/accuracy.md, the box fit's diagonal start).

  scripts/yaw_errors.py MEASUREMENTS_DIR DATASET_DIR [--list N]

MEASUREMENTS_DIR: one SCENE.json per pair, the measurement.json of `stepover measure --method
robust DATASET_DIR/SCENE --out MEASUREMENTS_DIR/SCENE.json`. Per pair with an obstacle: the angle
between the first edge of the measured footprint (obstacles[0].footprint_floor, floor frame) and
that of the truth's (truth.json boxes[0].corners_world), modulo 90 deg (a box's footprint is the
same turned by a quarter). The floor frame is the world's up to the floor prior's error (under a
degree). Prints how many pairs are over 5 and 10 deg off, then the N worst."""
import argparse
import json
import math
import os


def edge_angle(corners):
    (x0, y0), (x1, y1) = corners[0][:2], corners[1][:2]
    return math.degrees(math.atan2(y1 - y0, x1 - x0))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("measurements")
    ap.add_argument("dataset")
    ap.add_argument("--list", type=int, default=10)
    a = ap.parse_args()
    rows = []
    for name in sorted(os.listdir(a.measurements)):
        if not name.endswith(".json"):
            continue
        scene = name[:-5]
        m = json.load(open(os.path.join(a.measurements, name)))
        if not m["obstacles"]:
            continue
        truth = json.load(open(os.path.join(a.dataset, scene, "truth.json")))["boxes"][0]
        d = (edge_angle(m["obstacles"][0]["footprint_floor"]) - edge_angle(truth["corners_world"])) % 90.0
        rows.append((min(d, 90.0 - d), scene))
    rows.sort(reverse=True)
    print(f"{len(rows)} pairs with an obstacle: {sum(r[0] > 5 for r in rows)} over 5 deg off in yaw, "
          f"{sum(r[0] > 10 for r in rows)} over 10 deg")
    for err, scene in rows[:a.list]:
        print(f"  {scene}: {err:.1f} deg")


if __name__ == "__main__":
    main()
