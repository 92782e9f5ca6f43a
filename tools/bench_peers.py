#!/usr/bin/env python3
"""nebel against VTK's projected tetrahedra, side by side (run it through tools/bench_peers).

One run writes the cloud, renders it with VTK's vtkProjectedTetrahedraMapper (Python VTK under xvfb-run,
Mesa llvmpipe) and with nebel (lavapipe), and prints both frame times, their ratio and both images' error
against `nebel reference` (the CPU oracle, double precision).

What is the same on both sides:
- The cloud: a Gaussian blob exp(-2.5 r^2), truncated at r = 1, on n^3 voxels 2 m across (voxel size
  2 / (n - 1), voxel (0,0,0) at the origin: as tools/bench_blobs), written as an OpenVDB file that nebel
  reads. VTK gets nebel's tetrahedral mesh of that file (src/volume/lattice_build.cpp, kuhn.h), rebuilt
  here from the file: the vertices are the voxels within one voxel (26 neighbours) of a non-zero voxel,
  at the VDB transform's world position of their index, with the voxel's value (0 for the added ones);
  every cell (corner 0 at index c, corners c + {0,1}^3) with a non-zero corner is split into the 6 Kuhn
  tets p = 0..5 with corners 0, 1 << a0, 1 << a0 | 1 << a1, 7 (axes kKuhnAxes[p]). The counts of cells,
  tets and vertices are checked against what nebel reports for the file.
- The optics: VTK's projected tetrahedra blend colour c with opacity 1 - exp(-a l / d), where a is the
  scalar opacity (8 bits a vertex) and d the scalar opacity unit distance: emission-absorption with
  extinction rho = a / d and medium radiance (kappa) c (measured by --vtk-model). nebel's transfer
  functions are emission e(s) (radiance per metre) and absorption rho(s); with a constant c,
  e(s) = c rho(s) is piecewise linear like rho, so the two describe the same medium exactly:
  a(s) = s, d = 1 / RHO_MAX, c = COLOUR; nebel e(s) = COLOUR x RHO_MAX x s, rho(s) = RHO_MAX x s.
- The camera: position, look-at, up, vertical field of view, near and far planes, image size; the orbit
  turns the camera ORBIT degrees a frame about look-at around up (nebel's Camera::orbit, VTK's
  vtkCamera::Azimuth: both right-handed about up).
- The timing: set-up excluded, frames after the first. nebel's `render --stats` frame_ms is the mean
  wall time of every frame it renders, the first included (src/app/commands.cpp renderFrames; each frame
  waits for the GPU), so nebel is run twice, with 1 frame and with 1 + FRAMES frames, and its time a frame
  after the first is ((1 + FRAMES) x frame_ms(1 + FRAMES) - frame_ms(1)) / FRAMES. VTK: each frame is
  Render() then WaitForCompletion() (glFinish), timed one by one; its first Render() is reported apart
  (it maps the scalars to colours, compiles the shaders and allocates the float framebuffer, and can
  leave the tets out), the start view is rendered again for the image, and the orbit's FRAMES frames
  after it are averaged.

Errors: both renderers' image of the start view (the scene's camera) against `nebel reference` of the same scene, on
linear radiance RGB (nebel: float EXR; VTK: its 8-bit window, /255, so quantised to 1/255 = 0.0039;
VTK writes the colour values unchanged, no gamma). mean rel: the mean over the pixels the cloud covers
(reference alpha >= 0.01) of sum|x - ref| / sum ref (sums over R, G, B); mean ratio: sum x / sum ref
over the image (1 = no bias); max abs and rms over every pixel and channel. The row "reference in
8 bits" is the reference rounded to 8 bits: the floor an 8-bit image cannot beat.
"""
import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COLOUR = (1.0, 0.6, 0.2)  # VTK's colour c; exact in 8 bits (255, 153, 51)
RHO_MAX = 4.0             # extinction at s = 1, per metre (tools/bench_blobs' absorption)
FOV_Y = 30.0
NEAR, FAR = 0.1, 100.0
CENTRE = (1.0, 1.0, 1.0)  # the blob's centre (2 m across, voxel 0 at the origin)
RADIUS = 1.0              # where the blob is truncated, metres
FILL_DISTANCE = 4.3       # the outside measurement's camera: the cloud fills most of the image
# Kuhn tets (src/volume/kuhn.h): tet p walks from cube corner 0 along axes A[p][0], A[p][1], A[p][2].
KUHN_AXES = ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))


def kuhn_corners():
    out = []
    for axes in KUHN_AXES:
        corner, tet = 0, [0]
        for a in axes:
            corner |= 1 << a
            tet.append(corner)
        out.append(tet)
    return np.array(out, dtype=np.int64)  # (6, 4) cube-corner indices, bit 0 = x, 1 = y, 2 = z


def log(*a):
    try:
        print(*a, flush=True)
    except BrokenPipeError:  # the output piped into head
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(0)


def load_average():
    with open("/proc/loadavg") as f:
        return tuple(float(x) for x in f.read().split()[:3])


# ---------------------------------------------------------------------------------------------- cloud

def write_blob(path, n):
    import pyopenvdb as vdb
    x = (np.arange(n) - (n - 1) / 2) / ((n - 1) / 2)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    r2 = X**2 + Y**2 + Z**2
    d = np.exp(-2.5 * r2).astype(np.float32)
    d[r2 > 1.0] = 0.0
    g = vdb.FloatGrid()
    g.copyFromArray(d)
    g.name = "density"
    g.transform = vdb.createLinearTransform(voxelSize=2.0 / (n - 1))
    vdb.write(path, grids=[g])


