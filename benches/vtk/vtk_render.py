#!/usr/bin/env python3
"""Render a .vtu with VTK's vtkUnstructuredGridVolumeRayCastMapper (Bunyk).

Run by compare.py in a process of its own, so that its peak RSS is VTK's
alone. Reads the camera and transfer function in tetcast's JSON formats,
renders offscreen, times the frames, and writes 8-bit PNGs (top row first)
plus a JSON report.

Conventions matched to tetcast's image model (see README.md):
  * opacity: VTK integrates tau = opacity / unit_distance, so it is given the
    opacity tau * d with unit distance d;
  * ray positions: see `camera_window` below;
  * integrator: the default (partial pre-integration) for timing, the
    vtkUnstructuredGridLinearRayIntegrator for the reference image.
"""

import argparse
import json
import math
import os
import resource
import sys
import time

import numpy as np


def parse_args():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--vtu", required=True)
    p.add_argument("--camera")
    p.add_argument("--tf")
    p.add_argument("--describe", metavar="JSON",
                   help="only write the mesh's bounds and field statistics")
    p.add_argument("--size", default="512x512")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--frames", type=int, default=5,
                   help="timed frames with the default integrator: the first "
                        "is a warm-up, the rest are averaged")
    p.add_argument("--modes", default="exact,half,none",
                   help="camera alignments to render with the linear "
                        "integrator (comma separated): exact, half, none")
    p.add_argument("--timing-mode", default="exact")
    p.add_argument("--out", default=".", help="output folder")
    p.add_argument("--window", default="",
                   help="render window class to force (e.g. "
                        "vtkEGLRenderWindow, vtkOSOpenGLRenderWindow); "
                        "default: whatever SetOffScreenRendering(1) picks")
    return p.parse_args()


def camera_window(mode, w, h):
    """VTK camera adjustments (view-angle scale, window centre, pixel aspect).

    In VTK's Bunyk ray caster, ray (m, n) of a W x H viewport is cast through
    normalised device coordinate (2m/W - 1, 2n/H - 1): a pixel corner, half a
    pixel off our centres (2(m + 1/2)/W - 1). The rays go into an 8-bit
    texture that vtkOpenGLRayCastImageDisplayHelper draws over the whole
    viewport with texture coordinates from texel centre 0 to texel centre
    W-1 and linear filtering, so displayed pixel k samples texel
    (k + 1/2)(W - 1)/W: it is a blend of two neighbouring rays, and without a
    correction it sits up to one pixel off our pixel k.

      none   VTK's camera as given.
      half   the spec's half-pixel shift: window centre (1/W, 1/H), so ray m
             goes through our pixel centre m; displayed pixels are then
             +-1/2 pixel off ours (0 in the middle, 1/2 at the edges).
      exact  window centre (1/W, 1/H) and the view scaled by W/(W-1) (and
             H/(H-1)) so ray m sits at our NDC 2m/(W-1) - 1; displayed pixel
             k's sample point is then exactly our pixel centre k (it is still
             a linear blend of the two rays around it).
    Returns (tan scale x, tan scale y, window centre x, window centre y).
    """
    if mode == "none":
        return 1.0, 1.0, 0.0, 0.0
    if mode == "half":
        return 1.0, 1.0, 1.0 / w, 1.0 / h
    if mode == "exact":
        return w / (w - 1.0), h / (h - 1.0), 1.0 / w, 1.0 / h
    raise SystemExit(f"unknown camera mode {mode}")


