"""The issue-15 attack table, re-run on a release binary (docs/hardening.md).

python3 docs/attack_release.py TIER2 [--n 10000] [--only mutate,sigterm,live,idle,disk]

TIER2 is the binary (target/release/tier2). Parts:
  mutate   N mutated inputs per reader through the commands that read them: recordings through
           export/plot/replay/calibrate/recover (in turn), IMU CSVs through fuse/joint, suit
           configs and calibration files through simulate, bridge bytes through decode, and live
           client messages to one `simulate --live` daemon. Outcomes: ok, error (a clear
           non-zero exit), panic (exit 101 or "panicked" on stderr), signal (e.g. SIGABRT),
           timeout (over 60 s).
  sigterm  20 times: `tier2 run` on a pty flooded faster than the pipeline drains, SIGTERM after
           3 s; the time to exit, the exit code, and whether the file is complete (summary,
           footer, closing magic).
  live     `tier2 run` on a pty paced like the garment, with --live; hostile clients (150,000
           and 200,000 unsubscribe ids, an unfinished 60-MiB message, a client that subscribes
           to everything and never reads); the recording's largest gap between packets.
  idle     2,000 idle TCP connections to the live port of a recording daemon rotating every
           MiB: its peak threads and descriptors, its largest packet gap, that it keeps going.
  disk     a 1-MiB tmpfs (needs root; skipped otherwise): `run` until the disk is full, then 3
           restarts with it still full: the errors, what the file keeps, no 0-byte files.

Inputs are made by the binary itself (`simulate`), mutated with seed 15. Prints one JSON object
per part and a Markdown table at the end.
"""
import argparse
import base64
import concurrent.futures
import json
import os
import random
import re
import resource
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import mcap.reader  # pip install mcap

CORPUS = Path(__file__).resolve().parent.parent / "tier2-daemon" / "fuzz" / "corpus"


# ---------------------------------------------------------------------------------------------
# Mutations (as tests/fuzz.rs mutates: bit flips, interesting bytes and u64s, runs inserted,
# deleted and duplicated, truncation).

INTERESTING_U64 = [3779145061735213880, 2**64 - 1, 2**32, 2**63, 0]


def mutate(rng, seed):
    b = bytearray(seed)
    for _ in range(rng.randint(1, 4)):
        kind = rng.randrange(7)
        n = len(b)
        if kind <= 1 and n:
            p = rng.randrange(n)
            b[p] ^= 1 << rng.randrange(8)
        elif kind == 2 and n > 8:
            p = rng.randrange(n - 8)
            v = rng.choice(INTERESTING_U64 + [rng.getrandbits(64)])
            b[p:p + 8] = v.to_bytes(8, "little")
        elif kind == 3:
            p = rng.randrange(n + 1)
            b[p:p] = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 64)))
        elif kind == 4 and n > 1:
            p = rng.randrange(n)
            del b[p:p + rng.randint(1, 64)]
        elif kind == 5 and n > 1:
            p = rng.randrange(n)
            q = rng.randrange(n + 1)
            b[q:q] = b[p:p + rng.randint(1, 256)]
        elif kind == 6 and n > 1 and rng.random() < 0.3:
            del b[rng.randrange(n):]
    return bytes(b)


def outcome(r):
    if r is None:
        return "timeout"
    if r.returncode < 0:
        return "signal"
    if r.returncode == 101 or b"panicked" in r.stderr:
        return "panic"
    return "ok" if r.returncode == 0 else "error"


def run(cmd, timeout=60, **kw):
    try:
        return subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True,
                              timeout=timeout, env=dict(os.environ, NO_COLOR="1"), **kw)
    except subprocess.TimeoutExpired:
        return None


