# %% [markdown]
# # The Blunt Fin from Python
#
# A notebook-style walk (cells marked `# %%`, as Jupyter, VS Code and
# jupytext read them; `python bluntfin.py` runs it whole): load the Blunt
# Fin, render it exactly, plot it with matplotlib when that is installed,
# then replay a camera path under the frame scheduler and plot its frame
# times. Set `TETCAST_DATA` to the folder holding `bluntfinxyz.bin` and
# `bluntfinq.bin` (without it, the embedded demo scene is used). Images and
# plots are written to `OUT` (default: `bluntfin-out` here).

# %%
import os
import pathlib

import numpy as np

import tetcast

data = os.environ.get("TETCAST_DATA")
source = pathlib.Path(data) / "bluntfinxyz.bin" if data else "demo"
out = pathlib.Path(os.environ.get("OUT", "bluntfin-out"))
out.mkdir(exist_ok=True)

mesh = tetcast.read(source)  # PLOT3D: the Q file is found beside the XYZ file
info = mesh.info()
print(mesh)
print(f"{info['vertices']:,} vertices, {info['tetrahedra']:,} tetrahedra, {info['faces']:,} faces")
print("fields:", ", ".join(f["name"] + ("*" if f["active"] else "") for f in info["fields"]))

# %% [markdown]
# ## One exact frame
# The float image is the raw premultiplied colour and opacity (C, A), as
# `tetcast render --exr` writes it; `render_png` gives the 8-bit image over
# the background.

# %%
scalars = mesh.scalars
lo, hi = float(np.percentile(scalars, 5)), float(np.percentile(scalars, 95))
diag = info["diagonal"]
tf = {
    "points": [
        [lo, 0.2, 0.3, 0.9, 0.0],
        [(lo + hi) / 2, 0.9, 0.9, 0.3, 2.0 / diag],
        [hi, 1.0, 0.3, 0.1, 8.0 / diag],
    ]
}
image = mesh.render(tf=tf, size=(384, 288))
rgb = mesh.render_png(tf=tf, size=(384, 288))
print("image", image.shape, image.dtype, "max opacity", image[..., 3].max())

# %% [markdown]
# ## Approximations
# One ray per 4 x 4 block, rebuilt bilinearly, against the exact frame.

# %%
coarse = mesh.render(tf=tf, size=(384, 288), block=4, reconstruct="bilinear")
print("block 4: mean absolute error", float(np.abs(coarse - image).mean()))

# %% [markdown]
# ## A camera path replayed at 30 Hz
# The scheduler picks the block size (and, with `levels=True`, the level of
# detail) per frame to hold the rate; the report is the dict of
# `tetcast replay --report`. Frame times are measured on the wall clock.

# %%
path = tetcast.camera_path("stop-and-go", mesh, (256, 192), seconds=3)
report = tetcast.replay(mesh, path, hz=30, tf=tf, levels=False)
s = report["summary"]
print(f"{s['frames']} frames, miss rate {100 * s['miss_rate']:.1f}%")
t = np.array([f["t"] for f in report["frames"]])
ms = np.array([f["actual_ms"] for f in report["frames"]])
block = np.array([f["block"] for f in report["frames"]])

# %% [markdown]
# ## Plots (with matplotlib, when it is installed)

# %%
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None
    print("matplotlib is not installed: no plots")

if plt is not None:
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].imshow(rgb)
    ax[0].set_title(f"{pathlib.Path(mesh.name).name}: exact")
    ax[0].axis("off")
    ax[1].plot(t, ms, ".-", label="frame time")
    ax[1].axhline(1000 / report["hz"], color="k", ls="--", label="budget")
    ax[1].set_xlabel("path time (s)")
    ax[1].set_ylabel("ms")
    ax2 = ax[1].twinx()
    ax2.step(t, block, where="mid", color="tab:orange", alpha=0.6)
    ax2.set_ylabel("block size", color="tab:orange")
    ax[1].legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "bluntfin.png", dpi=100)
    print("wrote", out / "bluntfin.png")