def lattice_mesh(path, grid="density"):
    """nebel's lattice mesh of an OpenVDB float grid (density_scale 1): points (V, 3) world metres,
    values (V,), tets (T, 4) vertex indices, cells."""
    import pyopenvdb as vdb
    g = vdb.read(path, grid)
    (lo, hi) = g.evalActiveVoxelBoundingBox()
    lo, hi = np.array(lo), np.array(hi)
    dims = hi - lo + 1
    a = np.zeros(tuple(int(v) for v in dims), dtype=np.float32)
    g.copyToArray(a, ijk=tuple(int(v) for v in lo))
    # Inactive voxels read as the background; nebel takes them as 0. The file's active voxels must be
    # exactly its non-zero ones for the array to be the field nebel reads.
    if int(np.count_nonzero(a)) != g.activeVoxelCount() or g.background != 0.0:
        sys.exit(f"{path}: active voxels are not the non-zero ones; this reader assumes they are")
    a = np.where(np.isfinite(a) & (a > 0), a, 0).astype(np.float32)  # nebel's value policy (no Inf here)
    # Pad by 2: the vertex set is nz dilated by one voxel, and cells start one voxel before it.
    nz = np.zeros(tuple(dims + 4), dtype=bool)
    nz[2:-2, 2:-2, 2:-2] = a > 0
    vals = np.zeros(nz.shape, dtype=np.float32)
    vals[2:-2, 2:-2, 2:-2] = a
    vert = np.zeros_like(nz)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                vert |= np.roll(nz, (dx, dy, dz), axis=(0, 1, 2))
    cell = np.zeros_like(nz)  # corner 0 at this voxel, corners + {0,1}^3
    for k in range(8):
        cell |= np.roll(nz, (-(k & 1), -((k >> 1) & 1), -((k >> 2) & 1)), axis=(0, 1, 2))
    assert not (cell & ~vert).any()
    index = np.full(nz.shape, -1, dtype=np.int64)
    vi = np.argwhere(vert)  # (V, 3) padded index coordinates, lexicographic
    index[tuple(vi.T)] = np.arange(len(vi))
    ci = np.argwhere(cell)
    corners = np.empty((len(ci), 8), dtype=np.int64)
    for k in range(8):
        c = ci + np.array([k & 1, (k >> 1) & 1, (k >> 2) & 1])
        corners[:, k] = index[tuple(c.T)]
    assert (corners >= 0).all()
    tets = corners[:, kuhn_corners()].reshape(-1, 4)
    # World positions from the file's transform (affine: indexToWorld at the origin and unit steps).
    o = np.array(g.transform.indexToWorld((0, 0, 0)))
    m = np.stack([np.array(g.transform.indexToWorld(tuple(float(v) for v in e))) - o for e in np.eye(3, dtype=int)], axis=1)
    ijk = (vi - 2 + lo).astype(np.float64)
    points = ijk @ m.T + o
    return {"points": points, "values": vals[tuple(vi.T)], "tets": tets, "cells": len(ci)}


# ---------------------------------------------------------------------------------------------- scenes

def camera_at(distance):
    return {"position": [CENTRE[0], CENTRE[1], CENTRE[2] + distance], "look_at": list(CENTRE), "up": [0, 1, 0],
            "fov_y_deg": FOV_Y, "near": NEAR, "far": FAR}


def quarter_distance(width, height, fraction=0.25):
    """The distance at which the cloud's disc (radius RADIUS) covers `fraction` of the image's area."""
    t = math.tan(math.radians(FOV_Y) / 2)
    image_area = (2 * t) ** 2 * width / height  # in tangent units
    # disc radius r = R / sqrt(d^2 - R^2) (tangent of the angular radius): pi r^2 = fraction x image_area
    return RADIUS * math.sqrt(1 + math.pi / (fraction * image_area))


def write_scene(path, vdb_name, width, height, distance):
    e = [COLOUR[i] * RHO_MAX for i in range(3)]
    scene = {
        "comment": "tools/bench_peers: VTK colour c = %s, opacity(s) = s, unit distance %g m" % (list(COLOUR), 1 / RHO_MAX),
        "image": {"width": width, "height": height, "background": [0, 0, 0]},
        "camera": camera_at(distance),
        "volumes": [{"file": vdb_name, "grid": "density",
                     "emission": [[0, [0, 0, 0]], [1, e]],
                     "absorption": [[0, 0], [1, RHO_MAX]]}],
    }
    with open(path, "w") as f:
        json.dump(scene, f, indent=1)


# ---------------------------------------------------------------------------------------------- images

def read_exr(path):
    import OpenEXR
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGBA" in ch:
            return np.array(ch["RGBA"].pixels, dtype=np.float64)
        return np.stack([np.array(ch[c].pixels, dtype=np.float64) for c in "RGBA"], axis=-1)


def write_png(path, rgb):
    """Linear radiance in [0, 1] as 8 bits, no tone map (what VTK's window shows)."""
    import vtk
    from vtkmodules.util import numpy_support as ns
    h, w = rgb.shape[:2]
    q = np.clip(np.rint(rgb[::-1, :, :3] * 255), 0, 255).astype(np.uint8).reshape(-1, 3)
    img = vtk.vtkImageData()
    img.SetDimensions(w, h, 1)
    img.GetPointData().SetScalars(ns.numpy_to_vtk(q, deep=1, array_type=vtk.VTK_UNSIGNED_CHAR))
    wr = vtk.vtkPNGWriter()
    wr.SetFileName(path)
    wr.SetInputData(img)
    wr.Write()


