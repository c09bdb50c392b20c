#!/usr/bin/env python3
"""Score an orientation filter on BROAD with the benchmark's own error measure.

Dataset: D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD - A Benchmark for Robust Inertial
Orientation Estimation", Data 6(7):72, 2021 (CC BY 4.0), https://github.com/dlaidig/broad.
Fetch it by hand (see bench/README.md) and lay each trial out in one folder DATA as
  <trial>.imu.csv.gz    t,gx,gy,gz,ax,ay,az,mx,my,mz   s, rad/s, m/s^2 (specific force), uT; sensor frame
  <trial>.truth.csv.gz  t,qw,qx,qy,qz,movement         sensor -> ENU, scalar first, nan = markers lost
  trials.json           optional: {"<trial>": {"rate_hz": ...}}  (default 2000/7 Hz, BROAD's rate)
(`broad_score.py convert` writes this layout from BROAD's published data_mat/*.mat files.)

Error measure (paper, sec. 4): the published optical quaternions already carry the per-trial
reference-frame and IMU-to-marker misalignments the authors estimated (paper, sec. 3), so the
error is taken against them directly. Per sample, the error in the earth frame is
q_e = q_est * q_ref^-1 = [w, x, y, z]; it splits into a rotation about the vertical and the rest:
  total       = 2 acos|w|
  heading     = 2 atan(|z| / |w|)
  inclination = 2 acos(sqrt(w^2 + z^2))
Each trial's figure is the RMSE over the samples of the movement phases (movement == 1) whose
reference is valid; the summary is the unweighted mean over trials, degrees.

  broad_score.py run --data DATA --cmd 'CMD {imu} {out} {rate}' [--peers] [--json F]
  broad_score.py score --data DATA --est DIR [--json F]     (estimates DIR/<trial>.est.csv)
  broad_score.py convert --mat BROAD/data_mat --out DATA    (needs scipy)

CMD runs once per trial through the shell: {imu} is a plain CSV of that trial's IMU file, {out}
the CSV it must write (header t,qw,qx,qy,qz; one row per IMU row: sensor -> ENU after that
sample), {rate} the sampling rate in Hz. --peers also scores VQF (`pip install vqf`) and
x-io Fusion (`pip install imufusion`) on the same data, those of them that are installed.
"""
import argparse, gzip, json, math, os, shlex, subprocess, sys, tempfile, time

import numpy as np

BROAD_RATE_HZ = 2000 / 7  # myon aktos-t, paper sec. 2


def trials(data):
    """[(name, meta)] of the trials in DATA, sorted by name; meta from trials.json if present."""
    if not os.path.isdir(data):
        raise SystemExit(f"{data}: not a folder (fetch BROAD by hand: bench/README.md)")
    names = sorted(f[: -len(".imu.csv.gz")] for f in os.listdir(data) if f.endswith(".imu.csv.gz"))
    if not names:
        raise SystemExit(f"{data}: no <trial>.imu.csv.gz files (layout: bench/broad_score.py --help)")
    meta_path = os.path.join(data, "trials.json")
    meta = json.load(open(meta_path)) if os.path.exists(meta_path) else {}
    for n in names:
        if not os.path.exists(os.path.join(data, n + ".truth.csv.gz")):
            raise SystemExit(f"{data}: {n}.imu.csv.gz has no {n}.truth.csv.gz beside it")
    return [(n, meta.get(n, {})) for n in names]


def _table(path, opener, want):
    with opener(path, "rt") as f:
        header = f.readline().strip().replace(" ", "").lower().split(",")
        if header[: len(want)] != want:
            raise SystemExit(f"{path}: header must start with {','.join(want)}, got {','.join(header)}")
        a = np.loadtxt(f, delimiter=",", ndmin=2)
    if a.shape[0] == 0:
        raise SystemExit(f"{path}: no rows")
    return a


def read_truth(path):
    """(N, 5): qw, qx, qy, qz, movement (NaN quaternion where the markers were lost)."""
    return _table(path, gzip.open, ["t", "qw", "qx", "qy", "qz", "movement"])[:, 1:6]


def read_est(path):
    """(N, 4) estimate quaternions, scalar first."""
    if not os.path.exists(path):
        raise SystemExit(f"{path}: no estimate there (run: the command did not write it; score: not in --est)")
    return _table(path, open, ["t", "qw", "qx", "qy", "qz"])[:, 1:5]