def mutate_part(tier2, n, tmp):
    """N mutants per reader; returns {reader: {outcome: count}} and example failures."""
    rng = random.Random(15)
    base = tmp / "base"
    base.mkdir()
    # A 1-s recording of the simulated garment (every channel the readers use).
    rec = base / "one.mcap"
    subprocess.run([tier2, "simulate", "--duration", "1", "--out", str(rec)],
                   check=True, capture_output=True)
    recording = rec.read_bytes()
    csvs = [p.read_bytes() for p in sorted((CORPUS / "csv").iterdir())]
    good_csv = base / "good.csv"
    good_csv.write_bytes((CORPUS / "csv" / "t_and_mag.csv").read_bytes())
    suit = (CORPUS / "config" / "suit.toml").read_text()
    calib = (CORPUS / "calibration" / "calib.toml").read_bytes()
    # The corpus suit config with its calibration file named (the file is then mutated).
    calibrated_suit = suit.replace("[calibration]", '[calibration]\nfile = "calib.toml"', 1)
    assert calibrated_suit != suit
    frames = [p.read_bytes() for p in sorted((CORPUS / "frames").iterdir())]

    def recording_case(i, d):
        f = d / "in.mcap"
        f.write_bytes(mutate(rng_for(i), recording))
        cmds = [["export", "csv", str(f), "--out", str(d / "o.csv")],
                ["plot", str(f), "--out", str(d / "plots")],
                ["replay", str(f), "--out", str(d / "r.mcap")],
                ["calibrate", "gyro", "--input", str(f), "--sensor", "0",
                 "--out", str(d / "c.toml"), "--window", "0.3"],
                ["recover", str(f), str(d / "rec.mcap")]]
        return cmds[i % len(cmds)]

    def csv_case(i, d):
        r = rng_for(i)
        f = d / "in.csv"
        f.write_bytes(mutate(r, r.choice(csvs)))
        if i % 2 == 0:
            return ["fuse", "--imu", str(f), "--out", str(d / "q.csv"), "--rate", "100"]
        return ["joint", "--a", str(f), "--b", str(good_csv), "--out", str(d / "j.csv"),
                "--rate", "100"]

    def config_case(i, d):
        f = d / "suit.toml"
        f.write_bytes(mutate(rng_for(i), suit.encode()))
        return ["simulate", "--duration", "0.05", "--config", str(f), "--out", str(d / "s.mcap")]

    def calibration_case(i, d):
        (d / "calib.toml").write_bytes(mutate(rng_for(i), calib))
        (d / "suit.toml").write_text(calibrated_suit)
        return ["simulate", "--duration", "0.05", "--config", str(d / "suit.toml"),
                "--out", str(d / "s.mcap")]

    def frames_case(i, d):
        r = rng_for(i)
        f = d / "in.bin"
        f.write_bytes(mutate(r, r.choice(frames)))
        return ["decode", str(f)] if i % 2 == 0 else ["replay", str(f), "--out", str(d / "r.mcap")]

    def rng_for(i):
        return random.Random(rng_seed * 1_000_003 + i)

    results = {}
    failures = {}
    for reader, case in [("recording", recording_case), ("csv", csv_case),
                         ("config", config_case), ("calibration", calibration_case),
                         ("frames", frames_case)]:
        rng_seed = rng.getrandbits(32)
        tally = {}
        errors = {}
        start = time.time()

        def one(i):
            d = tmp / f"{reader}-{i % 4096}"
            d.mkdir(exist_ok=True)
            cmd = case(i, d)
            r = run([tier2] + cmd, cwd=d)
            return i, cmd[0], outcome(r), (r.stderr[-300:] if r is not None else b"")

        def reason(err):
            """An error's last line, numbers and paths taken out, to tally them."""
            lines = [l for l in err.decode(errors="replace").splitlines() if l.strip()]
            last = lines[-1] if lines else ""
            last = re.sub(r"/tmp/\S+", "FILE", last)
            return re.sub(r"\d+(\.\d+)?", "N", last)[:120]

        with concurrent.futures.ThreadPoolExecutor(2) as pool:
            for i, cmd, kind, err in pool.map(one, range(n)):
                key = f"{cmd} {kind}"
                tally[key] = tally.get(key, 0) + 1
                if kind == "error":
                    errors[(cmd, reason(err))] = errors.get((cmd, reason(err)), 0) + 1
                if kind in ("panic", "signal", "timeout"):
                    failures.setdefault(reader, []).append((i, cmd, kind, err.decode(errors="replace")))
        top = sorted(errors.items(), key=lambda kv: -kv[1])[:6]
        results[reader] = {"inputs": n, "seconds": round(time.time() - start), "outcomes": tally,
                           "top_errors": [f"{c}: {m} ({k})" for (c, m), k in top]}
        print(json.dumps({"reader": reader, **results[reader]}), flush=True)
    results["live"] = live_messages(tier2, n, tmp, random.Random(16))
    print(json.dumps({"reader": "live", **results["live"]}), flush=True)
    for reader, f in failures.items():
        print(f"{reader}: {len(f)} failures, first: {f[:3]}")
    return results


