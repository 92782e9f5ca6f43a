#!/usr/bin/env python3
"""Compare nebel's cloud lighting (src/optics/lighting.h) with a Mitsuba 3 path-traced reference.

The same cloud (deterministic 32^3 blobs of Gaussian lobes with noise, zero on the border: "lobes", and a
held-out "towers"), the same light (a directional sun with irradiance E = pi x sunRadiance, see
lighting.h, or a uniform sky over the upper hemisphere), the same phase (--phase: isotropic by default,
Henyey-Greenstein or the two-lobe mix) and albedo 0.99 in both.
nebel's side: the test binary's Lighting.ExternalCloud hook computes g at every lattice vertex
(computeVertexRadiance, timed); this script then integrates the renderer's model, emission
albedo x g x rho and absorption rho along camera rays (f and g trilinear, midpoint rule, step 1/4 voxel),
in numpy, with the phase as the raster applies it per pixel: g + (4 pi p(mu) - 1) E/(4 pi) T per vertex
(T the vertex's sun transmittance, marched here in numpy; docs/lighting.md "Phase functions"). Mitsuba's side: volpath, unbounded depth, heterogeneous medium with a trilinear grid of the
same vertex values, inside a null-BSDF cube. SETUPS lists the views; those marked "fit" are the only
ones --fit scores, the "check" ones (other optical thicknesses, the other cloud, the sky) are printed
beside. Results and their reading: docs/lighting.md.

Usage (Mitsuba from PyPI in a venv outside the repo, e.g. /tmp/mtsvenv; variant scalar_rgb):
  /tmp/mtsvenv/bin/python tools/mitsuba_compare.py --test-binary build-light/tests/optics/test_lighting \
      [--setups A_sun45_side,...] [--params octaves=1,...] [--fit --fit-grid "a=0.8:0.82;b=0.88:0.9"] \
      [--spp 512] [--size 128] [--out /tmp/nebel_mts] [--mitsuba-only] [--seed 1]
"""
import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

N = 32
VOXEL = 10.0          # metres
EXTINCTION = 0.1      # per metre at f = 1: mean free path 10 m in the core
ALBEDO = 0.99
SUN_RADIANCE = 1.0    # color x intensity (white)
SKY_RADIANCE = 1.0    # the "sky" setups: ambient (uniform radiance over the upper hemisphere), no sun


CLOUDS = {
    # name: (Gaussian lobes (centre, radius) in [0, 1]^3, noise seed)
    "lobes": ([((0.5, 0.42, 0.5), 0.22), ((0.33, 0.38, 0.45), 0.15), ((0.66, 0.40, 0.56), 0.16),
               ((0.52, 0.6, 0.48), 0.14), ((0.45, 0.3, 0.62), 0.12)], 7),
    # a second, held-out shape: a flatter, wider cumulus with a tower and a detached puff
    "towers": ([((0.38, 0.34, 0.5), 0.17), ((0.6, 0.32, 0.42), 0.15), ((0.55, 0.55, 0.52), 0.12),
                ((0.5, 0.72, 0.5), 0.08), ((0.8, 0.36, 0.66), 0.08), ((0.25, 0.3, 0.32), 0.09)], 3),
}


def make_cloud(n=N, cloud="lobes"):
    lobes, seed = CLOUDS[cloud]
    rng = np.random.default_rng(seed)
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    p = np.stack([x, y, z], -1).astype(np.float64) / (n - 1)
    f = np.zeros((n, n, n))
    for c, r in lobes:
        d2 = np.sum((p - np.array(c)) ** 2, -1)
        f = np.maximum(f, np.exp(-d2 / (2 * r * r)))
    # smooth noise: a few random Fourier modes
    noise = np.zeros_like(f)
    for _ in range(12):
        k = rng.normal(0, 9.0, 3)
        ph = rng.uniform(0, 2 * np.pi)
        noise += np.cos(p @ k + ph)
    noise /= 12 ** 0.5
    f = np.clip(1.3 * f * (1 + 0.35 * noise) - 0.25, 0, 1)
    f[0, :, :] = f[-1, :, :] = f[:, 0, :] = f[:, -1, :] = f[:, :, 0] = f[:, :, -1] = 0
    return f.astype(np.float32)  # [z, y, x]


