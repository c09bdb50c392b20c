#!/usr/bin/env bash
# Interop check (issue 14): tier2's outputs read by the code of the tools they are for.
#  1. a fresh `tier2 simulate` recording: every channel through Foxglove Studio's parseChannel
#     (from the @foxglove/studio-base npm bundle) via Foxglove's indexed MCAP reader
#     (@mcap/core), and Python's `mcap` indexed reader (make_reader(f).iter_messages()) with
#     each channel's messages validated against its embedded schema (jsonschema);
#  2. the live server: every advertised channel through Foxglove's WebSocket client and
#     parseChannel, and bad requests answered with error statuses; its `npose` service called
#     through the same client;
#  3. a SIGKILLed recording: refused by the indexed reader, then `tier2 recover` and read by
#     the Python and Foxglove indexed readers;
#  4. `tier2 export bvh` of a walk through PyPI's `bvh` parser: hierarchy, channels, frame
#     rate, the rest pose on the floor and the walking figure's ankles on it.
# Usage: tests/interop/run.sh PATH/TO/tier2   (installs its npm and PyPI packages itself)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tier2=$(realpath "$1")
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT

(cd "$here" && npm ci --no-audit --no-fund --silent)
python3 -m pip install --quiet mcap==1.6.0 zstandard jsonschema bvh==0.3

port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
# Up to 60 s: `tier2 simulate` calibrates the garment on its wearer before it listens.
wait_port() {
  for _ in $(seq 1 600); do
    (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null && return 0
    sleep 0.1
  done
  echo "nothing listens on $1"; return 1
}

echo "-- recording"
(cd "$work" && "$tier2" simulate --duration 10 --out sim.mcap > /dev/null)
node "$here/recording.mjs" "$work/sim.mcap" 30
python3 "$here/mcap_indexed.py" "$work/sim.mcap" --min-channels 30 --validate

echo "-- live server"
p=$(port)
(cd "$work" && exec "$tier2" simulate --real-time --live "127.0.0.1:$p" --duration 14 --out live.mcap > /dev/null 2>&1) &
wait_port "$p"
node "$here/live.mjs" "ws://127.0.0.1:$p" 6 30
wait

echo "-- live service npose"
p=$(port)
(cd "$work" && exec "$tier2" simulate --motion still --real-time --live "127.0.0.1:$p" --duration 8 --out npose.mcap > /dev/null 2>&1) &
wait_port "$p"
node "$here/npose_service.mjs" "ws://127.0.0.1:$p" 4
wait

echo "-- killed recording"
p=$(port)
(cd "$work" && exec "$tier2" simulate --real-time --live "127.0.0.1:$p" --duration 60 --out killed.mcap > /dev/null 2>&1) &
victim=$!
wait_port "$p"
sleep 4
kill -KILL "$victim"
wait "$victim" 2>/dev/null || true
if python3 "$here/mcap_indexed.py" "$work/killed.mcap" --quiet; then
  echo "the killed file opened in the indexed reader without recovery: the check below proves nothing"; exit 1
fi
"$tier2" recover "$work/killed.mcap" "$work/recovered.mcap"
python3 "$here/mcap_indexed.py" "$work/recovered.mcap" --min-channels 30 --min-messages 1000
node "$here/recording.mjs" "$work/recovered.mcap" 30
echo "-- BVH"
(cd "$work" && "$tier2" simulate --motion walk --duration 20 --out walk.mcap > /dev/null \
  && "$tier2" export bvh walk.mcap --out walk.bvh)
python3 "$here/bvh_check.py" "$work/walk.bvh" --fps 60 --min-travel 4
echo "interop: all channels accepted"
