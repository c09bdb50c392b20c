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
  joint_score.py convert --mat DFJIMU/data --out DATA [TRIAL ...]   (needs scipy)

CMD runs once per trial through the shell: {a}, {b} are plain CSVs of the two IMU files (values
unchanged), {out} the CSV it must write (header t,qw,qx,qy,qz; one row per IMU row: b in a after
that sample), {ra}/{rb} the lever arms as "x,y,z" (a method may ignore them). --peers also
scores, those that are installed: two independent VQF 6-D filters (`pip install vqf`; no joint
knowledge) and Weygers & Kok's MEKF-acc and MAP-acc (`pip install dfjimu`).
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


def peers(a, b, rate, ra, rb):
    """{name: relative quaternions} for the installed peers: two independent VQF 6-D filters
    (`vqf`), and Weygers & Kok's MEKF-acc (online) and MAP-acc (offline) from `dfjimu`, given
    the same lever arms, defaults otherwise (MAP-acc: 10 iterations, the covariances of dfjimu's
    demo)."""
    out = {}
    try:
        from vqf import VQF
        q = [VQF(1.0 / rate).updateBatch(np.ascontiguousarray(s[:, 1:4]), np.ascontiguousarray(s[:, 4:7]))["quat6D"]
             for s in (a, b)]
        out["VQF 6-D x2"] = qmul(conj(q[0]), q[1])
    except ImportError:
        pass
    try:
        import contextlib, io, warnings
        from dfjimu import map_acc, mekf_acc
    except ImportError:
        return out
    args = (a[:, 1:4], b[:, 1:4], a[:, 4:7], b[:, 4:7], np.asarray(ra, float), np.asarray(rb, float),
            float(rate), np.array([1.0, 0, 0, 0]))
    # dfjimu's row k is the state *before* sample k (row 0 = q_init); ours is after it.
    after = lambda q: np.vstack([q[1:], q[-1:]])
    q1, q2 = mekf_acc(*args)
    out["MEKF-acc"] = qmul(conj(after(q1)), after(q2))
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        q1, q2 = map_acc(*args, np.eye(6) * 0.01, np.eye(3) * 0.1, np.eye(3), iterations=10)
    out["MAP-acc"] = qmul(conj(after(q1)), after(q2))
    return out


def convert(mat_dir, out, only):
    """dfjimu's data/data_<trial>.mat -> the CSV layout above.

    Each .mat holds a struct `data`: sensorData = [acc1 gyr1 acc2 gyr2] (N x 12), ref = the optical
    [q_GS1 q_GS2] (N x 8, scalar first), r_12 / r_21 = sensor -> joint centre lever arms (we store
    centre from sensor as the README says, the negated vectors, as dfjimu's own demo passes them),
    rate in Hz. The truth is b in a: conj(q_GS1) * q_GS2. The joint's DoF is the name's 1D/2D/3D.
    """
    try:
        import scipy.io
    except ImportError:
        raise SystemExit("convert needs scipy: pip install scipy")
    if not os.path.isdir(mat_dir):
        raise SystemExit(f"{mat_dir}: not a folder (dfjimu's data folder)")
    files = sorted(f for f in os.listdir(mat_dir) if f.startswith("data_") and f.endswith(".mat"))
    names = [f[len("data_"):-len(".mat")] for f in files]
    if only:
        unknown = sorted(set(only) - set(names))
        if unknown:
            raise SystemExit(f"{mat_dir}: no data_<trial>.mat for {', '.join(unknown)} (has {', '.join(names)})")
        files = [f for f, n in zip(files, names) if n in only]
    if not files:
        raise SystemExit(f"{mat_dir}: no data_<trial>.mat files (dfjimu's data folder)")
    os.makedirs(out, exist_ok=True)
    meta = {}
    for f in files:
        trial = f[len("data_"):-len(".mat")]
        if trial[:2] not in ("1D", "2D", "3D"):
            raise SystemExit(f"{f}: the name does not start with 1D, 2D or 3D (the joint's DoF)")
        d = scipy.io.loadmat(os.path.join(mat_dir, f), squeeze_me=True, struct_as_record=False).get("data")
        if d is None or not all(hasattr(d, k) for k in ("sensorData", "ref", "r_12", "r_21")):
            raise SystemExit(f"{f}: no struct data with sensorData, ref, r_12, r_21 (is this dfjimu's data?)")
        sd, ref = np.asarray(d.sensorData, float), np.asarray(d.ref, float)
        if sd.ndim != 2 or sd.shape[1] < 12 or ref.ndim != 2 or ref.shape[1] < 8 or len(sd) != len(ref):
            raise SystemExit(f"{f}: sensorData {sd.shape} / ref {ref.shape} are not N x 12 / N x 8")
        rate = float(getattr(d, "rate", 50.0))
        t = np.arange(len(sd)) / rate
        for k, cols in (("a", slice(0, 6)), ("b", slice(6, 12))):
            acc, gyr = sd[:, cols][:, :3], sd[:, cols][:, 3:]
            with gzip.open(os.path.join(out, f"{trial}.{k}.csv.gz"), "wt") as o:
                o.write(",".join(IMU) + "\n")
                np.savetxt(o, np.column_stack([t, gyr, acc]), delimiter=",", fmt="%.17g")
        truth = qmul(conj(ref[:, 0:4]), ref[:, 4:8])
        with gzip.open(os.path.join(out, f"{trial}.truth.csv.gz"), "wt") as o:
            o.write(",".join(QUAT) + "\n")
            np.savetxt(o, np.column_stack([t, truth]), delimiter=",", fmt="%.17g")
        meta[trial] = {"rate_hz": rate, "dof": int(trial[0]), "samples": len(sd),
                       "r_a_m": [-float(x) for x in np.ravel(d.r_12)], "r_b_m": [-float(x) for x in np.ravel(d.r_21)]}
        print(f"{trial}: {len(sd)} samples at {rate:g} Hz, dof {trial[0]}")
    json.dump(meta, open(os.path.join(out, "trials.json"), "w"), indent=1)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "convert":
        cp = argparse.ArgumentParser(prog="joint_score.py convert")
        cp.add_argument("--mat", required=True, help="dfjimu's data folder (data_<trial>.mat)")
        cp.add_argument("--out", required=True)
        cp.add_argument("trials", nargs="*", help="only these trials (default: all)")
        c = cp.parse_args(sys.argv[2:])
        return convert(c.mat, c.out, c.trials)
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
                for name, q in peers(imus["a"], imus["b"], m["rate_hz"], m["r_a_m"], m["r_b_m"]).items():
                    res[name] = rmse_deg(truth, q)
            rows.append(res)
    names = [k for k in rows[0] if k not in ("trial", "dof", "seconds", "project_s")]
    if o.peers and names == ["project"]:
        print("(--peers: neither vqf nor dfjimu is installed: pip install vqf dfjimu)", file=sys.stderr)
    print(f"{'trial':8} {'dof':>3} {'s':>5} " + " ".join(f"{n:>12}" for n in names))
    for r in rows:
        print(f"{r['trial']:8} {r['dof']:>3} {r['seconds']:5.0f} " + " ".join(f"{r[n]:12.2f}" for n in names))
    summary = {n: {"mean_rmse_deg": float(np.mean([r[n] for r in rows])), "trials": len(rows)} for n in names}
    print(f"{'mean':8} {'':>3} {'':>5} " + " ".join(f"{summary[n]['mean_rmse_deg']:12.2f}" for n in names))
    if o.json:
        json.dump({"trials": rows, "summary": summary}, open(o.json, "w"), indent=1)


if __name__ == "__main__":
    main()
