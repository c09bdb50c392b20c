"""A VMC marionette stand-in: receive OSC bundles on UDP and parse them with python-osc.

Prints the bound port on the first line, then, once the sender has been quiet for --quiet
seconds (or --limit seconds pass), one JSON line summarising what arrived; with --roots it
also lists every bundle's time and root position, `[t, x, y, z]`. The parsing is python-osc's
own (OscBundle / OscMessage), not ours.
"""

import argparse
import json
import math
import socket
import sys
import time

from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quiet", type=float, default=2.0)
    ap.add_argument("--limit", type=float, default=60.0)
    ap.add_argument("--roots", action="store_true")
    args = ap.parse_args()

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    print(sock.getsockname()[1], flush=True)

    start = time.monotonic()
    arrivals = []
    sizes = []
    not_bundles = 0
    bad = []
    bones = {}
    root_names = set()
    ok_args = set()
    times = []
    worst_norm_error = 0.0
    bones_per_bundle = set()
    roots = []
    while time.monotonic() - start < args.limit:
        if arrivals and time.monotonic() - arrivals[-1] > args.quiet:
            break
        try:
            data = sock.recv(65536)
        except socket.timeout:
            continue
        now = time.monotonic()
        if not OscBundle.dgram_is_bundle(data):
            not_bundles += 1
            continue
        try:
            bundle = OscBundle(data)
        except Exception as e:  # python-osc's parse errors: the sender's fault
            bad.append(str(e))
            continue
        arrivals.append(now)
        sizes.append(len(data))
        n_bones = 0
        t, root = None, None
        for m in bundle:
            if not isinstance(m, OscMessage):
                bad.append("nested bundle")
                continue
            p = m.params
            if m.address == "/VMC/Ext/Bone/Pos":
                n_bones += 1
                name = p[0]
                q = p[4:8]
                if len(p) != 8 or not all(isinstance(v, float) for v in p[1:]):
                    bad.append(f"Bone/Pos {name}: {p}")
                    continue
                worst_norm_error = max(worst_norm_error, abs(math.sqrt(sum(v * v for v in q)) - 1.0))
                bones[name] = bones.get(name, 0) + 1
            elif m.address == "/VMC/Ext/Root/Pos":
                root_names.add(p[0])
                if len(p) != 8:
                    bad.append(f"Root/Pos: {p}")
                root = p[1:4]
            elif m.address == "/VMC/Ext/OK":
                ok_args.add(tuple(p))
            elif m.address == "/VMC/Ext/T":
                times.append(p[0])
                t = p[0]
            else:
                bad.append(f"unexpected address {m.address}")
        bones_per_bundle.add(n_bones)
        if t is not None and root is not None:
            roots.append([t, *root])

    span = arrivals[-1] - arrivals[0] if len(arrivals) > 1 else 0.0
    summary = {
        "bundles": len(arrivals),
        "not_bundles": not_bundles,
        "bad": bad[:10],
        "bones": bones,
        "bones_per_bundle": sorted(bones_per_bundle),
        "root_names": sorted(root_names),
        "ok_args": sorted(list(a) for a in ok_args),
        # The tracker's sample clock never runs backwards but may repeat a time when it
        # re-anchors (tier2-daemon/src/tracker.rs).
        "times_monotone": all(b >= a for a, b in zip(times, times[1:])),
        "time_step_max": max((b - a for a, b in zip(times, times[1:])), default=0.0),
        "times": len(times),
        "worst_norm_error": worst_norm_error,
        "bytes_max": max(sizes, default=0),
        "rate_hz": (len(arrivals) - 1) / span if span > 0 else 0.0,
    }
    if args.roots:
        summary["roots"] = roots
    print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    sys.exit(main())
