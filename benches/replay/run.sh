#!/usr/bin/env bash
# Replay an orbit on the demo and the real data sets at 30 Hz, at 512² and
# 1024², under tetcast's controllers, VTK's rule and fixed settings with the real error of every frame
# (--check-exact, outside the timed loop); then tabulate into
# benches/figures/replay.md.
#
#   benches/replay/run.sh [SECONDS] [SIZES]    (defaults: 2 "512 1024")
#
# Needs TETCAST_DATA for the real sets (skipped without it). The pyramids
# of the levels of detail are built into the cache on first use.
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:-2}
sizes=${2:-"512 1024"}
out=target/replay-bench
mkdir -p "$out"
cargo build --release -p tetcast >/dev/null
bin=target/release/tetcast
sets=("demo")
if [[ -n "${TETCAST_DATA:-}" ]]; then
  sets+=("$TETCAST_DATA/bluntfinxyz.bin" "$TETCAST_DATA/combxyz.bin" "$TETCAST_DATA/postxyz.bin")
fi
for m in "${sets[@]}"; do
  name=$(basename "$m" | sed 's/xyz.bin//')
  # The error model the scheduler loads: measured by tradeoff at 512² on 2
  # views, all levels (used at 1024² too).
  if [[ ! -f "$out/$name-tradeoff/errors.txt" ]]; then
    "$bin" tradeoff "$m" --size 512x512 --views 2 --repeats 2 --out "$out/$name-tradeoff" \
      >"$out/$name-tradeoff.txt" 2>&1 || echo "failed: tradeoff $name" >&2
  fi
  for s in $sizes; do
    ctls="tetcast vtk-rule fixed:5"
    [[ $s == 512 ]] && ctls="tetcast tetcast-fit vtk-rule fixed:5 fixed:4,9"
    for c in $ctls; do
      tag="$name-$s-${c//[:,]/_}"
      extra=()
      [[ $c == vtk-rule || $c == fixed:5 ]] && extra+=(--no-levels)
      [[ $c == tetcast* ]] && extra+=(--errors "$out/$name-tradeoff/errors.txt")
      echo "== $tag (load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
      "$bin" replay "$m" --size "${s}x${s}" --hz 30 --seconds "$secs" \
        --controller "$c" "${extra[@]}" --check-exact \
        --report "$out/$tag.json" >"$out/$tag.txt" 2>&1 || echo "failed: $tag" >&2
    done
  done
done
python3 benches/replay/table.py "$out" >benches/figures/replay.md
cat benches/figures/replay.md
