#!/usr/bin/env bash
# tetcast vs VTK's vtkUnstructuredGridVolumeRayCastMapper (Bunyk), same run.
#
#   benches/vtk/run.sh [MESH] [FIELD]
#
# MESH: demo, bluntfin, comb, post, spx (found in $TETCAST_DATA, default
# ../shared/data beside the repository) or a mesh file. Default: bluntfin
# (field density) when the data folder exists, else demo.
# Environment: TETCAST_DATA, TETCAST_BIN (skip the cargo build and use this
# binary), SIZE (512x512), THREADS (2), RUNS (8 tetcast renders), VTK_FRAMES
# (5), VTK_WINDOW (force a VTK render window class, e.g. vtkOSOpenGLRenderWindow),
# OUT (benches/vtk/out/<mesh>), PYTHON (python3 used to make the venv).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
data="${TETCAST_DATA:-$root/../shared/data}"

if [[ $# -ge 1 ]]; then
  mesh="$1"
elif [[ -f "$data/bluntfinxyz.bin" ]]; then
  mesh=bluntfin
else
  mesh=demo
fi
field="${2:-}"

# The venv, made once: VTK's PyPI wheel, numpy, Pillow, OpenEXR.
venv="$here/.venv"
if [[ ! -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c 'import vtk, numpy, PIL, OpenEXR' 2>/dev/null; then
  echo "+ creating $venv" >&2
  "${PYTHON:-python3}" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  "$venv/bin/python" -m pip install --quiet vtk numpy pillow openexr
fi

if [[ -n "${TETCAST_BIN:-}" ]]; then
  bin="$TETCAST_BIN"
else
  echo "+ cargo build --release -p tetcast" >&2
  (cd "$root" && cargo build --release -p tetcast)
  bin="$root/target/release/tetcast"
fi

name="$(basename "$mesh")"; name="${name%%.*}"
out="${OUT:-$here/out/$name}"
mkdir -p "$out"

args=(--bin "$bin" --mesh "$mesh" --data "$data" --out "$out"
      --size "${SIZE:-512x512}" --threads "${THREADS:-2}"
      --runs "${RUNS:-8}" --vtk-frames "${VTK_FRAMES:-5}")
[[ -n "$field" ]] && args+=(--field "$field")
[[ -n "${VTK_WINDOW:-}" ]] && args+=(--window "$VTK_WINDOW")

exec "$venv/bin/python" "$here/compare.py" "${args[@]}"
