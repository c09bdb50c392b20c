#!/usr/bin/env python3
"""Score a joint (relative-orientation) estimator on the dual-IMU trials of Weygers & Kok.

Dataset: I. Weygers, M. Kok, "Drift-Free Inertial Sensor-Based Joint Kinematics for Long-Term
Arbitrary Movements", IEEE Sensors Journal 20(14), 2020; published with the `dfjimu` package
(MIT). Fetch it by hand (see bench/README.md) and lay each trial out in one folder DATA as
  <trial>.a.csv.gz, <trial>.b.csv.gz  t,gx,gy,gz,ax,ay,az   s, rad/s, m/s^2; each sensor's own frame
  <trial>.truth.csv.gz                t,qw,qx,qy,qz         b's frame in a's frame, scalar first
  trials.json   {"<trial>": {"rate_hz", "dof", "r_a_m", "r_b_m"}}  (lever arms: joint centre from
                each sensor, in that sensor's frame, metres)
The truth starts at identity (the two frames aligned at t = 0, as after a calibration pose).

Error measure (as the data's README defines it): per sample the angle of q_truth^-1 * q_est,
2 acos|w|; a trial's figure is the RMSE over all its samples (first row included); the summary
is the unweighted mean over trials, degrees.

  joint_score.py run --data DATA --cmd 'CMD {a} {b} {out} {rate} {dof} {ra} {rb}' [--peers] [--json F]

CMD runs once per trial through the shell: {a}, {b} are plain CSVs of the two IMU files (values
unchanged), {out} the CSV it must write (header t,qw,qx,qy,qz; one row per IMU row: b in a after
that sample), {ra}/{rb} the lever arms as "x,y,z" (a method may ignore them). --peers also
scores two independent VQF 6-D filters (`pip install vqf`; no joint knowledge), if installed.
"""
import argparse, gzip, json, os, shlex, subprocess, sys, tempfile, time

import numpy as np


def load(path, want):
    if not os.path.exists(path):
        raise SystemExit(f"{path}: missing (layout: bench/joint_score.py --help)")
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        header = f.readline().strip().replace(" ", "").lower().split(",")
        if header[: len(want)] != want:
            raise SystemExit(f"{path}: header must start with {','.join(want)}, got {','.join(header)}")
        a = np.loadtxt(f, delimiter=",", ndmin=2)
    if a.shape[0] == 0:
        raise SystemExit(f"{path}: no rows")
    return a


IMU = ["t", "gx", "gy", "gz", "ax", "ay", "az"]
QUAT = ["t", "qw", "qx", "qy", "qz"]


def qmul(p, q):
    pw, px, py, pz = p.T
    qw, qx, qy, qz = q.T
    return np.stack([pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw], axis=1)


def conj(q):
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def rmse_deg(truth, est):
    """RMSE in degrees of the angle of truth^-1 * est over all samples."""
    truth = np.asarray(truth, float)
    est = np.asarray(est, float)
    if est.shape != truth.shape:
        raise SystemExit(f"estimate has shape {est.shape}, truth {truth.shape}: one row per IMU row is required")
    n = np.linalg.norm(est, axis=1)
    if not np.all(np.isfinite(n)) or np.any(n == 0):
        raise SystemExit("estimate contains a zero or non-finite quaternion")
    d = qmul(conj(truth / np.linalg.norm(truth, axis=1)[:, None]), est / n[:, None])
    ang = 2 * np.arctan2(np.linalg.norm(d[:, 1:], axis=1), np.abs(d[:, 0]))  # 2 acos|w|, precise near 0
    return float(np.degrees(np.sqrt(np.mean(ang * ang))))


def peers(a, b, rate):
    """{name: relative quaternions} for the installed peers."""
    try:
        from vqf import VQF
    except ImportError:
        return {}
    q = [VQF(1.0 / rate).updateBatch(np.ascontiguousarray(s[:, 1:4]), np.ascontiguousarray(s[:, 4:7]))["quat6D"]
         for s in (a, b)]
    return {"VQF 6-D x2": qmul(conj(q[0]), q[1])}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["run"])
    ap.add_argument("--data", required=True)
    ap.add_argument("--cmd", required=True)
    ap.add_argument("--peers", action="store_true")
    ap.add_argument("--json")
    o = ap.parse_args()
    meta_path = os.path.join(o.data, "trials.json")
    if not os.path.exists(meta_path):
        raise SystemExit(f"{meta_path}: missing (rates, dof and lever arms per trial: joint_score.py --help)")
    meta = json.load(open(meta_path))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for trial in sorted(meta):
            m = meta[trial]
            for k in ("rate_hz", "dof", "r_a_m", "r_b_m"):
                if k not in m:
                    raise SystemExit(f"{meta_path}: trial {trial} lacks {k}")
            paths, imus = {}, {}
            for k in ("a", "b"):
                gz = os.path.join(o.data, f"{trial}.{k}.csv.gz")
                imus[k] = load(gz, IMU)
                paths[k] = os.path.join(tmp, f"{trial}.{k}.csv")
                with gzip.open(gz, "rb") as src, open(paths[k], "wb") as dst:
                    dst.write(src.read())
            truth = load(os.path.join(o.data, trial + ".truth.csv.gz"), QUAT)[:, 1:5]
            out = os.path.join(tmp, trial + ".est.csv")
            xyz = lambda v: ",".join(f"{x:.6f}" for x in v)
            cmd = o.cmd.format(a=shlex.quote(paths["a"]), b=shlex.quote(paths["b"]), out=shlex.quote(out),
                               rate=m["rate_hz"], dof=m["dof"], ra=xyz(m["r_a_m"]), rb=xyz(m["r_b_m"]))
            t0 = time.perf_counter()
            r = subprocess.run(cmd, shell=True, capture_output=True, text=True)
            if r.returncode != 0:
                raise SystemExit(f"{trial}: command failed ({r.returncode}): {cmd}\n{r.stderr.strip()[-400:]}")
            if not os.path.exists(out):
                raise SystemExit(f"{trial}: the command wrote no {out}")
            res = {"trial": trial, "dof": m["dof"], "seconds": len(imus["a"]) / m["rate_hz"],
                   "project": rmse_deg(truth, load(out, QUAT)[:, 1:5]), "project_s": time.perf_counter() - t0}
            if o.peers:
                for name, q in peers(imus["a"], imus["b"], m["rate_hz"]).items():
                    res[name] = rmse_deg(truth, q)
            rows.append(res)
    names = [k for k in rows[0] if k not in ("trial", "dof", "seconds", "project_s")]
    if o.peers and names == ["project"]:
        print("(--peers: vqf is not installed, pip install vqf)", file=sys.stderr)
    print(f"{'trial':8} {'dof':>3} {'s':>5} " + " ".join(f"{n:>12}" for n in names))
    for r in rows:
        print(f"{r['trial']:8} {r['dof']:>3} {r['seconds']:5.0f} " + " ".join(f"{r[n]:12.2f}" for n in names))
    summary = {n: {"mean_rmse_deg": float(np.mean([r[n] for r in rows])), "trials": len(rows)} for n in names}
    print(f"{'mean':8} {'':>3} {'':>5} " + " ".join(f"{summary[n]['mean_rmse_deg']:12.2f}" for n in names))
    if o.json:
        json.dump({"trials": rows, "summary": summary}, open(o.json, "w"), indent=1)


if __name__ == "__main__":
    main()