# ---------------------------------------------------------------------------------------------
# A minimal WebSocket client (RFC 6455), so hostile clients can send what a library would not.

def ws_connect(addr, timeout=5):
    host, port = addr.rsplit(":", 1)
    s = socket.create_connection((host, int(port)), timeout=timeout)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
               "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(4096)
        if not chunk:
            raise ConnectionError("closed during the handshake")
        head += chunk
    if not head.startswith(b"HTTP/1.1 101"):
        raise ConnectionError(head[:80])
    return s, head.split(b"\r\n\r\n", 1)[1]


def ws_frame(payload, opcode=1, fin=True, claimed=None):
    n = len(payload) if claimed is None else claimed
    head = bytes([(0x80 if fin else 0) | opcode])
    if n < 126:
        head += bytes([0x80 | n])
    elif n < 65536:
        head += bytes([0x80 | 126]) + n.to_bytes(2, "big")
    else:
        head += bytes([0x80 | 127]) + n.to_bytes(8, "big")
    mask = os.urandom(4)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def ws_read(s, buf, deadline):
    """The next frame (server frames are unmasked) as (opcode, payload); None at the deadline
    or when the server closes."""
    while time.time() < deadline:
        while len(buf) >= 2:
            n = buf[1] & 0x7F
            off = 2
            if n == 126:
                n, off = int.from_bytes(buf[2:4], "big"), 4
            elif n == 127:
                n, off = int.from_bytes(buf[2:10], "big"), 10
            if len(buf) < off + n:
                break
            frame = (buf[0] & 0x0F, bytes(buf[off:off + n]))
            del buf[:off + n]
            return frame
        s.settimeout(max(0.01, deadline - time.time()))
        try:
            chunk = s.recv(65536)
        except socket.timeout:
            return None
        if not chunk:
            return None
        buf.extend(chunk)
    return None


def ws_read_text(s, buf, deadline):
    """The next text message; None at the deadline or when the server closes."""
    while True:
        frame = ws_read(s, buf, deadline)
        if frame is None:
            return None
        if frame[0] == 1:
            return frame[1].decode()


def start_with_live(cmd):
    """Start a daemon with `--live 127.0.0.1:0`; returns (process, address, stderr lines)."""
    p = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, env=dict(os.environ, NO_COLOR="1"))
    lines = []
    addr = None
    while addr is None:
        line = p.stderr.readline().decode(errors="replace")
        if not line:
            raise RuntimeError("the daemon ended before logging its address: " + "".join(lines))
        lines.append(line)
        m = re.search(r"127\.0\.0\.1:(\d+)", line)
        if m:
            addr = m.group(0)
    threading.Thread(target=lambda: lines.extend(l.decode(errors="replace") for l in p.stderr),
                     daemon=True).start()
    return p, addr, lines


def live_messages(tier2, n, tmp, rng):
    """N mutated client messages (text, some binary) to one simulating live daemon, one at a
    time: each is followed by a ping, and counts as handled when the pong comes back (the
    server read past it) or the server closes the connection (it refused it, e.g. text that is
    not UTF-8 or a binary frame)."""
    seeds = [p.read_bytes() for p in sorted((CORPUS / "live").iterdir())]
    p, addr, lines = start_with_live([tier2, "simulate", "--duration", "3600", "--live",
                                      "127.0.0.1:0", "--out", str(tmp / "live.mcap")])
    handled = closed = replies = refused = 0
    start = time.time()
    try:
        while handled + closed < n:
            try:
                s, rest = ws_connect(addr)
            except (ConnectionError, OSError):
                refused += 1
                time.sleep(0.05)
                continue
            buf = bytearray(rest)
            try:
                while handled + closed < n:
                    msg = mutate(rng, rng.choice(seeds))
                    s.sendall(ws_frame(msg, opcode=1 if rng.random() < 0.9 else 2))
                    s.sendall(ws_frame(b"p", opcode=9))
                    while True:
                        frame = ws_read(s, buf, time.time() + 5)
                        if frame is None or frame[0] == 8:
                            raise ConnectionResetError
                        if frame[0] == 10:
                            handled += 1
                            break
                        if frame[0] == 1 and b'"status"' in frame[1]:
                            replies += 1
            except OSError:
                closed += 1
            s.close()
        alive = p.poll() is None
    finally:
        p.send_signal(signal.SIGTERM)
        code = p.wait(30)
    panicked = any("panicked" in l for l in lines)
    # `simulate` has no SIGTERM handler: -15 is its normal end here. What counts is that it
    # served every message and was still running, without a panic.
    return {"inputs": handled + closed, "seconds": round(time.time() - start),
            "handled": handled, "refused_by_closing": closed, "status_replies": replies,
            "connections_refused": refused, "alive_after": alive, "exit": code,
            "outcomes": {"panic" if panicked else ("ok" if alive else "died"): handled + closed}}


