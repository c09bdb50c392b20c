#!/usr/bin/env python3
"""MEKF-acc's sample pairs per second (Weygers & Kok 2020, `dfjimu`'s compiled Cython), to set
beside `cargo bench -p fusion --bench joint` in the same session (docs/joint.md, "Speed").

Usage: python3 fusion/benches/joint_mekf_acc.py [DATA_DIR] [TRIAL] [RUNS]
(defaults ../shared/data/joints, 3D_04, 7). Prints each run and the median, as joint_eval.py
calls it (same arguments, same lever arms).
"""
import gzip, json, os, statistics, sys, time

import numpy as np
from dfjimu import mekf_acc

data = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/joints"
trial = sys.argv[2] if len(sys.argv) > 2 else "3D_04"
runs = int(sys.argv[3]) if len(sys.argv) > 3 else 7


def load(path):
    with gzip.open(path, "rt") as f:
        next(f)
        return np.loadtxt(f, delimiter=",", ndmin=2)


m = json.load(open(os.path.join(data, "trials.json")))[trial]
a = load(os.path.join(data, trial + ".a.csv.gz"))
b = load(os.path.join(data, trial + ".b.csv.gz"))
args = (a[:, 1:4], b[:, 1:4], a[:, 4:7], b[:, 4:7], np.array(m["r_a_m"]), np.array(m["r_b_m"]),
        m["rate_hz"], np.array([1.0, 0, 0, 0]))
times = []
for _ in range(runs):
    t0 = time.perf_counter()
    mekf_acc(*args)
    times.append(time.perf_counter() - t0)
    print(f"{times[-1] * 1e3:.1f} ms")
med = statistics.median(times)
print(f"MEKF-acc {trial}: {len(a)} pairs, median {med * 1e3:.1f} ms, {len(a) / med / 1e3:.0f} k pairs/s "
      f"(fastest {min(times) * 1e3:.1f} ms, {len(a) / min(times) / 1e3:.0f} k/s)")
