#!/usr/bin/env python3
"""tetcast vs VTK's Bunyk ray caster: frame time, peak RSS and image difference.

Usage (normally through run.sh, which sets up the venv):
    compare.py --bin target/release/tetcast --mesh MESH --field F --out DIR

MESH is `demo`, an alias (bluntfin, comb, post, spx, found in --data), or a
mesh file tetcast reads. Both renderers get the same .vtu (written by
`tetcast convert`), the same camera and the same transfer function (written
to DIR as camera.json and tf.json). See README.md for what is matched and
how.
"""

import argparse
import datetime
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

ALIASES = {
    "bluntfin": ("bluntfinxyz.bin", "density"),
    "comb": ("combxyz.bin", "density"),
    "post": ("postxyz.bin", "velocity_magnitude"),
    "spx": ("spx.vtk", "scalars"),
}


def parse_args():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bin", required=True, help="the tetcast binary")
    p.add_argument("--mesh", default="demo")
    p.add_argument("--field", default=None)
    p.add_argument("--data", default=None, help="folder of the real data sets")
    p.add_argument("--out", required=True)
    p.add_argument("--size", default="512x512")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--runs", type=int, default=8,
                   help="tetcast renders to time (half before VTK, half after)")
    p.add_argument("--vtk-frames", type=int, default=5)
    p.add_argument("--opacity-scale", type=float, default=None,
                   help="top extinction = this / bbox diagonal (default: "
                        "calibrated, see --target-opacity)")
    p.add_argument("--target-opacity", type=float, default=0.95,
                   help="scale the extinction so that the most opaque pixel "
                        "of a 256x256 trial render reaches this opacity")
    p.add_argument("--window", default="", help="VTK render window class to force")
    return p.parse_args()


# ---------------------------------------------------------------- processes

def run_rusage(cmd, env=None):
    """Run cmd, waiting with os.wait4 to get the child's own peak RSS."""
    t0 = time.perf_counter()
    r_out, w_out = os.pipe()
    r_err, w_err = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.dup2(w_out, 1)
        os.dup2(w_err, 2)
        os.close(r_out)
        os.close(r_err)
        try:
            os.execvpe(cmd[0], cmd, env if env is not None else os.environ)
        finally:
            os._exit(127)
    os.close(w_out)
    os.close(w_err)
    # Drain both pipes without deadlocking: read them in a thread each.
    import threading
    bufs = {r_out: [], r_err: []}

    def drain(fd):
        with os.fdopen(fd, "rb") as f:
            bufs[fd].append(f.read())
    ts = [threading.Thread(target=drain, args=(fd,)) for fd in (r_out, r_err)]
    for t in ts:
        t.start()
    _, status, ru = os.wait4(pid, 0)
    for t in ts:
        t.join()
    rc = os.waitstatus_to_exitcode(status)
    out = b"".join(bufs[r_out]).decode(errors="replace")
    err = b"".join(bufs[r_err]).decode(errors="replace")
    return out, err, rc, ru.ru_maxrss / 1024.0, time.perf_counter() - t0


def check(res, what):
    out, err, rc, _, _ = res
    if rc != 0:
        sys.stderr.write(out + err)
        raise SystemExit(f"{what} failed with exit code {rc}")
    return res


# ------------------------------------------------------------------- images

