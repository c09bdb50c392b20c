#!/usr/bin/env python3
"""broad_eval.py with offline VQF as a further peer.

Runs `broad_eval.py` (imported, not copied) with its `peers()` extended by VQF's offline
smoother (`vqf.offlineVQF(gyr, acc, mag, Ts)`, 9-D quaternion), so one run scores our command,
VQF online, x-io Fusion and offline VQF on the same trials.

  python3 fusion/scripts/broad_peers.py --eval ../shared/bench/broad_eval.py run \
      --data ../shared/data/broad --peers --cmd '...'

Everything after --eval PATH is broad_eval.py's own command line.
"""
import importlib.util, sys, time


def load(path):
    spec = importlib.util.spec_from_file_location("broad_eval", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main():
    if len(sys.argv) < 3 or sys.argv[1] != "--eval":
        raise SystemExit(__doc__)
    be = load(sys.argv[2])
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
    sys.argv = [sys.argv[2]] + sys.argv[3:]
    be.main()


if __name__ == "__main__":
    main()