def trilinear(vol, q):
    """vol [z, y, x, ...], q (..., 3) lattice xyz; clamps to the box."""
    n = np.array(vol.shape[:3][::-1])
    q = np.clip(q, 0, n - 1)
    i0 = np.minimum(np.floor(q).astype(np.int64), n - 2)
    w = q - i0
    out = 0
    for dx, dy, dz in itertools.product((0, 1), repeat=3):
        wt = (w[..., 0] if dx else 1 - w[..., 0]) * (w[..., 1] if dy else 1 - w[..., 1]) * (w[..., 2] if dz else 1 - w[..., 2])
        v = vol[i0[..., 2] + dz, i0[..., 1] + dy, i0[..., 0] + dx]
        out = out + (wt[..., None] * v if v.ndim > wt.ndim else wt * v)
    return out


def refine(f, r):
    """The same trilinear field on a lattice r times finer (r (n - 1) + 1 points an axis, voxel / r): a trilinear
    function restricted to a sub-cell is trilinear, so Mitsuba's field is unchanged; nebel's lattice (its walks,
    its g and its tets) resolves it r times finer."""
    if r == 1:
        return f
    n = f.shape[0]
    m = r * (n - 1) + 1
    z, y, x = np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")
    q = np.stack([x, y, z], -1).astype(np.float64) / r
    return trilinear(f, q).astype(np.float32)


def camera_rays(eye, target, fov_deg, size):
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    up0 = np.array([0.0, 1.0, 0.0])
    right = np.cross(fwd, up0)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    t = math.tan(math.radians(fov_deg) / 2)
    s = (np.arange(size) + 0.5) / size * 2 - 1
    px, py = np.meshgrid(s * t, -s * t)  # row 0 at the top
    d = fwd + px[..., None] * right + py[..., None] * up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def parse_phase(text):
    """"isotropic" | "hg:G" | "two_lobe:GF:GB:W" -> (kind, params)."""
    parts = text.split(":")
    if parts[0] == "isotropic":
        return ("isotropic", ())
    if parts[0] == "hg":
        return ("hg", (float(parts[1]),))
    if parts[0] == "two_lobe":
        return ("two_lobe", tuple(float(x) for x in parts[1:4]))
    raise SystemExit(f"--phase {text}: isotropic, hg:G or two_lobe:GF:GB:W")


def phase4pi(phase, mu):
    """optics/lighting.h phase4pi: 4 pi p(mu), mu = cos(sun direction, view direction)."""
    def hg(g):
        d = 1 + g * g - 2 * g * mu
        return (1 - g * g) / (d * np.sqrt(d))
    kind, p = phase
    if kind == "isotropic":
        return np.ones_like(mu)
    if kind == "hg":
        return hg(p[0])
    return p[2] * hg(p[0]) + (1 - p[2]) * hg(p[1])


def mitsuba_phase(phase):
    kind, p = phase
    if kind == "isotropic":
        return {"type": "isotropic"}
    if kind == "hg":
        return {"type": "hg", "g": p[0]}
    # blendphase: (1 - weight) phase1 + weight phase2
    return {"type": "blendphase", "weight": 1 - p[2], "phase1": {"type": "hg", "g": p[0]}, "phase2": {"type": "hg", "g": p[1]}}