def errors(img, ref):
    """img, ref: (h, w, >=3) linear radiance; ref has alpha in channel 3."""
    x, r = img[..., :3], ref[..., :3]
    d = x - r
    covered = ref[..., 3] >= 0.01
    rs = r.sum(-1)
    rel = np.abs(d).sum(-1)[covered] / np.maximum(rs[covered], 1e-12)
    return {"mean_rel": float(rel.mean()) if rel.size else float("nan"),
            "mean_ratio": float(x.sum() / max(r.sum(), 1e-30)),
            "max_abs": float(np.abs(d).max()), "rms": float(np.sqrt((d * d).mean())),
            "coverage": float(covered.mean())}


# ---------------------------------------------------------------------------------------------- nebel

def run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if p.returncode != 0:
        sys.exit("bench_peers: %s failed (%d):\n%s%s" % (" ".join(cmd), p.returncode, p.stdout, p.stderr))
    return p


def nebel_reference(nebel, scene, out):
    t0 = time.perf_counter()
    p = run([nebel, "reference", scene, "-o", out, "-v"])
    m = re.search(r"(\d+) cells, (\d+) tets, (\d+) vertices", p.stderr)
    if not m:
        sys.exit("bench_peers: no mesh counts in `nebel reference -v`:\n" + p.stderr)
    return {"cells": int(m[1]), "tets": int(m[2]), "vertices": int(m[3]), "seconds": time.perf_counter() - t0}


def nebel_render(nebel, scene, prim, frames, orbit, out_dir, tag):
    """Frame 1 alone (its image is the error's), then 1 + frames; the time a frame after the first.
    `prim`: a quality.primitive value, optionally with quality keys: "bricks+brick_lod=0.5+brick_size=16"."""
    name, *keys = prim.split("+")
    common = ["--quiet", "--set", f"quality.primitive={name}"]
    for k in keys:
        common += ["--set", f"quality.{k}"]
    img = os.path.join(out_dir, f"{tag}.exr")
    s1, sn = os.path.join(out_dir, f"{tag}-1.json"), os.path.join(out_dir, f"{tag}-n.json")
    run([nebel, "render", scene, "-o", img, "--frames", "1", "--stats", s1] + common)
    run([nebel, "render", scene, "-o", os.path.join(out_dir, f"{tag}-last.exr"), "--frames", str(frames + 1),
         "--orbit", str(orbit), "--stats", sn] + common)
    j1, jn = json.load(open(s1)), json.load(open(sn))
    after = ((frames + 1) * jn["frame_ms"] - j1["frame_ms"]) / frames
    return {"frame_s": after / 1e3, "first_s": j1["frame_ms"] / 1e3, "all_frames_s": jn["frame_ms"] / 1e3,
            "setup_s": jn["setup_ms"] / 1e3, "mesh_tets": jn["mesh_tets"], "device": jn["device"],
            "image": img, "last": os.path.join(out_dir, f"{tag}-last.exr")}


# ---------------------------------------------------------------------------------------------- VTK

XVFB = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24"]


def vtk_subprocess(job_path):
    p = run(XVFB + [sys.executable, os.path.abspath(__file__), "--vtk-worker", job_path])
    return p.stdout


def vtk_window(width, height, msaa):
    import vtk
    rw = vtk.vtkRenderWindow()
    rw.SetSize(width, height)
    rw.SetMultiSamples(msaa)
    rw.SetOffScreenRendering(1)
    ren = vtk.vtkRenderer()
    ren.SetBackground(0, 0, 0)
    rw.AddRenderer(ren)
    return rw, ren


def vtk_gl_renderer(rw):
    cap = rw.ReportCapabilities()
    get = lambda key: next((l.split(":", 1)[1].strip() for l in cap.splitlines() if l.startswith(key)), "?")
    return "%s, OpenGL %s" % (get("OpenGL renderer string"), get("OpenGL version string"))


def vtk_grid(points, values, tets):
    import vtk
    from vtkmodules.util import numpy_support as ns
    pts = vtk.vtkPoints()
    pts.SetData(ns.numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float32), deep=1))
    conn = ns.numpy_to_vtkIdTypeArray(np.ascontiguousarray(tets.reshape(-1), dtype=np.int64), deep=1)
    offs = ns.numpy_to_vtkIdTypeArray(np.arange(0, 4 * len(tets) + 1, 4, dtype=np.int64), deep=1)
    cells = vtk.vtkCellArray()
    cells.SetData(offs, conn)
    ug = vtk.vtkUnstructuredGrid()
    ug.SetPoints(pts)
    ug.SetCells(vtk.VTK_TETRA, cells)
    sc = ns.numpy_to_vtk(np.ascontiguousarray(values, dtype=np.float32), deep=1)
    sc.SetName("density")
    ug.GetPointData().SetScalars(sc)
    return ug


