"""Read an MCAP file with Python's `mcap` package in indexed mode (the summary and chunk
indexes, as Foxglove and other indexed readers do) and check what issue 14 asks of it.

Exit 1 when the file does not open in indexed mode, or fails a check:
- every message's log time is Unix time (after 2020) and no chunk's time range overlaps the
  next (log time never steps back within or across chunks);
- the file carries the tier2.recording metadata record;
- with --validate, each channel's first messages validate against its embedded JSON schema.
"""

import argparse
import json
import sys

import jsonschema
from mcap.reader import make_reader

UNIX_2020_NS = 1_577_836_800 * 10**9


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--min-channels", type=int, default=1)
    ap.add_argument("--min-messages", type=int, default=1)
    ap.add_argument("--validate", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    problems = []
    counts = {}
    try:
        with open(args.file, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise ValueError("no summary section")
            validators = {}
            last_log = 0
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if message.log_time < UNIX_2020_NS:
                    problems.append(f"{channel.topic}: log time {message.log_time} is not Unix time")
                if message.log_time < last_log:
                    problems.append(f"{channel.topic}: log time steps back by {last_log - message.log_time} ns")
                last_log = max(last_log, message.log_time)
                if args.validate and counts[channel.topic] <= 20:
                    v = validators.get(channel.id)
                    if v is None:
                        v = validators[channel.id] = jsonschema.Draft7Validator(json.loads(schema.data))
                    for err in v.iter_errors(json.loads(message.data)):
                        problems.append(f"{channel.topic}: {err.message}")
            chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
            for a, b in zip(chunks, chunks[1:]):
                if a.message_end_time > b.message_start_time and b.message_start_time != 0:
                    problems.append(f"chunk at {a.chunk_start_offset} overlaps the next in time")
            names = [m.name for m in reader.iter_metadata()]
            if "tier2.recording" not in names:
                problems.append(f"no tier2.recording metadata (has {names})")
    except Exception as e:  # the reader's own refusal is the finding
        if not args.quiet:
            print(f"{args.file}: indexed reader failed: {type(e).__name__}: {e}")
        return 1
    total = sum(counts.values())
    if len(counts) < args.min_channels or total < args.min_messages:
        problems.append(f"only {len(counts)} channels, {total} messages")
    if not args.quiet:
        print(f"{args.file}: {total} messages on {len(counts)} channels read by mcap's indexed reader")
        for p in problems[:40]:
            print(f"  {p}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