# ---------------------------------------------------------------------------------------------
# The serial side: a pty fed the simulated garment's bytes.

def garment_bytes(tier2, tmp, seconds):
    """[(t_s, bytes)] of the bridge bytes `simulate` records on /raw."""
    rec = tmp / f"garment-{seconds}.mcap"
    if not rec.exists():
        subprocess.run([tier2, "simulate", "--duration", str(seconds), "--out", str(rec)],
                       check=True, capture_output=True)
    out = []
    with open(rec, "rb") as f:
        for _, channel, message in mcap.reader.make_reader(f).iter_messages(topics=["/raw"]):
            out.append((message.log_time / 1e9, base64.b64decode(json.loads(message.data)["data"])))
    t0 = out[0][0]
    return [(t - t0, b) for t, b in out]


def open_pty():
    import tty
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


class Feeder:
    """`feed` in a process of its own: a hostile client building 6 MB of JSON in this process
    must not delay the garment's bytes (that would be a gap of the test's making)."""

    def __init__(self, master, reads, paced=True):
        import multiprocessing
        self.stop = multiprocessing.Event()
        self.p = multiprocessing.Process(target=feed, args=(master, reads, self.stop, paced),
                                         daemon=True)
        self.p.start()

    def set(self):
        self.stop.set()
        self.p.join(5)
        if self.p.is_alive():
            self.p.kill()


def feed(master, reads, stop, paced=True, loop=True):
    """Write `reads` into the pty master, at their times or as fast as it takes them."""
    while not stop.is_set():
        start = time.time()
        for t, b in reads:
            if stop.is_set():
                return
            if paced:
                wait = t - (time.time() - start)
                if wait > 0:
                    time.sleep(wait)
            try:
                os.write(master, b)
            except OSError:
                return
        if not loop:
            return


def complete(path):
    """Whether the MCAP file has its summary, footer and closing magic."""
    data = Path(path).read_bytes()
    if not data.endswith(b"\x89MCAP0\r\n"):
        return False
    try:
        with open(path, "rb") as f:
            summary = mcap.reader.make_reader(f).get_summary()
        return summary is not None and summary.statistics is not None
    except Exception:
        return False


def packet_gaps(path, window=None):
    """Largest gap between consecutive packets of any one sensor, s, and the packet count; with
    `window` (Unix s, from, to), also the largest gap ending inside it and outside it."""
    last, worst, n = {}, [0.0, 0.0, 0.0], 0
    with open(path, "rb") as f:
        for _, channel, m in mcap.reader.make_reader(f).iter_messages():
            if channel.topic.endswith("/packet") and channel.topic.startswith("/sensor/"):
                t = m.log_time / 1e9
                if channel.topic in last:
                    gap = t - last[channel.topic]
                    worst[0] = max(worst[0], gap)
                    if window:
                        inside = window[0] <= t <= window[1] + 0.5
                        worst[1 if inside else 2] = max(worst[1 if inside else 2], gap)
                last[channel.topic] = t
                n += 1
    return (worst[0], n) if window is None else (worst[0], n, worst[1], worst[2])


