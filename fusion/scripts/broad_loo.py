#!/usr/bin/env python3
"""Leave-one-trial-out evaluation of the quaternion filter on the BROAD trials.

For each trial: choose, from a fixed grid of parameter sets, the one with the lowest mean total
RMSE on the *other* trials, and score the held-out trial with it. Reports the held-out figures
per trial and their mean, beside VQF (online and offline) and x-io Fusion on the same trials in
the same run, all scored by bench/broad_score.py's functions (imported; --eval picks another
scorer with the same functions). DATA is the public BROAD data laid out as bench/README.md says.

  python3 fusion/scripts/broad_loo.py --data DATA --tier2 target/release/tier2 [--offline] [--json F]

The grid covers the magnetic mechanisms issue 18 suspects (field-norm and dip gates, the
fallback time, the heading time constant), the online hard-iron fit and the accelerometer
low-pass' stretch under linear acceleration (accel_trust_max 1: none); every other parameter
keeps QuaternionConfig::DEFAULT. Those defaults (and the mechanisms themselves) were developed
on these six trials, so the held-out figures are out of sample for the grid's parameters only.
"""
import argparse, gzip, importlib.util, itertools, json, os, subprocess, sys, tempfile
from concurrent.futures import ThreadPoolExecutor

GRID = {
    "mag_th_norm": [0.03, 0.05, 0.1],
    "mag_th_dip_deg": [5.0, 10.0],
    "tau_mag": [5.0, 9.0, 15.0],
    "mag_max_rejection_time": [60.0, 120.0],
    "hard_iron": [True, False],
    "accel_trust_max": [1.0, 4.0],
}


SCORER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench", "broad_score.py")


def load(path):
    spec = importlib.util.spec_from_file_location("broad_eval", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def toml(cfg):
    return "".join(f"{k} = {str(v).lower() if isinstance(v, bool) else v}\n" for k, v in cfg.items())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--eval", default=SCORER, help="scorer module (default: %(default)s)")
    ap.add_argument("--data", required=True)
    ap.add_argument("--tier2", required=True)
    ap.add_argument("--offline", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    be = load(args.eval)
    names = [n for n, _ in be.trials(args.data)]
    configs = [dict(zip(GRID, v)) for v in itertools.product(*GRID.values())]
    with tempfile.TemporaryDirectory() as tmp:
        truth, imu = {}, {}
        for n in names:
            truth[n] = be.read_truth(os.path.join(args.data, n + ".truth.csv.gz"))
            imu[n] = os.path.join(tmp, n + ".imu.csv")
            with gzip.open(os.path.join(args.data, n + ".imu.csv.gz"), "rb") as s, open(imu[n], "wb") as d:
                d.write(s.read())

        def run(job):
            ci, n = job
            cfg = os.path.join(tmp, f"c{ci}.toml")
            out = os.path.join(tmp, f"c{ci}_{n}.est.csv")
            cmd = [args.tier2, "fuse", "--imu", imu[n], "--out", out, "--filter", "quaternion",
                   "--quaternion-config", cfg] + (["--offline"] if args.offline else [])
            subprocess.run(cmd, check=True)
            e = be.errors(be.read_est(out), truth[n])
            os.remove(out)
            return ci, n, e

        for ci, c in enumerate(configs):
            open(os.path.join(tmp, f"c{ci}.toml"), "w").write(toml(c))
        score = {}
        with ThreadPoolExecutor(2) as pool:
            for ci, n, e in pool.map(run, [(ci, n) for ci in range(len(configs)) for n in names]):
                score[(ci, n)] = e
        rows = {}
        for held in names:
            train = [n for n in names if n != held]
            best = min(range(len(configs)), key=lambda ci: sum(score[(ci, n)][0] for n in train))
            rows[held] = {"config": configs[best], "held_out": score[(best, held)],
                          "train_mean": sum(score[(best, n)][0] for n in train) / len(train)}
        insample = min(range(len(configs)), key=lambda ci: sum(score[(ci, n)][0] for n in names))
        peers = {}
        for n in names:
            rate = dict(be.trials(args.data))[n].get("rate_hz", 2000 / 7)
            gz = os.path.join(args.data, n + ".imu.csv.gz")
            p = be.peers(gz, rate)
            try:
                import numpy as np, vqf
                a = np.loadtxt(gz, delimiter=",", skiprows=1)
                gyr, acc, mag = (np.ascontiguousarray(a[:, i:i + 3]) for i in (1, 4, 7))
                o = vqf.offlineVQF(gyr, acc, mag, 1.0 / rate, None)
                p["VQF-off"] = ([tuple(q) for q in o["quat9D"]], 0.0)
            except ImportError:
                pass
            peers[n] = {k: be.errors(qs, truth[n]) for k, (qs, _) in p.items()}
    mode = "offline" if args.offline else "online"
    print(f"leave-one-trial-out, quaternion filter {mode}; total / heading / inclination RMSE [deg]")
    algs = sorted({a for v in peers.values() for a in v})
    print(f"{'held-out trial':36s} {'LOO':>20s} " + " ".join(f"{a:>20s}" for a in algs) + "  chosen on the other five")
    f = lambda e: f"{e[0]:5.2f} /{e[1]:5.2f} /{e[2]:5.2f}"
    for n in names:
        r = rows[n]
        print(f"{n:36s} {f(r['held_out']):>20s} " + " ".join(f"{f(peers[n][a]):>20s}" for a in algs)
              + "  " + ", ".join(f"{k}={v}" for k, v in r["config"].items()))
    mean = lambda es: [sum(e[i] for e in es) / len(es) for i in range(3)]
    print(f"{'mean':36s} {f(mean([rows[n]['held_out'] for n in names])):>20s} "
          + " ".join(f"{f(mean([peers[n][a] for n in names])):>20s}" for a in algs))
    ins = mean([score[(insample, n)] for n in names])
    print(f"(in sample, for comparison only: best grid point on all six {f(ins)}, {configs[insample]};"
          f" defaults {f(mean([score[(configs.index(dict(zip(GRID, [0.03, 5.0, 15.0, 120.0, True, 4.0]))), n)] for n in names]))})")
    if args.json:
        json.dump({"mode": mode, "loo": rows, "peers": peers, "in_sample_best": configs[insample],
                   "grid": {f"{ci}": {"config": c, "scores": {n: score[(ci, n)] for n in names}}
                            for ci, c in enumerate(configs)}}, open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