def error_angles(est, ref):
    """Per-sample (total, heading, inclination) in radians of q_e = est * ref^-1 (paper, sec. 4)."""
    est = np.asarray(est, float)
    ref = np.asarray(ref, float)
    n_est = np.linalg.norm(est, axis=1)
    if not np.all(np.isfinite(n_est)) or np.any(n_est == 0):
        raise SystemExit("estimate contains a zero or non-finite quaternion")
    e = est / n_est[:, None]
    r = ref / np.linalg.norm(ref, axis=1)[:, None]
    # q_e = est * conj(ref), component by component.
    w = e[:, 0] * r[:, 0] + e[:, 1] * r[:, 1] + e[:, 2] * r[:, 2] + e[:, 3] * r[:, 3]
    x = -e[:, 0] * r[:, 1] + e[:, 1] * r[:, 0] - e[:, 2] * r[:, 3] + e[:, 3] * r[:, 2]
    y = -e[:, 0] * r[:, 2] + e[:, 1] * r[:, 3] + e[:, 2] * r[:, 0] - e[:, 3] * r[:, 1]
    z = -e[:, 0] * r[:, 3] - e[:, 1] * r[:, 2] + e[:, 2] * r[:, 1] + e[:, 3] * r[:, 0]
    w, z, xy = np.abs(w), np.abs(z), np.hypot(x, y)
    # The paper's acos forms, written as atan2 of the same unit quaternion's parts: equal in exact
    # arithmetic, but without acos' loss of precision near 0 (1e-8 rad at 1 - 1e-16).
    total = 2 * np.arctan2(np.hypot(xy, z), w)  # 2 acos|w|
    heading = 2 * np.arctan2(z, w)  # 2 atan(|z/w|), pi when w = 0
    incl = 2 * np.arctan2(xy, np.hypot(w, z))  # 2 acos(sqrt(w^2 + z^2))
    return total, heading, incl


def errors(est, truth):
    """(total, heading, inclination) RMSE in degrees over the movement phases."""
    est = np.asarray(est, float)
    truth = np.asarray(truth, float)
    if est.ndim != 2 or est.shape[1] != 4:
        raise SystemExit(f"estimate must have 4 quaternion columns, has shape {est.shape}")
    if len(est) != len(truth):
        raise SystemExit(f"estimate has {len(est)} rows, truth has {len(truth)}: one row per IMU sample is required")
    keep = (truth[:, 4] == 1) & np.all(np.isfinite(truth[:, :4]), axis=1)
    if not keep.any():
        raise SystemExit("no movement-phase sample with a valid reference")
    angles = error_angles(est[keep], truth[keep, :4])
    return tuple(float(np.degrees(np.sqrt(np.mean(a * a)))) for a in angles)


def peers(imu_gz, rate):
    """{name: (quaternions, seconds)} for the peers that are installed: VQF 9-D (`vqf`, defaults)
    and x-io Fusion (`imufusion`, the settings docs/filter.md names)."""
    out = {}
    a = _table(imu_gz, gzip.open, ["t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"])
    gyr, acc, mag = (np.ascontiguousarray(a[:, i:i + 3]) for i in (1, 4, 7))
    try:
        import vqf
        t0 = time.perf_counter()
        out["VQF"] = (vqf.VQF(1.0 / rate).updateBatch(gyr, acc, mag)["quat9D"], time.perf_counter() - t0)
    except ImportError:
        pass
    try:
        import imufusion
    except ImportError:
        return out
    # Fusion wants deg/s and g; gain 0.1, 10 deg acceleration/magnetic rejection with a 5 s
    # timeout, its gyro-bias block (3 deg/s for 3 s), ENU like BROAD's earth frame.
    st = imufusion.AhrsSettings()
    st.convention, st.gain, st.gyroscope_range = imufusion.CONVENTION_ENU, 0.1, 2000.0
    st.acceleration_rejection = st.magnetic_rejection = 10.0
    st.rejection_timeout, st.sample_rate = int(5 * rate), rate
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(st)
    bs = imufusion.BiasSettings()
    bs.sample_rate, bs.stationary_threshold, bs.stationary_period = rate, 3.0, 3.0
    bias = imufusion.Bias()
    bias.set_settings(bs)
    g_dps, a_g = np.degrees(gyr), acc / 9.81
    q = np.empty((len(gyr), 4))
    t0 = time.perf_counter()
    for i in range(len(gyr)):
        ahrs.update(bias.update(g_dps[i]), a_g[i], mag[i])
        q[i] = ahrs.get_quaternion()
    out["Fusion"] = (q, time.perf_counter() - t0)
    return out