def main():
    a = parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    os.makedirs(a.out, exist_ok=True)

    if a.window:
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = a.window

    t0 = time.perf_counter()
    import vtk
    from vtk.util import numpy_support
    t_import = time.perf_counter() - t0

    # Threads: the mapper takes its thread count from a vtkMultiThreader made
    # in its constructor, so set the globals first, then the mapper's own.
    vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(a.threads)
    vtk.vtkMultiThreader.SetGlobalDefaultNumberOfThreads(a.threads)

    t0 = time.perf_counter()
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(a.vtu)
    reader.Update()
    grid = reader.GetOutput()
    t_load = time.perf_counter() - t0
    types = set()
    ct = grid.GetCellTypes() if hasattr(grid, "GetCellTypes") else None
    if ct is not None and hasattr(ct, "GetNumberOfTuples"):
        types = set(np.unique(numpy_support.vtk_to_numpy(ct)).tolist())
    scalars = grid.GetPointData().GetScalars()

    if a.describe:
        # Bounds and field statistics, for the driver to build the camera and
        # transfer function from.
        vals = numpy_support.vtk_to_numpy(scalars).astype(np.float64)
        vals = vals[np.isfinite(vals)]
        desc = {
            "bounds": list(grid.GetBounds()),
            "points": grid.GetNumberOfPoints(),
            "cells": grid.GetNumberOfCells(),
            "cell_types": sorted(types),
            "scalars": scalars.GetName(),
            "range": [float(vals.min()), float(vals.max())],
            "p01": float(np.percentile(vals, 1)),
            "p99": float(np.percentile(vals, 99)),
        }
        json.dump(desc, open(a.describe, "w"), indent=2)
        return

    cam_js = json.load(open(a.camera))
    tf_js = json.load(open(a.tf))
    if cam_js.get("projection", "perspective") != "perspective":
        raise SystemExit("only perspective cameras are wired up here")

    # Transfer function. Colour: RGB points; opacity: tau * d with unit
    # distance d. d = 1 unless some tau exceeds 1 (keep VTK's opacity in
    # [0, 1] for its partial pre-integration tables).
    pts = tf_js["points"]
    if "opacity_unit_distance" in tf_js:
        d0 = float(tf_js["opacity_unit_distance"])
        pts = [[p[0], p[1], p[2], p[3], -math.log(1.0 - p[4]) / d0] for p in pts]
    max_tau = max(p[4] for p in pts)
    unit = 1.0 if max_tau <= 1.0 else 1.0 / max_tau
    ctf = vtk.vtkColorTransferFunction()
    ctf.SetColorSpaceToRGB()
    otf = vtk.vtkPiecewiseFunction()
    for p in pts:
        ctf.AddRGBPoint(p[0], p[1], p[2], p[3])
        otf.AddPoint(p[0], p[4] * unit)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    prop.SetScalarOpacityUnitDistance(unit)
    prop.ShadeOff()
    prop.SetInterpolationTypeToLinear()

    mapper = vtk.vtkUnstructuredGridVolumeRayCastMapper()
    mapper.SetInputData(grid)
    mapper.SetRayCastFunction(vtk.vtkUnstructuredGridBunykRayCastFunction())
    mapper.SetImageSampleDistance(1.0)
    mapper.SetAutoAdjustSampleDistances(0)
    mapper.SetNumberOfThreads(a.threads)

    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    ren = vtk.vtkRenderer()
    ren.SetBackground(0.0, 0.0, 0.0)
    ren.AddVolume(volume)
    rw = vtk.vtkRenderWindow()
    rw.SetOffScreenRendering(1)
    rw.SetMultiSamples(0)
    rw.AddRenderer(ren)
    rw.SetSize(w, h)

    cam = ren.GetActiveCamera()

    def set_camera(mode):
        sx, sy, cx, cy = camera_window(mode, w, h)
        b = math.tan(math.radians(cam_js["fov_y_deg"]) / 2.0)
        cam.SetPosition(*cam_js["eye"])
        cam.SetFocalPoint(*cam_js["target"])
        cam.SetViewUp(*cam_js["up"])
        cam.SetViewAngle(math.degrees(2.0 * math.atan(b * sy)))
        cam.SetWindowCenter(cx, cy)
        # Horizontal scale differs from vertical only for non-square images;
        # the camera's aspect is (W/H) * pixel aspect.
        ren.SetPixelAspect(sx / sy, 1.0)
        ren.ResetCameraClippingRange()

    def grab():
        w2i = vtk.vtkWindowToImageFilter()
        w2i.SetInput(rw)
        w2i.SetInputBufferTypeToRGB()
        w2i.ReadFrontBufferOff()
        w2i.Update()
        img = w2i.GetOutput()
        dims = img.GetDimensions()
        arr = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars())
        arr = arr.reshape(dims[1], dims[0], -1)[::-1]  # top row first
        return np.ascontiguousarray(arr[:, :, :3])

    def save_png(arr, path):
        from PIL import Image
        Image.fromarray(arr).save(path)

    report = {
        "vtk_version": vtk.vtkVersion.GetVTKVersion(),
        "render_window_class": rw.GetClassName(),
        "threads": a.threads,
        "mapper_threads": mapper.GetNumberOfThreads(),
        "size": [w, h],
        "cells": grid.GetNumberOfCells(),
        "points": grid.GetNumberOfPoints(),
        "cell_types": sorted(types),
        "scalars": scalars.GetName() if scalars is not None else None,
        "scalar_range": list(scalars.GetRange()) if scalars is not None else None,
        "opacity_unit_distance": unit,
        "import_s": t_import,
        "load_s": t_load,
        "ray_termination_opacity": 0.99,
    }

    # ---- Timing: default integrator (partial pre-integration). -----------
    # Render() re-renders the volume every call (the mapper keeps no image
    # cache: each call transforms the points, rasterises the boundary faces
    # and casts every ray again). To make that certain, each frame also
    # marks the volume and the mapper modified, which changes nothing they
    # compute. We record wall time around Render() and the mapper's own
    # GetTimeToDraw() (the same work minus the final GL swap).
    set_camera(a.timing_mode)
    wall, draw = [], []
    for f in range(a.frames):
        volume.Modified()
        mapper.Modified()
        t0 = time.perf_counter()
        rw.Render()
        wall.append(time.perf_counter() - t0)
        draw.append(mapper.GetTimeToDraw())
    integ = mapper.GetRayIntegrator()
    report["timing"] = {
        "integrator": "default (" + (integ.GetClassName() if integ else
                                     "automatic: vtkUnstructuredGridPartialPreIntegration") + ")",
        "camera_mode": a.timing_mode,
        "wall_s": wall,
        "mapper_time_to_draw_s": draw,
        "mean_wall_s_frames_2_on": float(np.mean(wall[1:])) if len(wall) > 1 else wall[0],
        "min_wall_s_frames_2_on": float(np.min(wall[1:])) if len(wall) > 1 else wall[0],
        "mean_draw_s_frames_2_on": float(np.mean(draw[1:])) if len(draw) > 1 else draw[0],
        "image_sample_distance": mapper.GetImageSampleDistance(),
        "image_in_use_size": list(mapper.GetImageInUseSize()),
        "image_viewport_size": list(mapper.GetImageViewportSize()),
    }
    partial = grab()
    save_png(partial, os.path.join(a.out, f"vtk_partial_{a.timing_mode}.png"))

    # ---- Reference images: linear integrator. ------------------------------
    mapper.SetRayIntegrator(vtk.vtkUnstructuredGridLinearRayIntegrator())
    report["linear"] = {}
    for mode in [m for m in a.modes.split(",") if m]:
        set_camera(mode)
        volume.Modified()
        mapper.Modified()
        t0 = time.perf_counter()
        rw.Render()
        t = time.perf_counter() - t0
        img = grab()
        save_png(img, os.path.join(a.out, f"vtk_linear_{mode}.png"))
        report["linear"][mode] = {"wall_s": t, "window_center": list(cam.GetWindowCenter()),
                                  "view_angle_deg": cam.GetViewAngle()}

    report["peak_rss_mib_self"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    json.dump(report, open(os.path.join(a.out, "vtk_report.json"), "w"), indent=2)


if __name__ == "__main__":
    main()
