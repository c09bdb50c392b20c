#!/usr/bin/env python3
"""6-axis (no magnetometer) scores on BROAD: ours beside VQF's 6-D output.

Writes the BROAD trials with empty magnetometer columns into a temporary directory (nothing
is kept), runs bench/broad_score.py (or --eval) on them with CMD, and scores VQF 2.x's `quat6D`
(`updateBatch(gyr, acc)`, defaults) on the same samples with the scorer's own error function.
Only the inclination is meaningful in 6-axis mode (heading is unobservable).

Usage (from the repository root):
  python3 fusion/scripts/broad_six_axis.py --data DATA \
      --cmd 'target/release/tier2 fuse --imu {imu} --out {out} --rate {rate} --filter quaternion'
"""
import argparse, gzip, importlib.util, os, subprocess, sys, tempfile


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--eval", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                                   "bench", "broad_score.py"))
    ap.add_argument("--cmd", required=True)
    args = ap.parse_args()
    spec = importlib.util.spec_from_file_location("broad_eval", args.eval)
    ev = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ev)
    with tempfile.TemporaryDirectory() as tmp:
        for f in os.listdir(args.data):
            src = os.path.join(os.path.abspath(args.data), f)
            if f.endswith(".imu.csv.gz"):
                with gzip.open(src, "rt") as i, gzip.open(os.path.join(tmp, f), "wt") as o:
                    o.write(next(i))
                    for line in i:
                        o.write(",".join(line.rstrip("\n").split(",")[:7]) + ",,,\n")
            else:
                os.symlink(src, os.path.join(tmp, f))
        print("6-axis, project (CMD):", flush=True)
        r = subprocess.run([sys.executable, args.eval, "run", "--data", tmp, "--cmd", args.cmd])
        if r.returncode != 0:
            raise SystemExit(r.returncode)
    try:
        import numpy as np, vqf
    except ImportError:
        raise SystemExit("numpy and vqf needed for the VQF 6-D figures (pip install numpy vqf)")
    print("\n6-axis, VQF quat6D (updateBatch(gyr, acc), defaults):")
    tot = []
    for name, meta in ev.trials(args.data):
        rate = meta.get("rate_hz", 2000 / 7)
        a = np.loadtxt(os.path.join(args.data, name + ".imu.csv.gz"), delimiter=",", skiprows=1)
        gyr, acc = (np.ascontiguousarray(a[:, i:i + 3]) for i in (1, 4))
        q = vqf.VQF(1.0 / rate).updateBatch(gyr, acc)["quat6D"]
        e = ev.errors([tuple(x) for x in q], ev.read_truth(os.path.join(args.data, name + ".truth.csv.gz")))
        tot.append(e)
        print(f"{name:42s} VQF6D: total {e[0]:6.2f} (h {e[1]:6.2f} i {e[2]:5.2f})")
    print(f"  VQF6D      inclination {sum(e[2] for e in tot) / len(tot):5.2f}  ({len(tot)} trials)")


if __name__ == "__main__":
    main()
