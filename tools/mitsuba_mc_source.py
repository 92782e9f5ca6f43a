#!/usr/bin/env python3
"""What a per-vertex multiple-scattering solve would give (issue 17 item 4): an experiment beside
tools/mitsuba_compare.py, whose clouds, views, renderer model and cached Mitsuba references it reuses.

At every lattice vertex of the cloud (with density within one voxel), a Monte Carlo estimate of the
in-scattered radiance of the multiply scattered light: paths from the vertex (delta tracking in the
trilinear field, the phase sampled at every collision, next-event estimation of the sun at every
collision with the sun transmittance interpolated from the vertices', albedo 0.99, no sky: the sun views
only). The single scattering stays what the renderer has: E p(mu) T per vertex, the phase per pixel.
The multiply scattered part is stored per vertex three ways and rendered with the renderer's model:
  iso   its mean over outgoing directions (one value a vertex, as g is today);
  sh    the spherical-harmonic coefficients (l <= 3) of the incoming radiance, convolved with the HG phase
        per pixel (J(view) = sum_l g^l sum_m L_lm Y_lm(view));
  view  J for the view's central direction itself (the first direction drawn from the phase lobe around
        it): what one recomputation per camera position would give.
Printed: the mean luminance error and the mean / median per-pixel relative error against Mitsuba.

Usage: /tmp/mtsvenv/bin/python tools/mitsuba_mc_source.py --setups B_sun_low_back,A_sun45_side --g 0.85
       [--paths 128] [--mode iso,sh,view] (Mitsuba references from mitsuba_compare.py's cache, --out)
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba_compare as mc  # noqa: E402


def hg_pdf(g, mu):
    return (1 - g * g) / (1 + g * g - 2 * g * mu) ** 1.5 / (4 * np.pi)


def hg_sample(w, g, rng):
    """Directions around the unit rows of w with the HG lobe of g (isotropic for g ~ 0)."""
    n = w.shape[0]
    u1, u2 = rng.random(n), rng.random(n)
    if abs(g) < 1e-3:
        c = 1 - 2 * u1
    else:
        s = (1 - g * g) / (1 - g + 2 * g * u1)
        c = (1 + g * g - s * s) / (2 * g)
    c = np.clip(c, -1, 1)
    st = np.sqrt(np.maximum(0, 1 - c * c))
    phi = 2 * np.pi * u2
    a = np.where(np.abs(w[:, 0:1]) > 0.9, np.array([[0.0, 1.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    t = np.cross(w, a)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(w, t)
    return c[:, None] * w + (st * np.cos(phi))[:, None] * t + (st * np.sin(phi))[:, None] * b


def real_sh(w, lmax=3):
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    out = [np.full_like(x, 0.2820947917738781)]
    if lmax >= 1:
        c = 0.4886025119029199
        out += [c * y, c * z, c * x]
    if lmax >= 2:
        out += [1.0925484305920792 * x * y, 1.0925484305920792 * y * z, 0.31539156525252005 * (3 * z * z - 1),
                1.0925484305920792 * x * z, 0.5462742152960396 * (x * x - y * y)]
    if lmax >= 3:
        out += [0.5900435899266435 * y * (3 * x * x - y * y), 2.890611442640554 * x * y * z,
                0.4570457994644658 * y * (5 * z * z - 1), 0.3731763325901154 * z * (5 * z * z - 3),
                0.4570457994644658 * x * (5 * z * z - 1), 1.445305721320277 * z * (x * x - y * y),
                0.5900435899266435 * x * (x * x - 3 * y * y)]
    return np.stack(out, -1)


def band(k):
    return 0 if k == 0 else (1 if k < 4 else (2 if k < 9 else 3))


def mc_source(f, sun, ext, g, paths, view=None, seed=1, max_collisions=600):
    """Per vertex (f is [z, y, x]): the mean over paths of the multiply scattered incoming radiance and
    its SH coefficients; with `view`, the first direction from the phase lobe around it instead."""
    n = f.shape[0]
    E = np.pi * mc.SUN_RADIANCE
    T = mc.sun_transmittance(f, sun, ext)
    sig = ext * mc.VOXEL  # per voxel at f = 1
    smax = sig * f.max()
    near = f > 0
    for ax in range(3):
        near = near | np.roll(near, 1, ax) | np.roll(near, -1, ax)
    keep = near.reshape(-1)
    zyx = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 3)
    verts = zyx[keep][:, ::-1].astype(float)  # lattice (x, y, z)
    nv = len(verts)
    pos = np.repeat(verts, paths, 0)
    rng = np.random.default_rng(seed)
    if view is None:
        w = rng.normal(size=pos.shape)
        w /= np.linalg.norm(w, axis=1, keepdims=True)
    else:
        w = hg_sample(np.repeat(view[None, :], len(pos), 0), g, rng)
    w0 = w.copy()
    acc, weight = np.zeros(len(pos)), np.ones(len(pos))
    active, collisions = np.ones(len(pos), bool), np.zeros(len(pos), int)
    while active.any():
        a = np.nonzero(active)[0]
        pos[a] += (-np.log(1 - rng.random(len(a))) / smax)[:, None] * w[a]
        out = np.any((pos[a] < 0) | (pos[a] > n - 1), axis=1)
        active[a[out]] = False  # escaped (no sky in the sun views)
        a = a[~out]
        if len(a) == 0:
            break
        r = a[rng.random(len(a)) < sig * mc.trilinear(f, pos[a]) / smax]
        if len(r):
            collisions[r] += 1
            weight[r] *= mc.ALBEDO
            acc[r] += weight[r] * E * hg_pdf(g, w[r] @ sun) * mc.trilinear(T, pos[r])
            w[r] = hg_sample(w[r], g, rng)
            active[r[collisions[r] >= max_collisions]] = False
    J = np.zeros(n ** 3)
    J[keep] = acc.reshape(nv, paths).mean(1)
    C = np.zeros((n ** 3, 16))
    C[keep] = (4 * np.pi) * (acc[:, None] * real_sh(w0)).reshape(nv, paths, 16).mean(1)
    return J.reshape(n, n, n), C.reshape(n, n, n, 16), T


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--setups", default="B_sun_low_back,A_sun45_side")
    ap.add_argument("--g", type=float, default=0.85, help="Henyey-Greenstein g (0: isotropic)")
    ap.add_argument("--paths", type=int, default=128)
    ap.add_argument("--mode", default="iso,sh,view")
    ap.add_argument("--out", default="/tmp/nebel_mts", help="mitsuba_compare.py's cache of Mitsuba images")
    args = ap.parse_args()
    g, modes = args.g, args.mode.split(",")
    tag = "" if g == 0 else f"_hg_{g:g}"
    phase = ("hg", (g if g != 0 else 1e-6,))
    for name in args.setups.split(","):
        sun, eye, fov, kx, cloud = mc.SETUPS[name][:5]
        sun = sun / np.linalg.norm(sun)
        f = mc.make_cloud(cloud=cloud)
        ext = kx * mc.EXTINCTION
        centre = np.full(3, (mc.N - 1) * mc.VOXEL / 2)
        dirs = mc.camera_rays(eye, centre, fov, 128)
        ref = mc.lum(np.load(os.path.join(args.out, f"mitsuba_{name}_128_512{tag}.npy")))

        def report(label, Y, alpha, secs):
            m = mc.metrics(Y, ref, alpha)
            print(f"{name} g={g:g} {args.paths} paths, {label}: mean {m['mean_luminance_error']:+.3f}  per-pixel mean "
                  f"{m['mean_abs_pixel_rel_error']:.3f} median {m['median_pixel_rel_error']:.3f}  ({secs:.0f} s)", flush=True)

        def image(G):  # the renderer's model, the single scattering's phase per pixel (T per vertex)
            G3 = np.repeat(G[..., None], 3, -1).astype(np.float32)
            return mc.render_nebel(f, G3, eye, dirs, ext, phase=phase, sun_dir=sun, sun_t=T)

        if "iso" in modes or "sh" in modes:
            t0 = time.time()
            J, C, T = mc_source(f, sun, ext, g, args.paths)
            secs = time.time() - t0
            ss = 0.25 * mc.SUN_RADIANCE * T
            if "iso" in modes:
                L, alpha = image(J + ss)
                report("iso", mc.lum(L), alpha, secs)
            if "sh" in modes:
                Lss, alpha = image(ss)
                Yv = real_sh(dirs)
                parts = [mc.lum(mc.render_nebel(f, np.repeat(C[..., k:k + 1], 3, -1).astype(np.float32), eye, dirs, ext)[0])
                         for k in range(16)]
                for lmax in (1, 2, 3):
                    Y = mc.lum(Lss) + sum((g ** band(k)) * Yv[..., k] * parts[k] for k in range((lmax + 1) ** 2))
                    report(f"sh l<={lmax}", Y, alpha, secs)
        if "view" in modes:
            t0 = time.time()
            view = (centre - eye) / np.linalg.norm(centre - eye)
            J, _, T = mc_source(f, sun, ext, g, args.paths, view=view)
            L, alpha = image(J + 0.25 * mc.SUN_RADIANCE * T)
            report("view", mc.lum(L), alpha, time.time() - t0)


if __name__ == "__main__":
    sys.exit(main())
