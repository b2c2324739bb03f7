#!/usr/bin/env bash
# Run the exact-frame bench of a previous commit and of this tree in one go,
# alternating, so their ratio is measured on the same machine in the same
# run. The previous commit is built in a temporary git worktree.
#
# usage: benches/render_compare.sh [BASE] [FILTER]
#   BASE    the commit to compare against (default: bbe0c73, main before
#           issue 12)
#   FILTER  criterion filter (default: '512/t'); the ids SIZE/tTHREADS/eager
#           exist in both benches
# Needs TETCAST_DATA for the real data sets. This script times: run it on a
# quiet machine only.
set -euo pipefail
base=${1:-bbe0c73}
filter=${2:-512/t}
root=$(git rev-parse --show-toplevel)
tmp=$(mktemp -d)
wt="$tmp/base"
git -C "$root" worktree add --detach "$wt" "$base" >/dev/null
trap 'git -C "$root" worktree remove --force "$wt"; rm -rf "$tmp"' EXIT
# The base builds into its own target folder; both are release builds.
(cd "$wt" && cargo bench -p tetcast-benches --bench render --no-run)
(cd "$root" && cargo bench -p tetcast-benches --bench render --no-run)
for round in 1 2; do
  echo "== round $round: $base"
  (cd "$wt" && cargo bench -p tetcast-benches --bench render -- "$filter")
  echo "== round $round: this tree"
  (cd "$root" && cargo bench -p tetcast-benches --bench render -- "$filter")
done