def sigterm_part(tier2, tmp, trials=20):
    reads = garment_bytes(tier2, tmp, 10)
    rows = []
    for i in range(trials):
        master, slave, name = open_pty()
        out = tmp / f"term-{i}.mcap"
        p = subprocess.Popen([tier2, "run", "--port", name, "--out", str(out)],
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        time.sleep(0.5)
        stop = Feeder(master, reads, paced=False)
        time.sleep(3)
        sent = time.time()
        p.send_signal(signal.SIGTERM)
        try:
            code = p.wait(20)
            took = time.time() - sent
        except subprocess.TimeoutExpired:
            p.kill()
            code, took = "hung", None
        stop.set()
        os.close(slave)
        os.close(master)
        rows.append({"exit": code, "seconds": None if took is None else round(took, 3),
                     "complete": complete(out)})
    ok = sum(1 for r in rows if r["exit"] == 0 and r["complete"] and r["seconds"] <= 2)
    return {"trials": trials, "exit_0_complete_within_2s": ok,
            "slowest_s": max((r["seconds"] or 99) for r in rows), "rows": rows}


def live_daemon(tier2, tmp, name, extra=()):
    master, slave, pty = open_pty()
    out = tmp / f"{name}.mcap"
    p, addr, lines = start_with_live([tier2, "run", "--port", pty, "--out", str(out),
                                      "--live", "127.0.0.1:0", *extra])
    return master, slave, p, addr, lines, out


def hostile(addr, kind):
    """One hostile client; returns what happened to it."""
    try:
        s, rest = ws_connect(addr)
    except (ConnectionError, OSError) as e:
        return f"refused ({e})"
    buf = bytearray(rest)
    info = ws_read_text(s, buf, time.time() + 2) or ""
    try:
        if kind.startswith("unsubscribe"):
            ids = int(kind.split()[1])
            s.sendall(ws_frame(json.dumps({"op": "unsubscribe",
                                           "subscriptionIds": list(range(ids))}).encode()))
        elif kind == "unfinished 60 MiB":
            s.sendall(ws_frame(b"{" * 65536, claimed=60 << 20)[:65536 + 14])
            time.sleep(3)
        elif kind == "subscribe all, never read":
            adv = ""
            deadline = time.time() + 3
            while '"advertise"' not in adv and time.time() < deadline:
                adv = ws_read_text(s, buf, deadline) or ""
            chans = [c["id"] for c in json.loads(adv).get("channels", [])] if adv else []
            s.sendall(ws_frame(json.dumps({"op": "subscribe", "subscriptions":
                       [{"id": i, "channelId": c} for i, c in enumerate(chans)]}).encode()))
            time.sleep(8)  # never reads: the server's queue for it fills
        s.settimeout(2)
        got = s.recv(65536)
        result = f"server replied {len(got)} bytes" if got else "server closed"
    except OSError as e:
        result = f"server closed ({e.__class__.__name__})"
    s.close()
    return result + ("" if info else "; no serverInfo")


def live_part(tier2, tmp):
    reads = garment_bytes(tier2, tmp, 10)
    master, slave, p, addr, lines, out = live_daemon(tier2, tmp, "hostile")
    stop = Feeder(master, reads, paced=True)
    time.sleep(2)
    clients = {}
    window = [time.time(), None]
    for kind in ["unsubscribe 150000", "unsubscribe 200000", "unfinished 60 MiB",
                 "subscribe all, never read"]:
        clients[kind] = hostile(addr, kind)
    window[1] = time.time()
    time.sleep(2)
    p.send_signal(signal.SIGTERM)
    code = p.wait(30)
    stop.set()
    os.close(slave)
    os.close(master)
    gap, packets, during, quiet = packet_gaps(out, window)
    return {"clients": clients, "hostile_seconds": round(window[1] - window[0], 1),
            "exit": code, "largest_packet_gap_ms": round(gap * 1000, 1),
            "largest_gap_during_hostile_ms": round(during * 1000, 1),
            "largest_gap_otherwise_ms": round(quiet * 1000, 1),
            "packets": packets, "panicked": any("panicked" in l for l in lines)}


def proc_counts(pid):
    return (len(os.listdir(f"/proc/{pid}/task")), len(os.listdir(f"/proc/{pid}/fd")),
            int(re.search(r"VmRSS:\s+(\d+)", Path(f"/proc/{pid}/status").read_text()).group(1)))


def idle_part(tier2, tmp, connections=2000):
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, min(hard, connections + 512)), hard))
    reads = garment_bytes(tier2, tmp, 10)
    master, slave, p, addr, lines, out = live_daemon(tier2, tmp, "idle", ["--rotate-mib", "1"])
    stop = Feeder(master, reads, paced=True)
    time.sleep(2)
    before = proc_counts(p.pid)
    host, port = addr.split(":")
    socks, failed = [], 0
    peak = before
    for i in range(connections):
        try:
            socks.append(socket.create_connection((host, int(port)), timeout=2))
        except OSError:
            failed += 1
        if i % 100 == 0:
            peak = tuple(max(a, b) for a, b in zip(peak, proc_counts(p.pid)))
    for _ in range(20):  # hold them 10 s, past the handshake timeout and a rotation
        peak = tuple(max(a, b) for a, b in zip(peak, proc_counts(p.pid)))
        time.sleep(0.5)
    closed_by_server = 0
    for s in socks:
        s.settimeout(0.01)
        try:
            if s.recv(1) == b"":
                closed_by_server += 1
        except (socket.timeout, BlockingIOError):
            pass
        except OSError:
            closed_by_server += 1
        s.close()
    # A client can still connect afterwards.
    try:
        ws, _ = ws_connect(addr)
        ws.close()
        after_ok = True
    except (ConnectionError, OSError):
        after_ok = False
    time.sleep(2)
    alive = p.poll() is None
    p.send_signal(signal.SIGTERM)
    code = p.wait(30)
    stop.set()
    os.close(slave)
    os.close(master)
    files = sorted(out.parent.glob("idle*.mcap"))
    gaps = [packet_gaps(f) for f in files]
    return {"connections": connections, "connect_failed": failed,
            "closed_by_server": closed_by_server,
            "threads_fds_rss_kib_before": before, "peak_threads_fds_rss_kib": peak,
            "alive_after": alive, "exit": code, "client_after_ok": after_ok,
            "files": len(files), "complete_files": sum(complete(f) for f in files),
            "largest_packet_gap_ms": round(max(g for g, _ in gaps) * 1000, 1),
            "too_many_open_files": any("Too many open files" in l for l in lines)}


