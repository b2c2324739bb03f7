#!/usr/bin/env bash
# Replay an orbit on the demo and the real data sets at 30 Hz, at 512²,
# 1024² and 1920x1080, under tetcast's controllers, VTK's rule and fixed
# settings, with the real error of every frame (--check-exact, outside the
# timed loop); then tabulate into benches/figures/replay.md.
#
#   benches/replay/run.sh [SECONDS] [SIZES]
#
# SECONDS defaults to 2, SIZES to "512x512 1024x1024 1920x1080" (a bare N
# is NxN). The tetcast controllers choose by the calibrated error model
# (measured on first use, cached beside the levels of detail); ERRORS=tradeoff
# makes them load the table `tetcast tradeoff` measures at the same size
# (2 views, kept between runs) instead. CTLS="tetcast" reruns one
# controller only; TETCAST_BIN=path uses that binary instead of building
# the release one (to check the script on a tiny size, say).
#
# Needs TETCAST_DATA for the real sets (skipped without it). The pyramids
# of the levels of detail are built into the cache on first use.
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:-2}
sizes=${2:-"512x512 1024x1024 1920x1080"}
errors=${ERRORS:-calibrated}
out=${OUT:-target/replay-bench}
mkdir -p "$out"
if [[ -n "${TETCAST_BIN:-}" ]]; then
  bin=$TETCAST_BIN
else
  cargo build --release -p tetcast >/dev/null
  bin=target/release/tetcast
fi
sets=("demo")
if [[ -n "${TETCAST_DATA:-}" ]]; then
  sets+=("$TETCAST_DATA/bluntfinxyz.bin" "$TETCAST_DATA/combxyz.bin" "$TETCAST_DATA/postxyz.bin")
fi
for m in "${sets[@]}"; do
  name=$(basename "$m" | sed 's/xyz.bin//')
  for s in $sizes; do
    [[ $s == *x* ]] || s="${s}x${s}"
    err=(--errors calibrated)
    if [[ $errors == tradeoff ]]; then
      tdir="$out/$name-$s-tradeoff"
      if [[ ! -f "$tdir/errors.txt" ]]; then
        "$bin" tradeoff "$m" --size "$s" --views 2 --repeats 2 --out "$tdir" \
          >"$tdir.txt" 2>&1 || echo "failed: tradeoff $name $s" >&2
      fi
      err=(--errors "$tdir/errors.txt")
    fi
    ctls="tetcast vtk-rule fixed:5 fixed:4,9"
    [[ $s == 512x512 ]] && ctls="tetcast tetcast-fit vtk-rule fixed:5 fixed:4,9"
    ctls=${CTLS:-$ctls}
    for c in $ctls; do
      tag="$name-$s-${c//[:,]/_}"
      extra=()
      [[ $c == vtk-rule || $c == fixed:5 ]] && extra+=(--no-levels)
      [[ $c == tetcast* ]] && extra+=("${err[@]}")
      echo "== $tag (load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
      "$bin" replay "$m" --size "$s" --hz 30 --seconds "$secs" \
        --controller "$c" "${extra[@]}" --check-exact \
        --report "$out/$tag.json" >"$out/$tag.txt" 2>&1 || echo "failed: $tag" >&2
    done
  done
done
python3 benches/replay/table.py "$out" "$secs" "$errors" >"${TABLE:-benches/figures/replay.md}"
cat "${TABLE:-benches/figures/replay.md}"
