#!/usr/bin/env python3
"""Self-check of bench/broad_score.py and bench/joint_score.py on tiny synthetic trials whose
scores are known in closed form, run end to end through their `run` command (CI: .ci/run).

BROAD: the truth tumbles through tilted orientations, so an earth-frame error (paper, sec. 4:
q_e = q_est * q_ref^-1) and a sensor-frame one differ. A perfect estimate scores 0/0/0; a
constant 5 deg rotation about the vertical (earth frame) 5/5/0; a constant 5 deg tilt 5/0/5;
samples outside the movement phases or with a lost reference do not count. Joint: a perfect
estimate scores 0, a constant 5 deg relative rotation 5. Bad input is refused with a message.
"""
import gzip, json, math, os, shlex, subprocess, sys, tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
N = 400


def axis_angle(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return np.array([math.cos(h), *(math.sin(h) * a)])


def qmul(p, q):
    pw, px, py, pz = np.moveaxis(np.atleast_2d(p), 1, 0)
    qw, qx, qy, qz = np.moveaxis(np.atleast_2d(q), 1, 0)
    return np.stack([pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw], axis=1)


def tumbling(n):
    """Orientations that sweep heading and tilt (up to ~60 deg) together."""
    t = np.arange(n) / 100.0
    q = [qmul(axis_angle([0, 0, 1], 90 * math.sin(0.7 * s)),
              qmul(axis_angle([1, 0, 0], 60 * math.sin(1.3 * s)), axis_angle([0, 1, 0], 40 * math.cos(0.9 * s))))[0]
         for s in t]
    return t, np.array(q)


def write_csv_gz(path, header, cols):
    with gzip.open(path, "wt") as f:
        f.write(header + "\n")
        np.savetxt(f, np.column_stack(cols), delimiter=",", fmt="%.12g")


def emit(truth_path, side, axis, deg, out, rows=None):
    """Write an estimate: truth with a constant offset, on the left (earth/parent frame) or right."""
    with gzip.open(truth_path, "rt") as f:
        f.readline()
        a = np.loadtxt(f, delimiter=",", ndmin=2)
    t, q = a[:, 0], a[:, 1:5]
    q = np.where(np.isfinite(q), q, [1.0, 0, 0, 0])  # the estimate itself is always defined
    off = axis_angle(axis, deg)
    est = qmul(off, q) if side == "left" else qmul(q, off)
    n = len(t) if rows is None else rows
    with open(out, "w") as f:
        f.write("t,qw,qx,qy,qz\n")
        np.savetxt(f, np.column_stack([t[:n], est[:n]]), delimiter=",", fmt="%.12g")


def run(args):
    r = subprocess.run([sys.executable, *args], capture_output=True, text=True)
    return r.returncode, r.stdout + r.stderr


def emit_cmd(truth, side, axis, deg, extra=""):
    return (f"{shlex.quote(sys.executable)} {shlex.quote(__file__)} emit {shlex.quote(truth)} {side} "
            f"{','.join(map(str, axis))} {deg} {{out}} {extra}")


def check_broad(tmp):
    data = os.path.join(tmp, "broad")
    os.makedirs(data)
    t, q = tumbling(N)
    mov = (np.arange(N) >= 50).astype(int)  # a still start, not scored
    q_ref = q.copy()
    q_ref[60:70] = np.nan  # markers lost: not scored
    imu = np.zeros((N, 9))
    imu[:, 5] = 9.81
    write_csv_gz(os.path.join(data, "syn.imu.csv.gz"), "t,gx,gy,gz,ax,ay,az,mx,my,mz", [t, imu])
    truth = os.path.join(data, "syn.truth.csv.gz")
    write_csv_gz(truth, "t,qw,qx,qy,qz,movement", [t, q_ref, mov])
    json.dump({"syn": {"rate_hz": 100.0}}, open(os.path.join(data, "trials.json"), "w"))
    cases = [("perfect", "left", [0, 0, 1], 0.0, (0, 0, 0)),
             ("5 deg heading (earth frame)", "left", [0, 0, 1], 5.0, (5, 5, 0)),
             ("5 deg tilt (earth frame)", "left", [1, 1, 0], 5.0, (5, 0, 5)),
             ]
    for label, side, axis, deg, want in cases:
        js = os.path.join(tmp, "b.json")
        rc, out = run([os.path.join(HERE, "broad_score.py"), "run", "--data", data,
                       "--cmd", emit_cmd(truth, side, axis, deg), "--json", js])
        if rc != 0:
            fail(f"broad_score.py, {label}: exit {rc}\n{out}")
        got = json.load(open(js))["summary"]["project"]
        got = (got["total_deg"], got["heading_deg"], got["inclination_deg"])
        if max(abs(g - w) for g, w in zip(got, want)) > 1e-5:
            fail(f"broad_score.py, {label}: got {got}, want {want}")
        print(f"broad_score.py {label}: {got[0]:.6f} / {got[1]:.6f} / {got[2]:.6f} (want {want})")
    # The same 5 deg about the *sensor's* z on a tilted body is partly tilt in the earth frame:
    # total 5, but inclination clearly > 0 (a scorer working in the sensor frame would say 0).
    js = os.path.join(tmp, "b.json")
    rc, out = run([os.path.join(HERE, "broad_score.py"), "run", "--data", data,
                   "--cmd", emit_cmd(truth, "right", [0, 0, 1], 5.0), "--json", js])
    s = json.load(open(js))["summary"]["project"] if rc == 0 else fail(out)
    if abs(s["total_deg"] - 5) > 1e-5 or s["inclination_deg"] < 1.0:
        fail(f"broad_score.py, 5 deg about the sensor's z: {s}")
    print(f"broad_score.py 5 deg about the sensor's z: {s['total_deg']:.6f} / {s['heading_deg']:.3f} / "
          f"{s['inclination_deg']:.3f} (earth-frame split)")
    rc, out = run([os.path.join(HERE, "broad_score.py"), "run", "--data", data,
                   "--cmd", emit_cmd(truth, "left", [0, 0, 1], 5.0, "--rows 10")])
    if rc == 0 or "one row per IMU sample" not in out:
        fail(f"broad_score.py accepted an estimate with too few rows:\n{out}")
    print("broad_score.py refuses a short estimate: " + out.strip().splitlines()[-1])


def check_joint(tmp):
    data = os.path.join(tmp, "joint")
    os.makedirs(data)
    t, q = tumbling(N)
    imu = np.zeros((N, 6))
    imu[:, 5] = 9.81
    for k in ("a", "b"):
        write_csv_gz(os.path.join(data, f"syn.{k}.csv.gz"), "t,gx,gy,gz,ax,ay,az", [t, imu])
    truth = os.path.join(data, "syn.truth.csv.gz")
    write_csv_gz(truth, "t,qw,qx,qy,qz", [t, q])
    json.dump({"syn": {"rate_hz": 100.0, "dof": 3, "r_a_m": [0.1, 0, 0], "r_b_m": [-0.1, 0, 0]}},
              open(os.path.join(data, "trials.json"), "w"))
    for label, deg, want in (("perfect", 0.0, 0.0), ("constant 5 deg", 5.0, 5.0)):
        js = os.path.join(tmp, "j.json")
        rc, out = run([os.path.join(HERE, "joint_score.py"), "run", "--data", data,
                       "--cmd", emit_cmd(truth, "right", [1, 2, 3], deg), "--json", js])
        if rc != 0:
            fail(f"joint_score.py, {label}: exit {rc}\n{out}")
        got = json.load(open(js))["summary"]["project"]["mean_rmse_deg"]
        if abs(got - want) > 1e-5:
            fail(f"joint_score.py, {label}: got {got}, want {want}")
        print(f"joint_score.py {label}: {got:.6f} (want {want})")
    rc, out = run([os.path.join(HERE, "joint_score.py"), "run", "--data", data, "--cmd", "exit 3"])
    if rc == 0 or "command failed (3)" not in out:
        fail(f"joint_score.py hid a failing command:\n{out}")
    print("joint_score.py reports a failing command: " + out.strip().splitlines()[0])


def fail(msg):
    print("SELF-CHECK FAILED: " + msg)
    sys.exit(1)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "emit":
        _, _, truth, side, axis, deg, out, *rest = sys.argv
        rows = int(rest[1]) if rest[:1] == ["--rows"] else None
        return emit(truth, side, [float(x) for x in axis.split(",")], float(deg), out, rows)
    with tempfile.TemporaryDirectory() as tmp:
        check_broad(tmp)
        check_joint(tmp)
    print("bench self-check passed")


if __name__ == "__main__":
    main()