def disk_part(tier2, tmp):
    mnt = tmp / "full"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        return {"skipped": "cannot mount a tmpfs (needs root)"}
    try:
        reads = garment_bytes(tier2, tmp, 30)
        runs = []
        for attempt in range(4):
            master, slave, pty = open_pty()
            stop = Feeder(master, reads, paced=True)
            start = time.time()
            r = subprocess.run([tier2, "run", "--port", pty, "--out", str(mnt / "suit.mcap"),
                                "--rotate-minutes", "60"], stdin=subprocess.DEVNULL,
                               capture_output=True, timeout=120, env=dict(os.environ, NO_COLOR="1"))
            stop.set()
            os.close(slave)
            os.close(master)
            err = [l for l in r.stderr.decode(errors="replace").splitlines()
                   if l.startswith("tier2:") or " ERROR " in l]
            runs.append({"exit": r.returncode, "seconds": round(time.time() - start, 1),
                         "error": (err or [""])[-1][-200:]})
        files = sorted(mnt.iterdir())
        first = files[0] if files else None
        kept = None
        if first is not None:
            rec = tmp / "recovered.mcap"
            rr = subprocess.run([tier2, "recover", str(first), str(rec)], capture_output=True)
            kept = {"file": first.name, "bytes": first.stat().st_size,
                    "recover": rr.stderr.decode(errors="replace").strip()[-200:],
                    "recovered_packets": packet_gaps(rec)[1] if rr.returncode == 0 else None}
        # A finished MCAP ends with its footer and the closing magic (MCAP spec).
        finished = [f.name for f in files if f.read_bytes().endswith(b"\x89MCAP0\r\n")]
        return {"runs": runs, "files": [(f.name, f.stat().st_size) for f in files],
                "finished_files": finished,
                "zero_byte_files": sum(1 for f in files if f.stat().st_size == 0), "first": kept}
    finally:
        subprocess.run(["umount", str(mnt)])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("tier2")
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--only", default="mutate,sigterm,live,idle,disk")
    a = ap.parse_args()
    tier2 = str(Path(a.tier2).resolve())
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for part in a.only.split(","):
            t = time.time()
            if part == "mutate":
                r = mutate_part(tier2, a.n, tmp)
            elif part == "sigterm":
                r = sigterm_part(tier2, tmp)
            elif part == "live":
                r = live_part(tier2, tmp)
            elif part == "idle":
                r = idle_part(tier2, tmp)
            elif part == "disk":
                r = disk_part(tier2, tmp)
            else:
                sys.exit(f"unknown part {part}")
            print(json.dumps({"part": part, "seconds": round(time.time() - t), "result": r}),
                  flush=True)


if __name__ == "__main__":
    main()
