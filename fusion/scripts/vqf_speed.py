#!/usr/bin/env python3
"""VQF's C++ `updateBatch` speed (9-D samples/s) on one BROAD trial, median of N runs.

Usage: python3 fusion/scripts/vqf_speed.py data/broad/02_undisturbed_slow_rotation_B.imu.csv.gz [N]  (data/broad: bench/README.md)
Compare with `cargo bench -p fusion --bench quaternion` (quaternion_filter/9-D) run right
before or after on the same machine.
"""
import sys, time
import numpy as np, vqf

path = sys.argv[1]
runs = int(sys.argv[2]) if len(sys.argv) > 2 else 21
a = np.loadtxt(path, delimiter=",", skiprows=1)
gyr, acc, mag = (np.ascontiguousarray(a[:, i:i + 3]) for i in (1, 4, 7))
ts = []
for _ in range(runs):
    t0 = time.perf_counter()
    vqf.VQF(7.0 / 2000.0).updateBatch(gyr, acc, mag)
    ts.append(time.perf_counter() - t0)
ts.sort()
med = ts[len(ts) // 2]
print(f"VQF updateBatch 9-D: {len(gyr)} samples, median {med * 1e3:.2f} ms of {runs} runs "
      f"-> {len(gyr) / med / 1e6:.2f} M samples/s (best {len(gyr) / ts[0] / 1e6:.2f})")
