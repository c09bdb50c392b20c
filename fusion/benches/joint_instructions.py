#!/usr/bin/env python3
"""Instructions per sample pair in `JointEstimator::update` on each real trial, lever arms
given, counted by valgrind's callgrind over `tier2 joint` (docs/joint.md, "Speed"). Unlike a
timing, the count is the same on every run, so it shows what a change to the estimator saved
on a machine too noisy to time a few per cent; this machine retires about four instructions
per cycle on this code, so the count is also a fair guide to its time.

Usage: python3 fusion/benches/joint_instructions.py [TIER2] [DATA_DIR]
(defaults target/release/tier2, ../shared/data/joints; needs `valgrind`, Debian's package).
"""
import gzip, json, os, re, shutil, subprocess, sys, tempfile

tier2 = sys.argv[1] if len(sys.argv) > 1 else "target/release/tier2"
data = sys.argv[2] if len(sys.argv) > 2 else "../shared/data/joints"
for tool in ("valgrind",):
    if shutil.which(tool) is None:
        sys.exit(f"joint_instructions: `{tool}` not found (apt-get install valgrind)")
if not os.path.exists(tier2):
    sys.exit(f"joint_instructions: {tier2} not found (cargo build --release -p tier2-daemon)")

# Collected only inside the estimator's update (and what it calls): valgrind's own total is
# then the count, with no reading of callgrind_annotate's per-file split of inlined code.
REFS = re.compile(r"I\s+refs:\s+([\d,]+)")

with tempfile.TemporaryDirectory() as tmp:
    for trial, m in sorted(json.load(open(os.path.join(data, "trials.json"))).items()):
        paths = {}
        for side in ("a", "b"):
            paths[side] = os.path.join(tmp, f"{trial}.{side}.csv")
            with gzip.open(os.path.join(data, f"{trial}.{side}.csv.gz"), "rb") as f:
                open(paths[side], "wb").write(f.read())
        levers = [",".join(repr(v) for v in m[k]) for k in ("r_a_m", "r_b_m")]
        run = subprocess.run(
            ["valgrind", "--tool=callgrind", "--toggle-collect=*JointEstimator::update*",
             f"--callgrind-out-file={os.path.join(tmp, 'callgrind.out')}", tier2, "joint",
             "--a", paths["a"], "--b", paths["b"], "--out", os.path.join(tmp, "rel.csv"),
             "--rate", str(m["rate_hz"]), "--dof", str(m["dof"]),
             f"--lever-a={levers[0]}", f"--lever-b={levers[1]}"],
            capture_output=True, text=True)
        refs = REFS.search(run.stderr)
        if run.returncode != 0 or refs is None:
            sys.exit(f"joint_instructions: {trial}: valgrind failed:\n{run.stderr[-2000:]}")
        count = int(refs.group(1).replace(",", ""))
        if count == 0:
            sys.exit(f"joint_instructions: {trial}: no instruction inside JointEstimator::update "
                     "(a release build with symbols is needed)")
        print(f"{trial} (dof {m['dof']}): {count / m['samples']:.0f} instructions per pair")
