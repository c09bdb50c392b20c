#!/usr/bin/env python3
"""Writes pandas_imu.csv: an IMU log as pandas writes it by default (`DataFrame.to_csv(path)`:
the index as an unnamed first column), for `tests/fuse.rs`.

A level board turning about the vertical at 0.5 rad/s for 10 s at 50 Hz, heading
psi = 0.5 t (board x from east towards north), in the earth field of docs/frames.md
(20 uT north, 40 uT down), exact values (no noise). Columns deliberately out of the usual order
with an extra `label` column. Requires pandas (pip install pandas).
"""
import math, os
import pandas as pd

rate, w = 50.0, 0.5
rows = []
for i in range(int(10 * rate)):
    t = i / rate
    psi = w * t
    # Field in board axes: the ENU field (0, 20, -40) rotated by -psi about z.
    mx, my = 20.0 * math.sin(psi), 20.0 * math.cos(psi)
    rows.append({"label": "turn", "t": t, "ax": 0.0, "ay": 0.0, "az": 9.81,
                 "gx": 0.0, "gy": 0.0, "gz": w, "mx": mx, "my": my, "mz": -40.0})
pd.DataFrame(rows).to_csv(os.path.join(os.path.dirname(os.path.abspath(__file__)), "pandas_imu.csv"))
