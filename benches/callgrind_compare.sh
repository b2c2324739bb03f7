#!/usr/bin/env bash
# Instructions, simulated cache misses and mispredicted branches per walk
# step, two tetcast
# binaries side by side: callgrind counts, repeatable whatever else runs
# (no timing). Each exact frame is rendered on one thread; the walk is the
# inclusive cost of the tile workers (`TileCtx::tile`), divided by the
# segments the renderer reports.
#
# usage: benches/callgrind_compare.sh OLD_BIN NEW_BIN [SIZE]
# Needs TETCAST_DATA (Blunt Fin, Combustion, Post); SIZE defaults to 128.
set -euo pipefail
old=$1; new=$2; size=${3:-128}
d=${TETCAST_DATA:?set TETCAST_DATA}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
printf '%-12s %-4s %12s %10s %10s %10s %10s %10s\n' set bin segments Ir/step D1mr/step LLmr/step Bcm/step fail
for m in bluntfinxyz combxyz postxyz; do
  for tag in old new; do
    bin=$old; [ $tag = new ] && bin=$new
    out="$tmp/$tag.$m"
    valgrind --tool=callgrind --cache-sim=yes --branch-sim=yes --callgrind-out-file="$out.cg" \
      "$bin" render "$d/$m.bin" --size "${size}x${size}" --threads 1 >"$out.log" 2>&1
    segs=$(awk '/^segments/ {print $2}' "$out.log")
    fails=$(awk '/^walk failures/ {print $3}' "$out.log")
    # Inclusive cost of the walk (steps and their integrals): `walk`, or
    # since the walk is compiled once per instruction set, the
    # `walk_on::baseline` or `walk_on::avx2` it is inlined into.
    # A zero count shows as "." with no percentage, so take the numbers
    # in order from the fields that are counts or dots.
    line=$(callgrind_annotate --inclusive=yes --show=Ir,D1mr,DLmr,Bcm "$out.cg" 2>/dev/null \
      | grep -E '::walk \[|::walk_on::(baseline|avx2) \[' | head -1)
    read -r ir d1 ll bcm <<<"$(echo "$line" | tr -d ',' | awk '{n = 0; for (i = 1; i <= NF && n < 4; i++) { if ($i ~ /^[0-9]+$/) { printf "%s ", $i; n++ } else if ($i == ".") { printf "0 "; n++ } } }')"
    awk -v n="$segs" -v ir="$ir" -v d1="$d1" -v ll="$ll" -v b="$bcm" -v m="$m" -v t="$tag" -v f="$fails" \
      'BEGIN { printf "%-12s %-4s %12d %10.1f %10.3f %10.4f %10.3f %10s\n", m, t, n, ir/n, d1/n, ll/n, b/n, f }'
  done
done
