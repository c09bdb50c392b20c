"""Flipped-bit attack on `tier2 export csv` and `tier2 calibrate gyro` (docs/recording-reader.md).

python3 docs/attack_recordings.py N RECORDING.mcap TIER2_BINARY...

Writes N copies of RECORDING with 1-4 random bits flipped (seed 15), runs both commands of each
binary on each, and tallies the outcomes: ok, error (a clear non-zero exit), panic (exit 101),
signal (killed, e.g. SIGABRT), timeout (over 60 s).
"""
import collections
import random
import subprocess
import sys
import tempfile
from pathlib import Path

n, recording, binaries = int(sys.argv[1]), Path(sys.argv[2]), sys.argv[3:]
src = recording.read_bytes()
rng = random.Random(15)
tally = {b: collections.Counter() for b in binaries}
with tempfile.TemporaryDirectory() as tmp:
    tmp = Path(tmp)
    for i in range(n):
        b = bytearray(src)
        for _ in range(rng.randint(1, 4)):
            p = rng.randrange(8, len(b))
            b[p] ^= 1 << rng.randrange(8)
        f = tmp / "mutated.mcap"
        f.write_bytes(b)
        for exe in binaries:
            for cmd in (["export", "csv", str(f), "--out", str(tmp / "o.csv")],
                        ["calibrate", "gyro", "--input", str(f), "--sensor", "0",
                         "--out", str(tmp / "o.toml"), "--window", "0.3"]):
                try:
                    r = subprocess.run([exe] + cmd, stdin=subprocess.DEVNULL,
                                       capture_output=True, timeout=60)
                    code = r.returncode
                    kind = ("signal" if code < 0 else "panic" if code == 101
                            else "ok" if code == 0 else "error")
                except subprocess.TimeoutExpired:
                    kind = "timeout"
                tally[exe][(cmd[0], kind)] += 1
for exe in binaries:
    print(exe, dict(sorted(tally[exe].items())))