def vtk_volume(ug, colour_points, opacity_points, unit_distance):
    """colour_points: [(s, (r, g, b))], opacity_points: [(s, a)] (piecewise linear, as VTK's)."""
    import vtk
    ctf = vtk.vtkColorTransferFunction()
    for s, c in colour_points:
        ctf.AddRGBPoint(s, *c)
    otf = vtk.vtkPiecewiseFunction()
    for s, a in opacity_points:
        otf.AddPoint(s, a)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    prop.SetScalarOpacityUnitDistance(unit_distance)
    prop.ShadeOff()
    mapper = vtk.vtkProjectedTetrahedraMapper()
    mapper.SetInputData(ug)
    vol = vtk.vtkVolume()
    vol.SetMapper(mapper)
    vol.SetProperty(prop)
    return vol, mapper


def vtk_camera(cam, c):
    cam.SetPosition(*c["position"])
    cam.SetFocalPoint(*c["look_at"])
    cam.SetViewUp(*c["up"])
    cam.SetViewAngle(c["fov_y_deg"])  # vertical, degrees (UseHorizontalViewAngle off)
    cam.SetClippingRange(c["near"], c["far"])


def vtk_grab(rw):
    """The window as float RGBA in [0, 1], row 0 at the top (as nebel's images)."""
    import vtk
    from vtkmodules.util import numpy_support as ns
    f = vtk.vtkWindowToImageFilter()
    f.SetInput(rw)
    f.SetInputBufferTypeToRGBA()
    f.ReadFrontBufferOff()
    f.ShouldRerenderOff()
    f.Update()
    im = f.GetOutput()
    w, h, _ = im.GetDimensions()
    a = ns.vtk_to_numpy(im.GetPointData().GetScalars()).reshape(h, w, -1)
    assert a.dtype == np.uint8
    return a[::-1].astype(np.float64) / 255.0


def vtk_bench(job):
    import vtk
    m = np.load(job["mesh"])
    ug = vtk_grid(m["points"], m["values"], m["tets"])
    vol, mapper = vtk_volume(ug, [(0.0, COLOUR), (1.0, COLOUR)], [(0.0, 0.0), (1.0, 1.0)], 1.0 / RHO_MAX)
    rw, ren = vtk_window(job["width"], job["height"], job["msaa"])
    ren.AddVolume(vol)
    cam = vtk.vtkCamera()
    vtk_camera(cam, job["camera"])
    ren.SetActiveCamera(cam)
    # VTK's first Render() can leave the projected tetrahedra out of the image (it does in --vtk-model's slab
    # scenes: an empty window; from the second on they show), so the start view is rendered twice: the first
    # Render() is the "first frame" (set-up: scalars to colours, shaders, the float framebuffer), the second
    # gives the image, and the orbit's frames after it are timed, the same cameras as nebel's timed frames.
    t0 = time.perf_counter()
    rw.Render()
    rw.WaitForCompletion()
    setup_frame = time.perf_counter() - t0
    setup_empty = bool(vtk_grab(rw)[..., :3].max() == 0)
    times = []  # [0]: the start view again (not in the mean); then the orbit's frames
    first = None
    for frame in range(job["frames"] + 1):
        if frame > 0:
            cam.Azimuth(job["orbit"])
        t0 = time.perf_counter()
        rw.Render()
        rw.WaitForCompletion()
        times.append(time.perf_counter() - t0)
        if frame == 0:
            first = vtk_grab(rw)
    clip = cam.GetClippingRange()
    last = vtk_grab(rw)
    np.save(job["first"], first)
    np.save(job["last"], last)
    out = {"gl": vtk_gl_renderer(rw), "vtk": vtk.vtkVersion.GetVTKVersion(), "times": times,
           "setup_frame": setup_frame, "setup_frame_empty": setup_empty,
           "clipping": list(clip), "position_last": list(cam.GetPosition()),
           "tets": ug.GetNumberOfCells(), "points": ug.GetNumberOfPoints(), "msaa": rw.GetMultiSamples()}
    with open(job["result"], "w") as f:
        json.dump(out, f)


# ---------------------------------------------------------------------------------------------- VTK's model

def kuhn_box(n, lo, hi):
    """Kuhn tets over a box of n = (nx, ny, nz) cells: points, tets, and each point's lattice index."""
    n = np.array(n)
    ijk = np.argwhere(np.ones(tuple(n + 1), dtype=bool))
    index = np.arange(len(ijk)).reshape(tuple(n + 1))
    pts = np.array(lo) + ijk / n * (np.array(hi) - np.array(lo))
    cells = np.argwhere(np.ones(tuple(n), dtype=bool))
    corners = np.stack([index[tuple((cells + [k & 1, (k >> 1) & 1, (k >> 2) & 1]).T)] for k in range(8)], axis=1)
    return pts, corners[:, kuhn_corners()].reshape(-1, 4)