def read_png(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGB")).astype(np.int32)


def write_png(arr, path):
    from PIL import Image
    Image.fromarray(np.clip(arr, 0, 255).astype(np.uint8)).save(path)


def read_exr_rgba(path):
    import OpenEXR
    f = OpenEXR.File(path)
    ch = f.parts[0].channels
    if "RGBA" in ch:
        return np.asarray(ch["RGBA"].pixels, dtype=np.float64)
    return np.stack([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGBA"], -1)


def diff_stats(v, o, mask):
    """Stats of |v - o| in 8-bit levels over the pixels in mask."""
    d = np.abs(v - o)
    dm = d.max(-1)
    n = int(mask.sum())
    if n == 0:
        return {"pixels": 0}
    return {
        "pixels": n,
        "mean_abs_rgb": [round(float(x), 4) for x in d[mask].mean(0)],
        "mean_signed_rgb_vtk_minus_ours": [round(float(x), 4) for x in (v - o)[mask].mean(0)],
        "max": int(dm[mask].max()),
        "within_1": round(float((dm[mask] <= 1).mean()), 6),
        "within_2": round(float((dm[mask] <= 2).mean()), 6),
        "over_4": int((dm[mask] > 4).sum()),
    }


def emulate_vtk_display(corner_c, w, h):
    """VTK's displayed image, from tetcast's image of VTK's own ray positions.

    corner_c: (h+1, w+1, 3) premultiplied colour in [0, 1], top row first,
    rendered with pixel centres on VTK's ray grid (see corner_camera). VTK
    truncates each ray to 8 bits into a texture, then draws the texture over
    the viewport from texel centre 0 to texel centre N-1 with linear
    filtering: displayed pixel k samples texel (k + 1/2)(N - 1)/N.
    """
    # Our pixel (i, j) (j from the top) lies on VTK's ray (m, n) = (i, h - j),
    # n counted from the bottom; VTK uses rays m < w, n < h.
    rows = h - np.arange(h)
    tex = np.floor(np.clip(corner_c[rows][:, :w], 0.0, 1.0) * 255.0)
    ux = (np.arange(w) + 0.5) * (w - 1) / w
    uy = (np.arange(h) + 0.5) * (h - 1) / h
    x0 = np.floor(ux).astype(int)
    y0 = np.floor(uy).astype(int)
    fx = (ux - x0)[None, :, None]
    fy = (uy - y0)[:, None, None]
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    t00 = tex[y0][:, x0]
    t01 = tex[y0][:, x1]
    t10 = tex[y1][:, x0]
    t11 = tex[y1][:, x1]
    val = (t00 * (1 - fx) * (1 - fy) + t01 * fx * (1 - fy)
           + t10 * (1 - fx) * fy + t11 * fx * fy)
    return np.floor(val + 0.5).astype(np.int32)[::-1]  # top row first


# ------------------------------------------------------------------- scene

def auto_camera(bounds):
    """tetcast's `--camera auto`: a three-quarter view framing the box."""
    lo = np.array(bounds[0::2])
    hi = np.array(bounds[1::2])
    c = (lo + hi) / 2.0
    radius = max(np.linalg.norm(hi - lo) / 2.0, 1e-9)
    fov = 30.0
    dist = radius / math.sin(math.radians(fov) / 2.0) * 0.92
    d = np.array([1.0, 0.8, 0.6])
    d /= np.linalg.norm(d)
    return {"eye": (c + d * dist).tolist(), "target": c.tolist(), "up": [0.0, 0.0, 1.0],
            "projection": "perspective", "fov_y_deg": fov}


def make_tf(lo, hi, diag, scale):
    """tetcast's auto ramp over [lo, hi], with extinction scale/diag at the top."""
    if not hi > lo:
        lo, hi = lo - 0.5, lo + 0.5
    k = scale / max(diag, 1e-12)
    at = lambda f: lo + (hi - lo) * f
    return {"points": [
        [at(0.0), 0.20, 0.35, 1.00, 0.02 * k],
        [at(0.25), 0.15, 0.85, 1.00, 0.12 * k],
        [at(0.5), 0.40, 1.00, 0.35, 0.30 * k],
        [at(0.75), 1.00, 0.85, 0.15, 0.60 * k],
        [at(1.0), 1.00, 0.25, 0.10, 1.00 * k],
    ]}


def corner_camera(cam, w, h):
    """A camera and size whose pixel centres are VTK's (uncorrected) rays.

    VTK's ray (m, n) of a w x h view goes through NDC (2m/w - 1, 2n/h - 1).
    A (w+1) x (h+1) image with tan(fov/2) scaled by (h+1)/h has the same
    pixel pitch and its centres on exactly those points.
    """
    b = math.tan(math.radians(cam["fov_y_deg"]) / 2.0) * (h + 1) / h
    c = dict(cam)
    c["fov_y_deg"] = math.degrees(2.0 * math.atan(b))
    return c, w + 1, h + 1


# -------------------------------------------------------------------- main

def parse_ours(stdout):
    m = re.search(r"^time\s+([0-9.]+) ms", stdout, re.M)
    if not m:
        raise SystemExit("no `time` line in tetcast's output:\n" + stdout)
    rss = re.search(r"^peak RSS\s+([0-9.]+) MiB", stdout, re.M)
    return float(m.group(1)), (float(rss.group(1)) if rss else None)


def main():
    a = parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    os.makedirs(a.out, exist_ok=True)
    out = lambda name: os.path.join(a.out, name)
    py = sys.executable
    worker = os.path.join(HERE, "vtk_render.py")

    mesh, field = a.mesh, a.field
    if mesh in ALIASES:
        fname, deffield = ALIASES[mesh]
        mesh = os.path.join(a.data, fname)
        field = field or deffield
    label = a.mesh if a.mesh in ALIASES or a.mesh == "demo" else os.path.basename(a.mesh)

    # 1. The same tets for both: tetcast writes the .vtu.
    vtu = out("mesh.vtu")
    cmd = [a.bin, "convert", mesh, "--out", vtu] + (["--field", field] if field else [])
    print("+", " ".join(cmd), flush=True)
    check(run_rusage(cmd), "tetcast convert")

    desc_path = out("mesh.json")
    check(run_rusage([py, worker, "--vtu", vtu, "--describe", desc_path]), "describe")
    desc = json.load(open(desc_path))
    field = field or desc["scalars"]
    if desc["cell_types"] and desc["cell_types"] != [10]:
        print(f"warning: cell types {desc['cell_types']} (10 is VTK_TETRA)")
    b = desc["bounds"]
    diag = math.dist(b[0::2], b[1::2])

    # 2. Camera and transfer function, written out for both.
    cam = auto_camera(b)
    json.dump(cam, open(out("camera.json"), "w"), indent=2)
    if a.opacity_scale is not None:
        tf = make_tf(desc["p01"], desc["p99"], diag, a.opacity_scale)
    else:
        # Opacity depth scales exactly with the extinction: render once with
        # scale 1, find the largest -ln(1 - A), rescale to the target.
        tf = make_tf(desc["p01"], desc["p99"], diag, 1.0)
        json.dump(tf, open(out("tf.json"), "w"), indent=2)
        check(run_rusage([a.bin, "render", vtu, "--field", field, "--camera", out("camera.json"),
                          "--tf", out("tf.json"), "--size", "256x256", "--threads",
                          str(a.threads), "--exr", out("calibrate.exr")]), "calibration render")
        alpha = read_exr_rgba(out("calibrate.exr"))[..., 3]
        depth = -math.log(max(1.0 - float(alpha.max()), 1e-12))
        a.opacity_scale = -math.log(1.0 - a.target_opacity) / max(depth, 1e-12)
        tf = make_tf(desc["p01"], desc["p99"], diag, a.opacity_scale)
    json.dump(tf, open(out("tf.json"), "w"), indent=2)
    ccam, cw, ch = corner_camera(cam, w, h)
    json.dump(ccam, open(out("camera_vtk_rays.json"), "w"), indent=2)

    render = [a.bin, "render", vtu, "--field", field, "--camera", out("camera.json"),
              "--tf", out("tf.json"), "--size", f"{w}x{h}", "--threads", str(a.threads)]

    def ours_runs(n, first=False):
        times, rss = [], []
        for i in range(n):
            extra = ["--png", out("ours.png"), "--exr", out("ours.exr")] if first and i == 0 else []
            res = check(run_rusage(render + extra), "tetcast render")
            t, r = parse_ours(res[0])
            times.append(t)
            rss.append(res[3])
            if first and i == 0:
                open(out("ours_render.txt"), "w").write(res[0])
        return times, rss

    load_before = os.getloadavg()
    print("+", " ".join(render), flush=True)
    t_before, rss_ours = ours_runs(max(1, a.runs // 2), first=True)
    # Ours at VTK's own ray positions, for the display-emulating comparison.
    check(run_rusage([a.bin, "render", vtu, "--field", field, "--camera",
                      out("camera_vtk_rays.json"), "--tf", out("tf.json"),
                      "--size", f"{cw}x{ch}", "--threads", str(a.threads),
                      "--exr", out("ours_vtk_rays.exr")]), "tetcast render (VTK rays)")

    # 3. VTK, in a process of its own.
    vcmd = [py, worker, "--vtu", vtu, "--camera", out("camera.json"), "--tf", out("tf.json"),
            "--size", f"{w}x{h}", "--threads", str(a.threads), "--frames", str(a.vtk_frames),
            "--modes", "exact,half,none", "--timing-mode", "exact", "--out", a.out]
    if a.window:
        vcmd += ["--window", a.window]
    print("+", " ".join(vcmd), flush=True)
    vres = check(run_rusage(vcmd), "VTK render")
    vrep = json.load(open(out("vtk_report.json")))
    vrep["peak_rss_mib_child"] = vres[3]
    vrep["process_wall_s"] = vres[4]

    t_after, rss2 = ours_runs(a.runs - max(1, a.runs // 2))
    rss_ours += rss2
    load_after = os.getloadavg()
    ours_times = t_before + t_after
    ours_med = statistics.median(ours_times) / 1e3
    vtk_mean = vrep["timing"]["mean_wall_s_frames_2_on"]
    vtk_min = vrep["timing"]["min_wall_s_frames_2_on"]
    ours_rss_printed = parse_ours(open(out("ours_render.txt")).read())[1]

    # 4. Images.
    ours = read_png(out("ours.png"))
    raw = read_exr_rgba(out("ours.exr"))
    ours_trunc = np.floor(np.clip(raw[..., :3], 0, 1) * 255.0).astype(np.int32)
    corner = read_exr_rgba(out("ours_vtk_rays.exr"))
    emu = emulate_vtk_display(corner[..., :3], w, h)
    write_png(emu, out("ours_as_vtk_displays.png"))
    vimg = {m: read_png(out(f"vtk_linear_{m}.png")) for m in ("exact", "half", "none")}
    vpart = read_png(out("vtk_partial_exact.png"))

    def masks(v, o):
        cov = (v.max(-1) > 0) | (o.max(-1) > 0) | (raw[..., 3] > 0)
        return {"covered": cov, "all": np.ones(cov.shape, bool)}

    comps = {}

    def comp(name, v, o, note):
        ms = masks(v, o)
        comps[name] = {"note": note, **{k: diff_stats(v, o, m) for k, m in ms.items()}}

    comp("linear_exact_vs_ours", vimg["exact"], ours,
         "HEADLINE. VTK linear integrator, camera corrected so each displayed pixel samples our pixel centre; ours as written (rounded)")
    comp("linear_exact_vs_ours_truncated", vimg["exact"], ours_trunc,
         "as above, ours truncated to 8 bits like VTK (floor of the raw EXR colour)")
    comp("linear_half_vs_ours", vimg["half"], ours,
         "VTK linear, only the half-pixel window-centre shift (display drift +-1/2 px)")
    comp("linear_none_vs_ours", vimg["none"], ours,
         "VTK linear, camera as given (rays on pixel corners): conventions NOT matched")
    comp("linear_none_vs_ours_emulated", vimg["none"], emu,
         "VTK linear, camera as given, vs ours rendered at VTK's own ray positions, truncated, "
         "and resampled like VTK's texture display")
    comp("partial_exact_vs_ours", vpart, ours,
         "VTK default integrator (partial pre-integration, the timed frames) vs ours")

    d = np.abs(vimg["exact"] - ours)
    write_png(d * 16, out("diff.png"))
    write_png(np.abs(vimg["none"] - emu) * 16, out("diff_emulated.png"))
    write_png(np.abs(vpart - ours) * 16, out("diff_partial.png"))

    hdr = comps["linear_exact_vs_ours"]["covered"]
    results = {
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "machine": {"nproc": os.cpu_count(), "cpu": cpu_model(), "platform": platform.platform(),
                    "loadavg_before": load_before, "loadavg_after": load_after,
                    "note": "2 vCPU, shared, noisy"},
        "mesh": label, "mesh_path": mesh, "field": field, "size": [w, h],
        "cells": desc["cells"], "points": desc["points"], "threads": a.threads,
        "camera": cam, "tf": tf, "opacity_scale": a.opacity_scale,
        "target_opacity": a.target_opacity,
        "vtk_opacity_unit_distance": vrep["opacity_unit_distance"],
        "timing": {
            "ours_ms_runs": ours_times,
            "ours_median_s": ours_med,
            "ours_median_s_before_vtk": statistics.median(t_before) / 1e3,
            "ours_median_s_after_vtk": statistics.median(t_after) / 1e3 if t_after else None,
            "vtk_s_frames": vrep["timing"]["wall_s"],
            "vtk_mean_s_frames_2_on": vtk_mean,
            "vtk_min_s_frames_2_on": vtk_min,
            "vtk_mapper_time_to_draw_s": vrep["timing"]["mapper_time_to_draw_s"],
            "ratio_vtk_mean_over_ours_median": vtk_mean / ours_med,
            "ratio_vtk_min_over_ours_median": vtk_min / ours_med,
            "vtk_linear_integrator_wall_s": {m: vrep["linear"][m]["wall_s"] for m in vrep["linear"]},
        },
        "peak_rss_mib": {
            "ours_max_over_renders_wait4": max(rss_ours),
            "ours_printed": ours_rss_printed,
            "vtk_process_wait4": vrep["peak_rss_mib_child"],
            "vtk_process_self": vrep["peak_rss_mib_self"],
        },
        "ours_pixels_opacity_over_0_99": int((raw[..., 3] > 0.99).sum()),
        "vtk": {k: vrep[k] for k in ("vtk_version", "render_window_class", "mapper_threads",
                                     "import_s", "load_s")},
        "comparisons": comps,
    }
    json.dump(results, open(out("results.json"), "w"), indent=2)

    lines = [
        f"tetcast vs VTK {vrep['vtk_version']} Bunyk ({vrep['render_window_class']}), "
        f"{label} / {field}, {w}x{h}, {a.threads} threads, {results['date']}",
        f"machine: {results['machine']['cpu']}, {os.cpu_count()} vCPU (shared, noisy); "
        f"load avg {load_before[0]:.2f} -> {load_after[0]:.2f}",
        "",
        f"VTK frame   mean {vtk_mean*1e3:8.1f} ms  min {vtk_min*1e3:8.1f} ms   "
        f"(frames 2..{len(vrep['timing']['wall_s'])}, partial pre-integration; all: "
        + ", ".join(f"{x*1e3:.0f}" for x in vrep["timing"]["wall_s"]) + " ms)",
        f"ours frame  median {ours_med*1e3:6.1f} ms   (of {len(ours_times)}: "
        + ", ".join(f"{x:.0f}" for x in ours_times) + " ms)",
        f"ratio       VTK mean / ours median = {vtk_mean/ours_med:.2f}x   "
        f"(VTK min / ours median = {vtk_min/ours_med:.2f}x)",
        f"peak RSS    ours {max(rss_ours):.1f} MiB, VTK process {vrep['peak_rss_mib_child']:.1f} MiB "
        "(Python + VTK)",
        "",
        f"image difference, 8-bit levels, pixels where either image is non-background "
        f"({hdr['pixels']} px; our opacity > 0.99 on {results['ours_pixels_opacity_over_0_99']}):",
    ]
    for name, c in comps.items():
        s = c["covered"]
        lines.append(f"  {name:32s} mean |d| rgb {s['mean_abs_rgb']}  max {s['max']:3d}  "
                     f"<=1: {100*s['within_1']:.2f}%  <=2: {100*s['within_2']:.2f}%  "
                     f">4: {s['over_4']}")
    s = comps["linear_exact_vs_ours"]["all"]
    lines.append(f"  (headline over all {s['pixels']} px: <=1: {100*s['within_1']:.3f}%, "
                 f"<=2: {100*s['within_2']:.3f}%)")
    txt = "\n".join(lines) + "\n"
    open(out("results.txt"), "w").write(txt)
    print(txt)


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


if __name__ == "__main__":
    main()
