"""A late joiner on the suit's Zenoh keys, written with eclipse-zenoh (Zenoh's own Python API).

Listens on --listen (the suit connects to it), subscribes to etextile/<suit>/**, prints
"ready" once subscribed, and after the first orientation arrives asks etextile/<suit>/config.
Once the suit has been quiet for --quiet seconds (or --limit seconds pass) it prints one JSON
line summarising what arrived. The decoding is zenoh's and Python's json, not ours.
"""

import argparse
import json
import math
import sys
import threading
import time

import zenoh


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--listen", required=True)
    ap.add_argument("--suit", required=True)
    ap.add_argument("--quiet", type=float, default=2.0)
    ap.add_argument("--limit", type=float, default=60.0)
    args = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([args.listen]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)

    lock = threading.Lock()
    state = {
        "samples": 0,
        "orientations": 0,
        "per_sensor": {},
        "keys": set(),
        "schemas": set(),
        "bad": [],
        "worst_norm_error": 0.0,
        "time_steps_back": 0,
        "time_repeats": 0,
        "with_zenoh_timestamp": 0,
        "acquired_matches_payload": 0,
        "last": time.monotonic(),
        "first": None,
    }
    last_t = {}

    def on_sample(sample: "zenoh.Sample") -> None:
        key = str(sample.key_expr)
        try:
            payload = json.loads(sample.payload.to_bytes())
            env = json.loads(sample.attachment.to_bytes()) if sample.attachment else None
        except Exception as e:  # noqa: BLE001 - reported, not hidden
            with lock:
                state["bad"].append(f"{key}: {e}")
            return
        with lock:
            state["samples"] += 1
            state["last"] = time.monotonic()
            state["keys"].add(key)
            if sample.timestamp is not None:
                state["with_zenoh_timestamp"] += 1
            if env is None:
                state["bad"].append(f"{key}: no attachment")
                return
            state["schemas"].add(env["schema"])
            if not key.startswith(f"etextile/{args.suit}/sensor/") or not key.endswith("/orientation"):
                return
            if env["schema"] != "etextile.Orientation":
                state["bad"].append(f"{key}: schema {env['schema']}")
            q = payload["orientation"]
            n = math.sqrt(q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2)
            state["worst_norm_error"] = max(state["worst_norm_error"], abs(n - 1.0))
            ts = payload["timestamp"]
            t_ns = ts["sec"] * 1_000_000_000 + ts["nsec"]
            if t_ns == env["acquired_ns"]:
                state["acquired_matches_payload"] += 1
            sensor = payload["sensor"]
            if t_ns < last_t.get(sensor, -1):
                state["time_steps_back"] += 1
            if t_ns == last_t.get(sensor, -1):
                state["time_repeats"] += 1
            last_t[sensor] = t_ns
            state["per_sensor"][str(sensor)] = state["per_sensor"].get(str(sensor), 0) + 1
            state["orientations"] += 1
            if state["first"] is None:
                state["first"] = time.monotonic()

    sub = session.declare_subscriber(f"etextile/{args.suit}/**", on_sample)
    print("ready", flush=True)

    start = time.monotonic()
    config = None
    config_error = None
    while time.monotonic() - start < args.limit:
        time.sleep(0.05)
        with lock:
            first, last = state["first"], state["last"]
        if first is not None and config is None and config_error is None:
            try:
                for reply in session.get(f"etextile/{args.suit}/config", timeout=3.0):
                    if reply.ok is not None:
                        config = json.loads(reply.ok.payload.to_bytes())
                        config["_reply_key"] = str(reply.ok.key_expr)
                    else:
                        config_error = str(reply.err.payload.to_bytes())
                if config is None and config_error is None:
                    config_error = "no reply"
            except Exception as e:  # noqa: BLE001
                config_error = str(e)
        if first is not None and time.monotonic() - last > args.quiet:
            break

    sub.undeclare()
    session.close()
    with lock:
        report = {
            "samples": state["samples"],
            "orientations": state["orientations"],
            "per_sensor": state["per_sensor"],
            "keys": sorted(state["keys"]),
            "schemas": sorted(state["schemas"]),
            "bad": state["bad"][:10],
            "worst_norm_error": state["worst_norm_error"],
            "time_steps_back": state["time_steps_back"],
            "time_repeats": state["time_repeats"],
            "with_zenoh_timestamp": state["with_zenoh_timestamp"],
            "acquired_matches_payload": state["acquired_matches_payload"],
            "config": config,
            "config_error": config_error,
        }
    print(json.dumps(report), flush=True)


if __name__ == "__main__":
    sys.exit(main())