def convert(mat_dir, out):
    """BROAD's published data_mat/<trial>.mat -> the CSV layout above (values unchanged).

    BROAD ships the same data as HDF5 and as .mat (its README); the .mat files are read with scipy.
    """
    try:
        import scipy.io
    except ImportError:
        raise SystemExit("convert needs scipy: pip install scipy")
    if not os.path.isdir(mat_dir):
        raise SystemExit(f"{mat_dir}: not a folder (BROAD's data_mat folder)")
    files = sorted(f for f in os.listdir(mat_dir) if f.endswith(".mat"))
    if not files:
        raise SystemExit(f"{mat_dir}: no .mat files (BROAD's data_mat folder)")
    os.makedirs(out, exist_ok=True)
    meta = {}
    need = ["imu_gyr", "imu_acc", "imu_mag", "opt_quat", "movement", "sampling_rate"]
    for f in files:
        name = f[: -len(".mat")]
        m = scipy.io.loadmat(os.path.join(mat_dir, f))
        missing = [k for k in need if k not in m]
        if missing:
            raise SystemExit(f"{f}: lacks {', '.join(missing)} (is this one of BROAD's data_mat trials?)")
        rate = float(np.asarray(m["sampling_rate"]).ravel()[0])
        gyr, acc, mag, quat = (np.asarray(m[k], float) for k in need[:4])
        mov = np.asarray(m["movement"]).ravel().astype(int)
        if not (len(gyr) == len(acc) == len(mag) == len(quat) == len(mov)) or quat.shape[1:] != (4,):
            raise SystemExit(f"{f}: arrays of different lengths or a quaternion without 4 columns")
        t = np.arange(len(gyr)) / rate
        with gzip.open(os.path.join(out, name + ".imu.csv.gz"), "wt") as o:
            o.write("t,gx,gy,gz,ax,ay,az,mx,my,mz\n")
            np.savetxt(o, np.column_stack([t, gyr, acc, mag]), delimiter=",", fmt="%.17g")
        with gzip.open(os.path.join(out, name + ".truth.csv.gz"), "wt") as o:
            o.write("t,qw,qx,qy,qz,movement\n")
            np.savetxt(o, np.column_stack([t, quat, mov]), delimiter=",", fmt="%.17g")
        meta[name] = {"rate_hz": rate, "samples": len(gyr)}
        print(f"{name}: {len(gyr)} samples at {rate:.3f} Hz")
    json.dump(meta, open(os.path.join(out, "trials.json"), "w"), indent=1)


def summarise(results):
    algs = sorted({a for r in results.values() for a in r}, key=lambda a: (a != "project", a))
    summary = {}
    for a in algs:
        vals = [r[a] for r in results.values() if a in r]
        summary[a] = {k: float(np.mean([v[i] for v in vals]))
                      for i, k in enumerate(("total_deg", "heading_deg", "inclination_deg"))}
        summary[a]["trials"] = len(vals)
    return summary


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["run", "score", "convert"])
    ap.add_argument("--data", help="folder of <trial>.imu.csv.gz / .truth.csv.gz")
    ap.add_argument("--cmd", help="run: command template with {imu} {out} {rate}")
    ap.add_argument("--est", help="score: folder of <trial>.est.csv")
    ap.add_argument("--mat", help="convert: BROAD's data_mat folder")
    ap.add_argument("--out", help="convert: where to write the CSV layout")
    ap.add_argument("--peers", action="store_true", help="also score VQF if installed")
    ap.add_argument("--json", help="write per-trial figures and the summary here")
    o = ap.parse_args()
    if o.mode == "convert":
        if not (o.mat and o.out):
            ap.error("convert needs --mat and --out")
        return convert(o.mat, o.out)
    if not o.data:
        ap.error(f"{o.mode} needs --data")
    if o.mode == "run" and not o.cmd:
        ap.error("run needs --cmd")
    if o.mode == "score" and not o.est:
        ap.error("score needs --est")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, meta in trials(o.data):
            rate = float(meta.get("rate_hz", BROAD_RATE_HZ))
            truth = read_truth(os.path.join(o.data, name + ".truth.csv.gz"))
            imu_gz = os.path.join(o.data, name + ".imu.csv.gz")
            res = {}
            if o.mode == "run":
                imu = os.path.join(tmp, name + ".imu.csv")
                out = os.path.join(tmp, name + ".est.csv")
                with gzip.open(imu_gz, "rb") as src, open(imu, "wb") as dst:
                    dst.write(src.read())  # values unchanged: a plain copy for any command
                cmd = o.cmd.format(imu=shlex.quote(imu), out=shlex.quote(out), rate=rate)
                t0 = time.perf_counter()
                r = subprocess.run(cmd, shell=True)
                if r.returncode != 0:
                    raise SystemExit(f"{name}: command failed with exit code {r.returncode}: {cmd}")
                res["project"] = errors(read_est(out), truth) + (time.perf_counter() - t0,)
            else:
                res["project"] = errors(read_est(os.path.join(o.est, name + ".est.csv")), truth) + (float("nan"),)
            if o.peers:
                for peer, (q, secs) in peers(imu_gz, rate).items():
                    res[peer] = errors(q, truth) + (secs,)
            results[name] = res
            print(f"{name:36s} " + "  ".join(f"{k}: {v[0]:6.2f} / {v[1]:6.2f} / {v[2]:5.2f}" for k, v in res.items()),
                  flush=True)
    if o.peers and not any(len(r) > 1 for r in results.values()):
        print("(--peers: neither vqf nor imufusion is installed: pip install vqf imufusion)", file=sys.stderr)
    summary = summarise(results)
    print("\nmean RMSE over trials, degrees: total / heading / inclination")
    for a, s in summary.items():
        print(f"  {a:10s} {s['total_deg']:6.2f} / {s['heading_deg']:6.2f} / {s['inclination_deg']:5.2f}  ({s['trials']} trials)")
    if o.json:
        json.dump({"per_trial": results, "summary": summary}, open(o.json, "w"), indent=1)


if __name__ == "__main__":
    main()
