#!/usr/bin/env python3
"""docs/python.md's worked example: a cloud from a numpy noise field, rendered, and the speed/accuracy
trade of `nebel bench` plotted with matplotlib.
    PYTHONPATH=build/python python3 tools/python_example.py [OUT_DIR]   (default docs/images)"""
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import nebel

out = sys.argv[1] if len(sys.argv) > 1 else "docs/images"

# 1. A cloud from a noise field: a few octaves of smoothed random noise, shaped by a flattened
# ellipsoid, density[z, y, x] (numpy's C order, nebel's default axes="zyx").
rng = np.random.default_rng(7)
n = 48
z, y, x = np.mgrid[0:n, 0:n // 2, 0:n].astype(np.float64) / n
noise = np.zeros_like(x)
for octave in range(4):
    k = 4 * 2 ** octave
    coarse = rng.random((k // 2 + 2, k // 4 + 2, k + 2))
    # trilinear upsampling of the coarse lattice to the grid
    zi, yi, xi = z * (k // 2), y * 2 * (k // 4), x * k
    z0, y0, x0 = zi.astype(int), yi.astype(int), xi.astype(int)
    fz, fy, fx = zi - z0, yi - y0, xi - x0
    c = lambda dz, dy, dx: coarse[z0 + dz, y0 + dy, x0 + dx]
    up = ((c(0, 0, 0) * (1 - fx) + c(0, 0, 1) * fx) * (1 - fy) + (c(0, 1, 0) * (1 - fx) + c(0, 1, 1) * fx) * fy) * (1 - fz) \
       + ((c(1, 0, 0) * (1 - fx) + c(1, 0, 1) * fx) * (1 - fy) + (c(1, 1, 0) * (1 - fx) + c(1, 1, 1) * fx) * fy) * fz
    noise += up / 2 ** octave
shape = 1 - (((x - 0.5) / 0.42) ** 2 + ((y - 0.22) / 0.25) ** 2 + ((z - 0.5) / 0.42) ** 2)
density = np.clip(2.0 * shape + 2.5 * (noise / 1.875 - 0.5), 0, None).astype(np.float32)

# 2. A scene around it: voxels of 20 m (a 960 m cloud), lit by the sun, seen from below its side.
scene = nebel.Scene.from_dict({
    "image": {"width": 256, "height": 192, "exposure_ev": -0.5},
    "camera": {"position": [1800, 300, 1900], "look_at": [480, 300, 480], "fov_y_deg": 40, "far": 20000},
    "sky": {"zenith": [0.18, 0.35, 0.75], "horizon": [0.7, 0.78, 0.9]},
    "sun": {"direction": [0.5, 0.7, 0.2], "irradiance": 8.0},
    "ambient": [0.2, 0.24, 0.32],
})
scene.add_volume(nebel.Volume.from_numpy(density, voxel_size=20.0), optics="cloud", extinction=0.02)

renderer = nebel.Renderer(scene)          # uploads and tables once
image = renderer.render()                 # float32 H x W x 4, linear radiance (the first frame
image = renderer.render()                 # also runs the cloud's radiance pass: time the second)
print("rendered %dx%d in %.1f ms a frame on %s" % (image.shape[1], image.shape[0], renderer.stats["frame_ms"],
                                                   renderer.stats["device"]))
reference = nebel.reference(scene)        # the CPU oracle, double precision
print("max |render - reference| = %.2g" % np.abs(image[..., :3] - reference[..., :3]).max())

# 3. The speed/accuracy trade: every quality setting nebel bench sweeps, its frame time against its
# error against the reference.
rows = nebel.bench(scene, frames=2)
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
a.imshow(np.clip(image[..., :3] * 2 ** -0.5, 0, 1) ** (1 / 2.2))
a.set_title("a numpy noise cloud (linear, gamma 2.2 for display)")
a.axis("off")
for r in rows:
    b.scatter(r["frame_ms"], max(r["max_err"], 1e-7), color="C0" if r["setting"] != "default" else "C3")
    b.annotate(r["setting"], (r["frame_ms"], max(r["max_err"], 1e-7)), fontsize=6, xytext=(3, 2),
               textcoords="offset points")
b.axhline(2 / 255, color="grey", ls="--", lw=0.8, label="2/255: the default quality's budget")
b.legend(fontsize=7, loc="upper right")
b.set_xscale("log")
b.set_yscale("log")
b.set_xlabel("ms a frame (lavapipe)")
b.set_ylabel("max abs error against nebel.reference")
b.set_title("nebel.bench: one knob at a time (red: the defaults)")
fig.tight_layout()
path = os.path.join(out, "python_example.png")
fig.savefig(path, dpi=110)
print("wrote", path, "with", len(rows), "settings")