def sun_transmittance(f, sun_dir, extinction, step_vox=0.5, voxel=VOXEL):
    """exp(-tau) from every vertex towards the sun, tau through the trilinear f (midpoint rule, clipped to the box)."""
    n = f.shape[0]
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    p = np.stack([x, y, z], -1).astype(np.float64)  # lattice xyz, [z, y, x] order
    d = np.asarray(sun_dir, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_exit = np.min(np.where(d > 1e-9, (n - 1 - p) / d, np.where(d < -1e-9, -p / d, np.inf)), -1)
    tau = np.zeros(p.shape[:3])
    steps = int(np.ceil(np.max(t_exit) / step_vox))
    for k in range(steps):
        ta, tb = k * step_vox, np.minimum((k + 1) * step_vox, t_exit)
        seg = np.maximum(tb - ta, 0)
        if not (seg > 0).any():
            break
        q = p + (0.5 * (ta + tb))[..., None] * d
        tau += extinction * voxel * trilinear(f, q) * seg
    return np.exp(-tau)


def render_nebel(f, g, eye, dirs, extinction, step_vox=0.25, phase=("isotropic", ()), sun_dir=None, sun_t=None,
                 voxel=VOXEL):
    """L = integral albedo g rho T dt, rho = extinction f; returns (rgb, alpha). A phase adds
    (4 pi p(mu) - 1) E/(4 pi) T_sun per vertex along each ray (mu per ray)."""
    gain = None
    if phase[0] != "isotropic" and sun_dir is not None:
        gain = (phase4pi(phase, dirs @ np.asarray(sun_dir)) - 1) * 0.25 * SUN_RADIANCE
    n = f.shape[0]
    lo, hi = np.zeros(3), np.full(3, (n - 1) * voxel)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
        t0 = np.nanmax(np.minimum((lo - eye) * inv, (hi - eye) * inv), -1)
        t1 = np.nanmin(np.maximum((lo - eye) * inv, (hi - eye) * inv), -1)
    t0 = np.maximum(t0, 0)
    hit = t1 > t0
    dt = step_vox * voxel
    L = np.zeros(dirs.shape[:-1] + (3,))
    tau = np.zeros(dirs.shape[:-1])
    steps = int(np.ceil(np.max(np.where(hit, t1 - t0, 0)) / dt))
    for k in range(steps):
        ta = t0 + k * dt
        tb = np.minimum(ta + dt, t1)
        live = hit & (tb > ta)
        if not live.any():
            break
        tm = 0.5 * (ta + tb)
        q = (eye + tm[..., None] * dirs) / voxel
        rho = extinction * trilinear(f, q)
        gg = trilinear(g, q)
        if gain is not None:
            gg = np.maximum(gg + (gain * trilinear(sun_t, q))[..., None], 0)
        seg = np.where(live, tb - ta, 0)
        # exact within the step for constant rho and g: g (1 - exp(-rho l)) x albedo
        a = -np.expm1(-rho * seg)
        L += (np.exp(-tau) * a)[..., None] * ALBEDO * gg
        tau += rho * seg
    return L, 1 - np.exp(-tau)


def render_mitsuba(f, eye, target, fov, size, spp, sun_dir, variant, extinction, seed=0, light="sun",
                   phase=("isotropic", ())):
    """light "sun": a directional sun of irradiance pi x SUN_RADIANCE; "sky": no sun, a uniform sky of
    radiance SKY_RADIANCE over the upper hemisphere (an envmap: its top half rows are +y, Mitsuba's
    latitude-longitude convention), black below."""
    import mitsuba as mi
    mi.set_variant(variant)
    T = mi.ScalarTransform4f
    n = f.shape[0]
    ext = n * VOXEL
    grid = mi.VolumeGrid(np.ascontiguousarray(f[..., None]))
    box_lo = -0.5 * VOXEL
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": -1, "rr_depth": 1000},
        "sensor": {
            "type": "perspective", "fov": fov, "fov_axis": "x",
            "to_world": T().look_at(origin=list(map(float, eye)), target=list(map(float, target)), up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
        },
        "light": ({"type": "directional", "direction": [float(-c) for c in sun_dir],
                   "irradiance": {"type": "rgb", "value": [math.pi * SUN_RADIANCE] * 3}} if light == "sun" else
                  {"type": "envmap", "bitmap": mi.Bitmap(sky_bitmap())}),
        "cloud": {
            "type": "cube",
            "to_world": T().translate([box_lo + ext / 2] * 3).scale(ext / 2),
            "bsdf": {"type": "null"},
            "interior": {
                "type": "heterogeneous",
                "albedo": ALBEDO,
                "scale": extinction,
                "sigma_t": {"type": "gridvolume", "grid": grid, "filter_type": "trilinear",
                            "to_world": T().translate([box_lo] * 3).scale(ext)},
                "phase": mitsuba_phase(phase),
            },
        },
    })
    t = time.perf_counter()
    img = np.array(mi.render(scene, spp=spp, seed=seed))
    return img[..., :3], time.perf_counter() - t


