#!/usr/bin/env python3
"""The held-out heading table of docs/joint.md ("Figures"): `tier2 simulate --body --heading`
on the walk (nominal mounts, 1.75 m wearer), seeds 3-7, mean over the seeds, for each chip
grade and magnetic field.

Usage: python3 docs/heading_table.py TIER2 [SEEDS]   (SEEDS default 3,4,5,6,7)
Prints the markdown table; the last column is the pelvis the legs place, its final error per
distance walked (mean over the seeds).
"""
import json, os, subprocess, sys, tempfile

tier2 = sys.argv[1]
seeds = [int(s) for s in (sys.argv[2] if len(sys.argv) > 2 else "3,4,5,6,7").split(",")]
chips = [("perfect", ["--ideal-sensors"]), ("jig-calibrated", ["--calibrated"]), ("datasheet", [])]
fields = ["clean", "indoor"]
modes = ["compass", "joints", "no-compass"]
segments = [("torso", "torso"), ("r. thigh", "right_thigh"), ("r. shin", "right_shin"),
            ("l. shin", "left_shin"), ("r. forearm", "right_forearm")]


def run(seed, flags, field):
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run(
            [tier2, "simulate", "--motion", "walk", "--seed", str(seed), "--duration", "60",
             "--body", "--mounting", "nominal", *flags, "--magnetic", field, "--heading", ",".join(modes), "--json",
             "--out", os.path.join(d, "w.mcap")],
            check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        doc = json.loads(line)
        if "modes" in doc:
            return {m["heading"]: m for m in doc["modes"]}
    sys.exit(f"seed {seed} {field}: no heading report in tier2's output")


def mean(xs):
    return sum(xs) / len(xs)


head = ["chips", "field", "heading"] + [s for s, _ in segments] + ["limb/T", "hip rot.", "knee",
                                                                     "shoulder plane", "drift %"]
print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
for chip, flags in chips:
    for field in fields:
        runs = [run(s, flags, field) for s in seeds]
        for mode in modes:
            ms = [r[mode] for r in runs]
            seg = [mean([dict(m["segment_heading_deg"])[key] for m in ms]) for _, key in segments]
            row = seg + [mean([m[k] for m in ms]) for k in
                         ["limb_relative_heading_deg", "hip_rotation_deg", "knee_flexion_deg",
                          "shoulder_plane_deg"]]
            drift = mean([m["root"]["drift_percent"] for m in ms])
            print(f"| {chip} | {field} | {mode} | " + " | ".join(f"{v:.2f}" for v in row)
                  + f" | {drift:.2f} |", flush=True)
