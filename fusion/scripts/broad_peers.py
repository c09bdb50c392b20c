#!/usr/bin/env python3
"""bench/broad_score.py with offline VQF as a further peer.

Runs the scorer (imported) with its `peers()` extended by VQF's offline smoother
(`vqf.offlineVQF(gyr, acc, mag, Ts)`, 9-D quaternion), so one run scores our command, VQF
online and offline VQF on the same trials.

  python3 fusion/scripts/broad_peers.py run --data DATA --peers --cmd '...'
  python3 fusion/scripts/broad_peers.py --eval OTHER_SCORER.py run ...

Everything after the optional --eval PATH is the scorer's own command line.
"""
import importlib.util, os, sys, time

SCORER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench", "broad_score.py")


def load(path):
    spec = importlib.util.spec_from_file_location("broad_eval", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--eval":
        if len(sys.argv) < 3:
            raise SystemExit(__doc__)
        path, rest = sys.argv[2], sys.argv[3:]
    else:
        path, rest = SCORER, sys.argv[1:]
    be = load(path)
    online = be.peers

    def peers(imu_gz, rate):
        out = online(imu_gz, rate)
        import numpy as np, vqf
        a = np.loadtxt(imu_gz, delimiter=",", skiprows=1)
        gyr, acc, mag = (np.ascontiguousarray(a[:, i:i + 3]) for i in (1, 4, 7))
        t0 = time.perf_counter()
        o = vqf.offlineVQF(gyr, acc, mag, 1.0 / rate, None)
        out["VQF-off"] = ([tuple(q) for q in o["quat9D"]], time.perf_counter() - t0)
        return out

    be.peers = peers
    sys.argv = [path] + rest
    be.main()


if __name__ == "__main__":
    main()
