#!/usr/bin/env python3
"""MEKF-acc's sample pairs per second (Weygers & Kok 2020, `dfjimu`'s compiled Cython) on each
trial, to set beside `cargo bench -p fusion --bench joint` (group `joint-trials`, the same
trials) in the same session (docs/joint.md, "Speed").

Usage: python3 fusion/benches/joint_mekf_acc.py [DATA_DIR] [RUNS]
(defaults ../shared/data/joints, 9). Calls MEKF-acc as joint_eval.py does (same arguments, the
trial's lever arms); prints each trial's median and fastest run, then the median over trials.
Pin it and the bench to one core (`taskset -c 1 ...`, both): unpinned, this timing moved by a
factor of two from one hour to the next on a 2-core VM.
"""
import gzip, json, os, statistics, sys, time

import numpy as np
from dfjimu import mekf_acc

data = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/joints"
runs = int(sys.argv[2]) if len(sys.argv) > 2 else 9


def load(path):
    with gzip.open(path, "rt") as f:
        next(f)
        return np.loadtxt(f, delimiter=",", ndmin=2)


rates = []
for trial, m in sorted(json.load(open(os.path.join(data, "trials.json"))).items()):
    a = load(os.path.join(data, trial + ".a.csv.gz"))
    b = load(os.path.join(data, trial + ".b.csv.gz"))
    args = (a[:, 1:4], b[:, 1:4], a[:, 4:7], b[:, 4:7], np.array(m["r_a_m"]),
            np.array(m["r_b_m"]), m["rate_hz"], np.array([1.0, 0, 0, 0]))
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        mekf_acc(*args)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    rates.append(len(a) / med)
    print(f"MEKF-acc {trial}: {len(a)} pairs, median {med * 1e3:.1f} ms, {len(a) / med / 1e3:.0f} k pairs/s "
          f"(fastest {min(times) * 1e3:.1f} ms, {len(a) / min(times) / 1e3:.0f} k/s)")
print(f"MEKF-acc, median over the trials: {statistics.median(rates) / 1e3:.0f} k pairs/s")