def vtk_model(job):
    """Uniform and graded slabs seen along their normal through the centre pixel: VTK's 8-bit pixel against
    the emission-absorption closed forms. Writes the rows to job['result']."""
    import vtk
    q = lambda a: math.floor(a * 255.9999) / 255  # MapScalarsToColors: 8 bits, truncated
    rows = []

    def render(points, values, tets, colours, opacities, unit, bg, L, parallel=False, size=33):
        ug = vtk_grid(points, values, tets)
        vol, _ = vtk_volume(ug, colours, opacities, unit)
        rw, ren = vtk_window(size, size, 0)
        ren.SetBackground(*bg)
        ren.AddVolume(vol)
        cam = vtk.vtkCamera()
        vtk_camera(cam, {"position": [0, 0, L + 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 8,
                         "near": 0.5, "far": 20})
        if parallel:
            cam.ParallelProjectionOn()
            cam.SetParallelScale(0.2)
        ren.SetActiveCamera(cam)
        for _ in range(2):  # the first Render() draws no projected tetrahedra (vtk_bench)
            rw.Render()
            rw.WaitForCompletion()
        px = vtk_grab(rw)[size // 2, size // 2, :3]
        gl = vtk_gl_renderer(rw)
        rw.Finalize()
        return px, gl

    def slab(layers, L, lateral=3):
        # The box's x, y off-centre so the centre ray crosses no tet edge; z in [0, L], front face at z = L.
        return kuhn_box((lateral, lateral, layers), (-0.43, -0.41, 0.0), (0.57, 0.59, L))

    def case(name, expect, px, note=""):
        expect = np.array(expect, dtype=np.float64)
        rows.append({"case": name, "vtk": [round(float(v) * 255, 1) for v in px],
                     "closed_form": [round(float(v) * 255, 2) for v in expect],
                     "diff_levels": [round(float(a - b) * 255, 2) for a, b in zip(px, expect)], "note": note})

    c = np.array(COLOUR)
    # 1. Uniform s = 0.5, opacity(s) = s, unit distance 1 m, L = 1 m: extinction a / d = 0.5 per metre?
    for layers, parallel in ((1, True), (4, True), (1, False), (4, False)):
        L = 1.0
        pts, tets = slab(layers, L)
        px, gl = render(pts, np.full(len(pts), 0.5), tets, [(0, COLOUR), (1, COLOUR)], [(0, 0), (1, 1)], 1.0,
                        (0, 0, 0), L, parallel)
        proj = "parallel" if parallel else "perspective"
        case(f"uniform a = 0.5, d = 1 m, L = 1 m, {layers} layer(s), {proj}: c (1 - exp(-a L / d))",
             c * (1 - math.exp(-q(0.5) * L)), px,
             "a in 8 bits: %.4f; 1 - (1 - a)^(L/d) (the ray-cast mappers' opacity) would be %s" %
             (q(0.5), [round(v * 255, 1) for v in c * 0.5]))
        if layers == 1 and parallel:
            rows[-1]["gl"] = gl
    # 2. Transmittance alone: a black medium over a white background.
    pts, tets = slab(2, 1.0)
    px, _ = render(pts, np.full(len(pts), 0.5), tets, [(0, (0, 0, 0)), (1, (0, 0, 0))], [(0, 0), (1, 1)], 0.5,
                   (1, 1, 1), 1.0, True)
    case("black medium, white background, a = 0.5, d = 0.5 m, L = 1 m: exp(-a L / d)",
         [math.exp(-q(0.5) * 1.0 / 0.5)] * 3, px)
    # 3. Opacity graded along the ray: s from 0 (front) to 1 (back), opacity(s) = s, d = 1 m, L = 2 m:
    # optical depth = mean a x L / d (exact for a linear a), radiance c (1 - exp(-tau)).
    L = 2.0
    pts, tets = slab(4, L)
    s = 1 - pts[:, 2] / L
    px, _ = render(pts, s, tets, [(0, COLOUR), (1, COLOUR)], [(0, 0), (1, 1)], 1.0, (0, 0, 0), L, True)
    tau = sum(q(v) for v in (0, 0.25, 0.5, 0.75, 1.0)) / 5 * L  # 8-bit a at the 5 vertex layers, ~linear between
    case("graded a = 0 (front) .. 1 (back), d = 1 m, L = 2 m, 4 layers: c (1 - exp(-mean a L / d))",
         c * (1 - math.exp(-tau)), px, "front value alone: %s, back alone: %s" %
         ([0.0] * 3, [round(v * 255, 1) for v in c * (1 - math.exp(-L))]))
    # 4. Colour graded along the ray, uniform a = 0.5, d = 0.5 m (rho = 1 per metre), L = 1 m: the exact
    # integral of c(t) rho exp(-rho t) against VTK's per-tet mean colour.
    for layers in (1, 8):
        L = 1.0
        pts, tets = slab(layers, L)
        s = 1 - pts[:, 2] / L  # colour 0 at the front, white at the back
        px, _ = render(pts, s, tets, [(0, (0, 0, 0)), (1, (1, 1, 1))], [(0, 0.5), (1, 0.5)], 0.5, (0, 0, 0), L, True)
        rho = q(0.5) / 0.5
        exact = (1 - math.exp(-rho * L) * (1 + rho * L)) / (rho * L)
        # VTK's model on this ray: segments between the Kuhn planes and layer faces, each with its mean colour.
        x0, y0 = (0 + 0.43) * 3, (0 + 0.41) * 3
        ux, uy = x0 - math.floor(x0), y0 - math.floor(y0)
        cuts = sorted({0.0, 1.0, ux, uy})
        z = sorted({(k + u) / layers * L for k in range(layers) for u in cuts})
        I, T = 0.0, 1.0
        for zb, za in zip(z[::-1][:-1], z[::-1][1:]):  # from the front face z = L
            tm = 1 - 0.5 * (za + zb) / L  # distance from the front / L at the segment's middle
            a = 1 - math.exp(-rho * (zb - za))
            I += T * tm * a
            T *= 1 - a
        case(f"graded colour 0 (front) .. 1 (back), a = 0.5, d = 0.5 m, L = 1 m, {layers} layer(s): exact "
             "integral of c(t) rho exp(-rho t)", [exact] * 3, px,
             "VTK's model (each tet segment: its mean colour x (1 - exp(-rho l))): %.1f" % (I * 255))
    # 5. Small opacities: a = 0.01, d = 0.01 m (rho = 1 per metre), L = 1 m: 8 bits truncate a to 2/255.
    pts, tets = slab(2, 1.0)
    px, _ = render(pts, np.full(len(pts), 1.0), tets, [(0, COLOUR), (1, COLOUR)], [(0, 0.01), (1, 0.01)], 0.01,
                   (0, 0, 0), 1.0, True)
    case("uniform a = 0.01, d = 0.01 m, L = 1 m: c (1 - exp(-a L / d)) with a unquantised", c * (1 - math.exp(-1.0)),
         px, "with a in 8 bits (%.5f): %s" % (q(0.01), [round(v * 255, 1) for v in c * (1 - math.exp(-q(0.01) / 0.01))]))
    with open(job["result"], "w") as f:
        json.dump(rows, f, indent=1)


# ---------------------------------------------------------------------------------------------- driver

def wait_for_quiet(limit, max_wait):
    t0 = time.time()
    while True:
        load = load_average()
        if load[0] < limit:
            return load, time.time() - t0
        if time.time() - t0 >= max_wait:
            log("bench_peers: the 1-minute load is %.2f after waiting %.0f s: the figures are from a loaded machine"
                % (load[0], time.time() - t0))
            return load, time.time() - t0
        time.sleep(20)


def fmt_row(cols, widths):
    return "| " + " | ".join(str(c).ljust(w) for c, w in zip(cols, widths)) + " |"


def markdown(rows):
    head = ["cloud", "tets", "distance", "covered", "renderer", "s/frame", "first frame s", "VTK / this",
            "mean rel err", "mean ratio", "max abs", "rms"]
    out = [head, ["---"] * len(head)]
    for r in rows:
        t = lambda k, f: (f % r[k]) if r.get(k) not in (None, "") else ""
        out.append([f"{r['size']}^3", f"{r['tets']:,}", f"{r['distance_m']:.2f} m", f"{r['coverage'] * 100:.0f}%",
                    r["renderer"], t("frame_s", "%.3f"), t("first_s", "%.3f"), t("vtk_over", "%.2fx"),
                    t("mean_rel", "%.2g"), t("mean_ratio", "%.4f"), t("max_abs", "%.2g"), t("rms", "%.2g")])
    widths = [max(len(str(row[i])) for row in out) for i in range(len(head))]
    return "\n".join(fmt_row(row, widths) for row in out)


def summary(rows):
    """Two compact tables (speed; error) with one row per cloud and distance."""
    g = {}
    for r in rows:
        g.setdefault((int(r["size"]), float(r["distance_m"])), {})[r["renderer"]] = r
    prims = [k for k in next(iter(g.values())) if k.startswith("nebel")] if g else []
    speed = [["cloud", "tets", "camera", "covered", "VTK PT s/frame"] +
             sum([[f"{p} s/frame", "VTK / " + p.split()[1]] for p in prims], [])]
    err = [["cloud", "camera"] + [f"{k}: mean rel, mean ratio, max, rms" for k in ["VTK PT"] + prims +
                                  ["reference in 8 bits"]]]
    e = lambda r: "%.2g, %.4f, %.2g, %.2g" % (float(r["mean_rel"]), float(r["mean_ratio"]), float(r["max_abs"]),
                                              float(r["rms"]))
    for (n, d), by in sorted(g.items()):
        v = by["VTK PT"]
        speed.append([f"{n}^3", f"{int(v['tets']):,}", f"{d:.2f} m", f"{float(v['coverage']) * 100:.0f}%",
                      "%.3f" % float(v["frame_s"])] +
                     sum([["%.3f" % float(by[p]["frame_s"]), "%.2fx" % float(by[p]["vtk_over"])] for p in prims], []))
        err.append([f"{n}^3", f"{d:.2f} m"] + [e(by[k]) for k in ["VTK PT"] + prims + ["reference in 8 bits"]])
    out = []
    for t in (speed, err):
        t.insert(1, ["---"] * len(t[0]))
        widths = [max(len(str(row[i])) for row in t) for i in range(len(t[0]))]
        out.append("\n".join(fmt_row(row, widths) for row in t))
    return "\n\n".join(out)


def main():
    ap = argparse.ArgumentParser(description="nebel against VTK's projected tetrahedra (see the module docstring)")
    ap.add_argument("--sizes", default="32,48,64,96,128", help="cloud sizes n (n^3 voxels), comma-separated")
    ap.add_argument("--distances", default="fill,quarter",
                    help="camera distances from the cloud's centre: metres, 'fill' (%.1f m) or 'quarter' (the "
                         "cloud's disc a quarter of the image)" % FILL_DISTANCE)
    ap.add_argument("--frames", type=int, default=4, help="timed frames after the first (default 4)")
    ap.add_argument("--orbit", type=float, default=45.0, help="degrees a frame (default 45)")
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--height", type=int, default=512)
    ap.add_argument("--primitives", default="bricks,cells",
                    help="nebel quality.primitive values, each optionally with quality keys after + "
                         "(bricks+brick_lod=0.5; bricks: the default)")
    ap.add_argument("--msaa", type=int, default=0, help="VTK window multisamples (VTK's default is 4; nebel has none)")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "bench_peers"), help="work and output folder")
    ap.add_argument("--nebel", default=os.environ.get("NEBEL", os.path.join(ROOT, "build", "nebel")))
    ap.add_argument("--quick", action="store_true", help="32^3, the fill distance, 2 frames: a check that it works")
    ap.add_argument("--wait-load", type=float, default=0.0, metavar="LOAD",
                    help="first wait (up to --wait-max s) for the 1-minute load average to fall below LOAD")
    ap.add_argument("--wait-max", type=float, default=1200.0)
    ap.add_argument("--vtk-model", action="store_true", help="only measure VTK's optical model on slabs")
    ap.add_argument("--tables", metavar="CSV", help="only print the tables of an earlier run's bench_peers.csv")
    ap.add_argument("--vtk-worker", help=argparse.SUPPRESS)
    ap.add_argument("--vtk-model-worker", help=argparse.SUPPRESS)
    a = ap.parse_args()

    if a.vtk_worker:
        return vtk_bench(json.load(open(a.vtk_worker)))
    if a.vtk_model_worker:
        return vtk_model(json.load(open(a.vtk_model_worker)))
    if a.tables:
        rows = list(csv.DictReader(open(a.tables)))
        for r in rows:
            for k in ("size", "tets"):
                r[k] = int(r[k])
            for k in ("distance_m", "coverage"):
                r[k] = float(r[k])
            for k in ("frame_s", "first_s", "vtk_over", "mean_rel", "mean_ratio", "max_abs", "rms"):
                r[k] = float(r[k]) if r[k] != "" else ""
        log(summary(rows) + "\n\n" + markdown(rows))
        return 0
    os.makedirs(a.out, exist_ok=True)
    if a.vtk_model:
        job = {"result": os.path.join(a.out, "vtk_model.json")}
        json.dump(job, open(os.path.join(a.out, "vtk_model_job.json"), "w"))
        run(XVFB + [sys.executable, os.path.abspath(__file__), "--vtk-model-worker",
                    os.path.join(a.out, "vtk_model_job.json")])
        rows = json.load(open(job["result"]))
        log("VTK's projected tetrahedra, centre pixel in 8-bit levels (R, G, B) against the closed form:")
        for r in rows:
            log("- %s\n    VTK %s, closed form %s, VTK - closed form %s%s%s" % (
                r["case"], r["vtk"], r["closed_form"], r["diff_levels"], ("; " + r["note"]) if r["note"] else "",
                ("\n    (" + r["gl"] + ")") if "gl" in r else ""))
        return 0

    if a.quick:
        a.sizes, a.distances, a.frames = "32", "fill", 2
    if a.frames < 1:
        sys.exit("bench_peers: --frames must be at least 1")
    if not os.access(a.nebel, os.X_OK):
        sys.exit(f"bench_peers: {a.nebel} is not built (tools/setup)")
    sizes = [int(s) for s in a.sizes.split(",")]
    distances = []
    for d in a.distances.split(","):
        distances.append(FILL_DISTANCE if d == "fill" else quarter_distance(a.width, a.height) if d == "quarter" else float(d))
    prims = a.primitives.split(",")
    waited = None
    if a.wait_load > 0:
        load, waited = wait_for_quiet(a.wait_load, a.wait_max)
    load_before = load_average()
    log("bench_peers: load average before %.2f %.2f %.2f%s" % (load_before + (
        (" (after waiting %.0f s for < %.1f)" % (waited, a.wait_load)) if waited is not None else "",)))
    rows = []
    info = {}
    for n in sizes:
        vdb_name = f"blob{n}.vdb"
        vdb_path = os.path.join(a.out, vdb_name)
        write_blob(vdb_path, n)
        mesh = lattice_mesh(vdb_path)
        mesh_path = os.path.join(a.out, f"blob{n}_mesh.npz")
        np.savez(mesh_path, points=mesh["points"], values=mesh["values"], tets=mesh["tets"])
        for dist in distances:
            tag = f"blob{n}_d{dist:.2f}"
            scene = os.path.join(a.out, tag + ".json")
            write_scene(scene, vdb_name, a.width, a.height, dist)
            ref_path = os.path.join(a.out, tag + "_reference.exr")
            refinfo = nebel_reference(a.nebel, scene, ref_path)
            counts = (mesh["cells"], len(mesh["tets"]), len(mesh["points"]))
            if counts != (refinfo["cells"], refinfo["tets"], refinfo["vertices"]):
                sys.exit("bench_peers: %s: this mesh has %d cells, %d tets, %d vertices; nebel's %d, %d, %d" % (
                    (vdb_name,) + counts + (refinfo["cells"], refinfo["tets"], refinfo["vertices"])))
            ref = read_exr(ref_path)
            write_png(os.path.join(a.out, tag + "_reference.png"), ref)
            base = {"size": n, "tets": len(mesh["tets"]), "distance_m": dist, "width": a.width, "height": a.height,
                    "frames": a.frames, "orbit_deg": a.orbit}
            log(f"\n{n}^3: {counts[0]:,} cells, {counts[1]:,} tets, {counts[2]:,} vertices (VTK's mesh = nebel's); "
                f"camera {dist:.2f} m; reference {refinfo['seconds']:.1f} s")
            # VTK
            job = {"mesh": mesh_path, "width": a.width, "height": a.height, "msaa": a.msaa, "frames": a.frames,
                   "orbit": a.orbit, "camera": camera_at(dist), "first": os.path.join(a.out, tag + "_vtk.npy"),
                   "last": os.path.join(a.out, tag + "_vtk_last.npy"), "result": os.path.join(a.out, tag + "_vtk.json")}
            job_path = os.path.join(a.out, tag + "_vtk_job.json")
            json.dump(job, open(job_path, "w"))
            vtk_subprocess(job_path)
            vr = json.load(open(job["result"]))
            if vr["tets"] != counts[1] or vr["points"] != counts[2]:
                sys.exit("bench_peers: VTK's grid has %d tets, %d points" % (vr["tets"], vr["points"]))
            if abs(vr["clipping"][0] - NEAR) > 1e-9 or abs(vr["clipping"][1] - FAR) > 1e-9:
                sys.exit("bench_peers: VTK changed the clipping range to %s" % vr["clipping"])
            # nebel's last camera (Camera::orbit: position turned about look_at, right-handed about up = +y).
            t = math.radians(a.orbit * a.frames)
            nebel_last = np.array(CENTRE) + dist * np.array([math.sin(t), 0.0, math.cos(t)])
            if np.abs(np.array(vr["position_last"]) - nebel_last).max() > 1e-6 * dist:
                sys.exit("bench_peers: VTK's last camera is at %s, nebel's at %s" % (vr["position_last"], nebel_last))
            info["gl"], info["vtk"], info["msaa"] = vr["gl"], vr["vtk"], vr["msaa"]
            vimg = np.load(job["first"])
            write_png(os.path.join(a.out, tag + "_vtk.png"), vimg)
            vtk_s = float(np.mean(vr["times"][1:])) if len(vr["times"]) > 1 else vr["times"][0]
            e = errors(vimg, ref)
            rows.append(dict(base, renderer="VTK PT", frame_s=vtk_s, first_s=vr["setup_frame"], vtk_over=1.0, **e))
            log("  VTK PT %s: %.3f s a frame (first %.3f s%s, the start view again %.3f s), mean rel %.3g, "
                "mean ratio %.4f, max %.3g, rms %.3g" % (
                    vr["vtk"], vtk_s, vr["setup_frame"], ": an empty image" if vr["setup_frame_empty"] else "",
                    vr["times"][0], e["mean_rel"], e["mean_ratio"], e["max_abs"], e["rms"]))
            # nebel
            for prim in prims:
                nr = nebel_render(a.nebel, scene, prim, a.frames, a.orbit, a.out, f"{tag}_nebel_{prim}")
                if nr["mesh_tets"] != counts[1]:
                    sys.exit("bench_peers: nebel drew a mesh of %d tets" % nr["mesh_tets"])
                info["device"] = nr["device"]
                img = read_exr(nr["image"])
                write_png(os.path.join(a.out, f"{tag}_nebel_{prim}.png"), img)
                e = errors(img, ref)
                name = f"nebel {prim}" + (" (default)" if prim == "tets" else "")
                rows.append(dict(base, renderer=name, frame_s=nr["frame_s"], first_s=nr["first_s"],
                                 vtk_over=vtk_s / nr["frame_s"], setup_s=nr["setup_s"],
                                 all_frames_s=nr["all_frames_s"], **e))
                # The orbit's last frame, VTK's against nebel's: the same view if the orbits agree.
                last = errors(np.load(job["last"]), read_exr(nr["last"]))
                log("  %s: %.3f s a frame (first %.3f s; VTK / nebel %.2fx), mean rel %.3g, mean ratio %.4f, max %.3g, "
                    "rms %.3g; last frame against VTK's: mean rel %.3g" % (
                        name, nr["frame_s"], nr["first_s"], vtk_s / nr["frame_s"], e["mean_rel"], e["mean_ratio"],
                        e["max_abs"], e["rms"], last["mean_rel"]))
            q8 = np.concatenate([np.rint(ref[..., :3] * 255) / 255, ref[..., 3:]], axis=-1)
            rows.append(dict(base, renderer="reference in 8 bits", frame_s="", first_s="", vtk_over="", **errors(q8, ref)))
        os.remove(mesh_path)  # 250 MB at 128^3
    load_after = load_average()
    machine = ("load average before %.2f %.2f %.2f, after %.2f %.2f %.2f (1, 5, 15 minutes)"
               % (load_before + load_after))
    header = ("nebel on %s; VTK %s (vtkProjectedTetrahedraMapper, %s, %d multisamples) under xvfb-run; "
              "%dx%d, fov %.0f deg, %d frames after the first, orbit %g deg a frame; %s"
              % (info.get("device", "?"), info.get("vtk", "?"), info.get("gl", "?"), info.get("msaa", 0),
                 a.width, a.height, FOV_Y, a.frames, a.orbit, machine))
    table = summary(rows) + "\n\n" + markdown(rows)
    fields = ["size", "tets", "distance_m", "coverage", "renderer", "frame_s", "first_s", "vtk_over", "mean_rel",
              "mean_ratio", "max_abs", "rms", "setup_s", "all_frames_s", "width", "height", "frames", "orbit_deg"]
    with open(os.path.join(a.out, "bench_peers.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    with open(os.path.join(a.out, "bench_peers.md"), "w") as f:
        f.write(header + "\n\n" + table + "\n")
    log("\n" + header + "\n\n" + table)
    log("\nbench_peers: %s/bench_peers.csv and .md, images *.png beside" % a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
