"""Tabulate the replay reports of benches/replay/run.sh as Markdown.

    table.py OUT [SECONDS] [ERRORS]
"""
import glob
import json
import os
import platform
import sys

out = sys.argv[1]
secs = float(sys.argv[2]) if len(sys.argv) > 2 else 2.0
errors = sys.argv[3] if len(sys.argv) > 3 else "calibrated"
rows = []
for f in sorted(glob.glob(os.path.join(out, "*-*-*.json"))):
    r = json.load(open(f))
    s = r["summary"]
    top = sorted(s["configs"].items(), key=lambda kv: -kv[1])[:3]
    w, h = r["size"]
    rows.append((
        os.path.basename(r["mesh"]).replace("xyz.bin", ""),
        (w, h),
        r["controller"],
        len(r["cells"]),
        s["frames"],
        100 * s["miss_rate"],
        s["longest_miss_run"],
        s["p50_ms"],
        s["p95_ms"],
        100 * (s.get("real_mae_mean") or 0),
        s.get("real_psnr_mean"),
        ", ".join(f"{k} {100*v:.0f}%" for k, v in top),
    ))
order = {"tetcast": 0, "tetcast-fit": 1, "vtk-rule": 2, "fixed:5": 3, "fixed:4,9": 4}
rows.sort(key=lambda r: (r[0], r[1][0] * r[1][1], order.get(r[2], 9)))
frames = int(secs * 30 + 1e-9) + 1
model = (
    "the error table `tetcast tradeoff` measured at the same size (2 views)"
    if errors == "tradeoff"
    else "the calibrated error model (measured on first use at 128 pixels on the longer side, 3 views, scaled to the size)"
)
print("# Replay benchmark (`benches/replay/run.sh`)")
print()
print(f"Orbit of {secs:g} s at 30 Hz (budget 33.3 ms), 45°/s, {frames} frames; machine: {os.cpu_count()} vCPUs, {platform.machine()}, shared and noisy;")
print("all rows from one run of the script, controllers one after another.")
print("`tetcast` (cut block frames, expected-error rule), `tetcast-fit` (no cuts, fitting rule) and `fixed:4,9`")
print("(level 4 = 90 % simplified, 9 x 9 blocks: the paper's fastest setting) replay all levels of detail;")
print(f"the tetcast controllers choose by {model}.")
print("`vtk-rule` and `fixed:5` use level 0 only (`--no-levels`). Error: mean absolute RGB difference of the frame shown")
print("against the exact frame of the same camera (`--check-exact`), mean of frames; PSNR mean over")
print("frames that differ.")
print()
print("| data | size | controller | levels | frames | misses | longest run | p50 ms | p95 ms | mean abs RGB error | PSNR dB | most used |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    psnr = "-" if r[10] is None else f"{r[10]:.1f}"
    w, h = r[1]
    size = f"{w}²" if w == h else f"{w}x{h}"
    print(f"| {r[0]} | {size} | {r[2]} | {r[3]} | {r[4]} | {r[5]:.1f}% | {r[6]} | {r[7]:.1f} | {r[8]:.1f} | {r[9]:.3f}% | {psnr} | {r[11]} |")
