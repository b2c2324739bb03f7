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
  for s in $sizes; do
    # The error model the scheduler loads: measured by tradeoff at this
    # size on 2 views, all levels (kept between runs).
    tdir="$out/$name-$s-tradeoff"
    if [[ ! -f "$tdir/errors.txt" ]]; then
      "$bin" tradeoff "$m" --size "${s}x${s}" --views 2 --repeats 2 --out "$tdir" \
        >"$tdir.txt" 2>&1 || echo "failed: tradeoff $name $s" >&2
    fi
    ctls="tetcast vtk-rule fixed:5"
    [[ $s == 512 ]] && ctls="tetcast tetcast-fit vtk-rule fixed:5 fixed:4,9"
    # CTLS="tetcast" reruns one controller only.
    ctls=${CTLS:-$ctls}
    for c in $ctls; do
      tag="$name-$s-${c//[:,]/_}"
      extra=()
      [[ $c == vtk-rule || $c == fixed:5 ]] && extra+=(--no-levels)
      [[ $c == tetcast* ]] && extra+=(--errors "$tdir/errors.txt")
      echo "== $tag (load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
      "$bin" replay "$m" --size "${s}x${s}" --hz 30 --seconds "$secs" \
        --controller "$c" "${extra[@]}" --check-exact \
        --report "$out/$tag.json" >"$out/$tag.txt" 2>&1 || echo "failed: $tag" >&2
    done
  done
done
python3 benches/replay/table.py "$out" >benches/figures/replay.md
cat benches/figures/replay.md