def sky_bitmap(h=64):
    img = np.zeros((h, 2 * h, 3), dtype=np.float32)
    img[: h // 2] = SKY_RADIANCE
    return img


def nebel_g(binary, out, f, sun_dir, extinction, params, light="sun", voxel=VOXEL):
    """g at every vertex from the test binary's Lighting.ExternalCloud hook; params: extra LightingParams keys."""
    os.makedirs(out, exist_ok=True)
    f.tofile(os.path.join(out, "density.f32"))
    with open(os.path.join(out, "params.txt"), "w") as p:
        n = f.shape[0]
        p.write(f"dims {n} {n} {n}\nvoxel {voxel}\nextinction {extinction}\n")
        p.write("sun_direction {} {} {}\n".format(*sun_dir))
        if light == "sun":
            p.write(f"sun_radiance {SUN_RADIANCE} {SUN_RADIANCE} {SUN_RADIANCE}\nambient 0 0 0\nsky 0\n")
        else:  # the sky alone, with the default K sky directions
            p.write(f"sun_radiance 0 0 0\nambient {SKY_RADIANCE} {SKY_RADIANCE} {SKY_RADIANCE}\n")
        p.write(f"albedo {ALBEDO} {ALBEDO} {ALBEDO}\n")
        for k, v in params.items():
            p.write(f"{k} {v}\n")
    env = dict(os.environ, NEBEL_LIGHTING_INPUT=out)
    subprocess.run([binary, "--gtest_filter=Lighting.ExternalCloud"], env=env, check=True, stdout=subprocess.DEVNULL)
    g = np.fromfile(os.path.join(out, "g.f32"), dtype=np.float32).reshape(f.shape + (3,))
    secs = float(open(os.path.join(out, "timing.txt")).read())
    return g, secs


def lum(rgb):
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def metrics(yn, ym, alpha):
    mask = alpha > 0.05
    err_mean = (yn[mask].mean() - ym[mask].mean()) / ym[mask].mean()
    # per pixel on 2x2 blocks (halves Mitsuba's noise); pixels whose reference is above 2% of the peak
    def down(x):
        return 0.25 * (x[0::2, 0::2] + x[1::2, 0::2] + x[0::2, 1::2] + x[1::2, 1::2])
    yn2, ym2, m2 = down(yn), down(ym), down(mask.astype(float)) == 1
    m2 &= ym2 > 0.02 * ym2.max()
    rel = (yn2[m2] - ym2[m2]) / ym2[m2]
    # contrast: the mean signed error in the darkest and the brightest quarter of the reference's pixels
    order = np.argsort(ym2[m2])
    q = max(len(order) // 4, 1)
    return {"mean_luminance_error": float(err_mean), "mean_abs_pixel_rel_error": float(np.abs(rel).mean()),
            "median_pixel_rel_error": float(np.median(np.abs(rel))), "pixels": int(m2.sum()),
            "darkest_quarter_error": float(rel[order[:q]].mean()), "brightest_quarter_error": float(rel[order[-q:]].mean())}


# name: sun direction (towards the sun), eye, fov, extinction factor, cloud, role[, light]. The camera looks
# at the centre of the lattice. "fit": the constants were fitted on these; "check": never used for fitting.
# light: "sun" (default) or "sky" (no sun; the sun direction then only orients nebel's escape rays).
SETUPS = {
    "A_sun45_side": (np.array([0.5, 0.7071, 0.5]), np.array([155.0, 255.0, 1100.0]), 30.0, 1.0, "lobes", "fit"),
    "B_sun_low_back": (np.array([-0.6, 0.35, -0.72]), np.array([1000.0, 300.0, 700.0]), 30.0, 1.0, "lobes", "fit"),
    "C_sun_top_view": (np.array([0.0, 1.0, 0.0]), np.array([155.0, 1200.0, 500.0]), 30.0, 1.0, "lobes", "fit"),
    # held out: half and double the optical thickness, same cloud and views
    "A_half": (np.array([0.5, 0.7071, 0.5]), np.array([155.0, 255.0, 1100.0]), 30.0, 0.5, "lobes", "check"),
    "B_half": (np.array([-0.6, 0.35, -0.72]), np.array([1000.0, 300.0, 700.0]), 30.0, 0.5, "lobes", "check"),
    "C_half": (np.array([0.0, 1.0, 0.0]), np.array([155.0, 1200.0, 500.0]), 30.0, 0.5, "lobes", "check"),
    "A_double": (np.array([0.5, 0.7071, 0.5]), np.array([155.0, 255.0, 1100.0]), 30.0, 2.0, "lobes", "check"),
    "B_double": (np.array([-0.6, 0.35, -0.72]), np.array([1000.0, 300.0, 700.0]), 30.0, 2.0, "lobes", "check"),
    "C_double": (np.array([0.0, 1.0, 0.0]), np.array([155.0, 1200.0, 500.0]), 30.0, 2.0, "lobes", "check"),
    # held out: a thin cloud (0.06 x the extinction: optical depth ~1.1 across)
    "A_thin": (np.array([0.5, 0.7071, 0.5]), np.array([155.0, 255.0, 1100.0]), 30.0, 0.06, "lobes", "check"),
    "B_thin": (np.array([-0.6, 0.35, -0.72]), np.array([1000.0, 300.0, 700.0]), 30.0, 0.06, "lobes", "check"),
    "C_thin": (np.array([0.0, 1.0, 0.0]), np.array([155.0, 1200.0, 500.0]), 30.0, 0.06, "lobes", "check"),
    # held out: a very thick cloud (5.6 x the extinction: optical depth ~100 across; session 13)
    "A_thick": (np.array([0.5, 0.7071, 0.5]), np.array([155.0, 255.0, 1100.0]), 30.0, 5.6, "lobes", "check"),
    "B_thick": (np.array([-0.6, 0.35, -0.72]), np.array([1000.0, 300.0, 700.0]), 30.0, 5.6, "lobes", "check"),
    "C_thick": (np.array([0.0, 1.0, 0.0]), np.array([155.0, 1200.0, 500.0]), 30.0, 5.6, "lobes", "check"),
    # held out: another cloud shape, other sun directions and views
    "D_towers_side": (np.array([-0.7, 0.5, 0.5]), np.array([-300.0, 350.0, 1000.0]), 30.0, 1.0, "towers", "check"),
    "E_towers_back": (np.array([0.3, 0.25, -0.92]), np.array([300.0, 200.0, 1150.0]), 30.0, 1.0, "towers", "check"),
    # held out: the sky term (no sun), views A and C
    "F_sky_side": (np.array([0.0, 1.0, 0.0]), np.array([155.0, 255.0, 1100.0]), 30.0, 1.0, "lobes", "check", "sky"),
    "G_sky_top": (np.array([0.0, 1.0, 0.0]), np.array([155.0, 1200.0, 500.0]), 30.0, 1.0, "lobes", "check", "sky"),
}


def light_of(name):
    return SETUPS[name][6] if len(SETUPS[name]) > 6 else "sun"
FIT_SETUPS = [k for k, v in SETUPS.items() if v[5] == "fit"]


def parse_params(text):
    """"octaves=4,a=0.8" -> {"octaves": "4", "a": "0.8"} (keys of the Lighting.ExternalCloud hook)."""
    out = {}
    for item in filter(None, text.split(",")):
        k, v = item.split("=")
        out[k.strip()] = v.strip()
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--test-binary", required=True)
    ap.add_argument("--out", default="/tmp/nebel_mts")
    ap.add_argument("--spp", type=int, default=512)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--variant", default="scalar_rgb")
    ap.add_argument("--seed", type=int, default=0, help="Mitsuba sampler seed (a second seed measures its noise)")
    ap.add_argument("--seeds", default="", help="several Mitsuba seeds, e.g. 1,2: each rendered (and cached) at --spp, "
                    "the reference their mean (--spp x their number), and the per-pixel difference between the first two "
                    "printed (the reference's own noise)")
    ap.add_argument("--setups", default=",".join(SETUPS))
    ap.add_argument("--params", default="", help="LightingParams overrides, e.g. 'octaves=1', or 'walks=128' (the random "
                    "walks; with a phase add 'walk_eye=camera': towards the setup's camera) (default: the defaults)")
    ap.add_argument("--fit", action="store_true", help="grid-search the --fit-grid keys, scored on the fit setups only")
    ap.add_argument("--fit-grid", default="", help="key=v1:v2:...;key2=... (cartesian product)")
    ap.add_argument("--mitsuba-only", action="store_true", help="render (and cache) the references, nothing else")
    ap.add_argument("--ray-step", type=float, default=0.0, help="nebel's numpy march step along camera rays in voxels "
                    "(default: 0.25 / max(1, extinction factor), at most ~0.25 optical depth a step at f = 1)")
    ap.add_argument("--refine", type=int, default=1, help="nebel's lattice R times finer than the cloud's (the same "
                    "trilinear field; Mitsuba's side unchanged): how much of the error is the lattice's resolution")
    ap.add_argument("--phase", default="isotropic", help="isotropic, hg:G or two_lobe:GF:GB:W (both renderers)")
    args = ap.parse_args()
    names = args.setups.split(",")
    phase = parse_phase(args.phase)
    phase_tag = "" if phase[0] == "isotropic" else "_" + args.phase.replace(":", "_")
    clouds = {c: make_cloud(cloud=c) for c in {SETUPS[n][4] for n in names}}
    for c, f in clouds.items():
        print(f"cloud {c}: {N}^3, voxel {VOXEL} m, max optical depth along an axis at extinction {EXTINCTION}: "
              f"{EXTINCTION * VOXEL * f.sum(axis=0).max():.1f}")
    refs = {}
    for name in names:
        sun, eye, fov, kx, cloud = SETUPS[name][:5]
        sun = sun / np.linalg.norm(sun)
        centre = np.full(3, (N - 1) * VOXEL / 2)
        images = []
        for seed in ([int(x) for x in args.seeds.split(",")] if args.seeds else [args.seed]):
            suffix = f"_s{seed}" if seed else ""
            cache = os.path.join(args.out, f"mitsuba_{name}_{args.size}_{args.spp}{suffix}{phase_tag}.npy")
            if os.path.exists(cache):
                img, secs = np.load(cache), float(open(cache + ".time").read())
            else:
                print(f"rendering {name} with Mitsuba ({args.spp} spp, seed {seed})...", flush=True)
                img, secs = render_mitsuba(clouds[cloud], eye, centre, fov, args.size, args.spp, sun, args.variant,
                                           kx * EXTINCTION, seed, light_of(name), phase)
                os.makedirs(args.out, exist_ok=True)
                np.save(cache, img)
                open(cache + ".time", "w").write(str(secs))
            images.append((img, secs))
        if len(images) > 1:  # the seeds' own difference per 2x2 block, as the metrics count it
            a, b = images[0][0], images[1][0]
            noise = metrics(lum(a), lum(b), np.ones(a.shape[:2]))  # every block above 2% of the peak
            print(f"{name}: {len(images)} seeds of {args.spp} spp; the first two differ by "
                  f"{noise['mean_abs_pixel_rel_error']:.3f} per pixel (mean {noise['mean_luminance_error']:+.3f})", flush=True)
        refs[name] = (sum(i for i, _ in images) / len(images), sum(t for _, t in images))
    if args.mitsuba_only:
        return
    dirs_cache, fine_clouds = {}, {}

    def evaluate(name, params):
        sun, eye, fov, kx, cloud = SETUPS[name][:5]
        sun = sun / np.linalg.norm(sun)
        centre = np.full(3, (N - 1) * VOXEL / 2)
        if phase[0] != "isotropic":  # the radiance pass sees the phase's mean cosine (lighting.h octaveDepthScale)
            params = dict(params, phase_g=str(phase[1][0] if phase[0] == "hg" else
                                              phase[1][2] * phase[1][0] + (1 - phase[1][2]) * phase[1][1]))
        if params.get("walk_eye") == "camera":  # view-dependent walks towards this setup's camera
            params = dict(params, walk_eye="{} {} {}".format(*eye))
        if cloud not in fine_clouds:
            fine_clouds[cloud] = refine(clouds[cloud], args.refine)
        fine, voxel = fine_clouds[cloud], VOXEL / args.refine
        g, gsecs = nebel_g(args.test_binary, args.out, fine, sun, kx * EXTINCTION, params, light_of(name), voxel)
        if name not in dirs_cache:
            dirs_cache[name] = camera_rays(eye, centre, fov, args.size)
        t = time.perf_counter()
        lit = phase[0] != "isotropic" and light_of(name) == "sun"
        sun_t = sun_transmittance(fine, sun, kx * EXTINCTION, 0.5, voxel) if lit else None
        step = args.ray_step if args.ray_step > 0 else 0.25 / max(1.0, kx)
        L, alpha = render_nebel(fine, g, eye, dirs_cache[name], kx * EXTINCTION, step_vox=step, phase=phase,
                                sun_dir=sun if lit else None, sun_t=sun_t, voxel=voxel)
        rsecs = time.perf_counter() - t
        return L, alpha, gsecs, rsecs

    base = parse_params(args.params)
    if args.fit:
        # Scored on the fit setups only (sum of |mean error| + mean per-pixel error); the rest is printed.
        keys, values = [], []
        for part in filter(None, args.fit_grid.split(";")):
            k, v = part.split("=")
            keys.append(k)
            values.append(v.split(":"))
        best = None
        for combo in itertools.product(*values):
            params = dict(base, **dict(zip(keys, combo)))
            score, line = 0.0, []
            for name in names:
                L, alpha, _, _ = evaluate(name, params)
                m = metrics(lum(L), lum(refs[name][0]), alpha)
                if SETUPS[name][5] == "fit":
                    score += abs(m["mean_luminance_error"]) + m["mean_abs_pixel_rel_error"]
                line.append(f"{name.split('_')[0]}{'' if SETUPS[name][3] == 1 else SETUPS[name][3]} "
                            f"{m['mean_luminance_error']:+.3f}/{m['mean_abs_pixel_rel_error']:.2f}")
            print(" ".join(f"{k}={v}" for k, v in zip(keys, combo)), f"score {score:.3f}:", "  ".join(line), flush=True)
            if best is None or score < best[0]:
                best = (score, combo)
        print("best on", FIT_SETUPS, dict(zip(keys, best[1])), f"score {best[0]:.3f}")
        return
    results = {}
    for name in names:
        L, alpha, gsecs, rsecs = evaluate(name, base)
        img, msecs = refs[name]
        yn, ym = lum(L), lum(img)
        m = metrics(yn, ym, alpha)
        # orientation sanity check: the error must be far smaller than against the mirrored image
        m["mirrored_mean_abs_pixel_rel_error"] = metrics(yn[:, ::-1], ym, alpha[:, ::-1])["mean_abs_pixel_rel_error"]
        m.update({"role": SETUPS[name][5], "nebel_lighting_s": gsecs, "nebel_numpy_render_s": rsecs, "mitsuba_s": msecs,
                  "speed_ratio_mitsuba_over_lighting": msecs / gsecs,
                  "mean_Y_nebel": float(yn[alpha > 0.05].mean()), "mean_Y_mitsuba": float(ym[alpha > 0.05].mean())})
        results[name] = m
        print(f"{name:16s} ({m['role']}): mean {m['mean_luminance_error']:+.3f}  per-pixel mean "
              f"{m['mean_abs_pixel_rel_error']:.3f} median {m['median_pixel_rel_error']:.3f}  darkest quarter "
              f"{m['darkest_quarter_error']:+.3f} brightest {m['brightest_quarter_error']:+.3f}  "
              f"lighting {1e3 * gsecs:.1f} ms", flush=True)
        np.save(os.path.join(args.out, f"nebel_{name}.npy"), L)
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
            fig, ax = plt.subplots(1, 3, figsize=(12, 4))
            vmax = max(ym.max(), yn.max())
            ax[0].imshow(yn, vmin=0, vmax=vmax, cmap="gray"); ax[0].set_title("nebel")
            ax[1].imshow(ym, vmin=0, vmax=vmax, cmap="gray"); ax[1].set_title("mitsuba")
            im = ax[2].imshow((yn - ym) / max(ym.max(), 1e-9), cmap="RdBu", vmin=-0.3, vmax=0.3); ax[2].set_title("(nebel-mts)/max")
            plt.colorbar(im)
            fig.savefig(os.path.join(args.out, f"compare_{name}.png"))
        except ImportError:
            pass
    with open(os.path.join(args.out, "results.json"), "w") as fp:
        json.dump(results, fp, indent=1)


if __name__ == "__main__":
    sys.exit(main())
