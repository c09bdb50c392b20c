#!/usr/bin/env bash
# The stick figure of docs/figures/stick_walk.{svg,png}: five seconds into a simulated walk
# (seed 3), `tier2 plot`'s own SVG, rendered to PNG with cairosvg (PyPI) when it is installed.
# `--check` regenerates the SVG only and fails when it differs from the committed one (CI).
set -euo pipefail
tier2=${TIER2:-target/release/tier2}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$tier2" simulate --motion walk --duration 10 --seed 3 --out "$work/walk.mcap" > /dev/null
"$tier2" plot "$work/walk.mcap" --out "$work/figs" --at 5 > /dev/null 2>&1
if [ "${1:-}" = "--check" ]; then
  cmp "$work/figs/stick_5.00s.svg" "$here/stick_walk.svg" \
    || { echo "docs/figures/stick_walk.svg is not what tier2 plot draws now: run $0"; exit 1; }
  echo "docs/figures/stick_walk.svg is current"
  exit 0
fi
cp "$work/figs/stick_5.00s.svg" "$here/stick_walk.svg"
python3 -c "import cairosvg, sys; cairosvg.svg2png(url=sys.argv[1], write_to=sys.argv[2])" \
  "$here/stick_walk.svg" "$here/stick_walk.png"
echo "wrote $here/stick_walk.svg and .png"
