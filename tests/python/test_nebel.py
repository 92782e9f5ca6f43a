"""nebel from Python (step 14): the module against the command line, the reference and itself.

Run by tools/test (ctest: PYTHONPATH=build/python, NEBEL_VALIDATION=1, NEBEL_BINARY); every Renderer
here runs with the Khronos validation layer and fails on any message (Renderer.render raises it)."""
import json
import os
import subprocess
import threading

import numpy as np
import pytest

import nebel

NEBEL = os.environ.get("NEBEL_BINARY", "build/nebel")
SOURCE = os.environ.get("NEBEL_SOURCE_DIR", ".")


def blob(n=16, centre=(8.0, 8.0, 8.0), width=12.0):
    """A Gaussian blob, density[z, y, x]."""
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    cx, cy, cz = centre
    return np.exp(-((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / width)


EMISSIVE = {"emission": [[0, [0, 0, 0]], [1, [2.0, 1.5, 1.0]]], "extinction": [[0, 0], [1, 3.0]]}


def blob_scene(density, axes="zyx", width=32, height=24):
    s = nebel.Scene.from_dict({"image": {"width": width, "height": height},
                               "camera": {"position": [0.8, 0.8, 4.0], "look_at": [0.8, 0.8, 0.8]}})
    s.add_volume(nebel.Volume.from_numpy(density, voxel_size=0.1, axes=axes), **EMISSIVE)
    return s


def test_scene_load_set_and_errors(tmp_path):
    s = nebel.Scene.load(os.path.join(SOURCE, "scenes", "default.json"))
    assert (s.width, s.height, s.volume_count) == (512, 384, 1)
    s.set("image.width", 64)
    assert s.width == 64
    with pytest.raises(nebel.SceneError) as e:
        s.set("volumes.0.method", "fancy")
    assert e.value.key == "volumes.0.method" and "fancy" in str(e.value)
    assert s.width == 64  # unchanged by the failed set
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "image": {"width": 8},\n  "camera": {"fov_y_deg": 400}\n}\n')
    with pytest.raises(nebel.SceneError) as e:
        nebel.Scene.load(str(bad))
    assert (e.value.file, e.value.line, e.value.key) == (str(bad), 3, "camera.fov_y_deg")
    assert e.value.column > 0
    with pytest.raises(nebel.SceneError) as e:
        nebel.Scene.from_dict({"imgae": {}})
    assert "did you mean 'image'" in str(e.value)
    assert isinstance(e.value, nebel.Error)


# numpy's C order is density[z, y, x] ("zyx", the default); "xyz" reads density[x, y, z]. The same
# voxels either way give the same image bit for bit; the other order on an asymmetric blob does not.
def test_axes_order_is_explicit():
    d = blob(centre=(11.0, 6.0, 8.0))  # off centre in x and y
    zyx = nebel.Renderer(blob_scene(d)).render()
    xyz = nebel.Renderer(blob_scene(np.ascontiguousarray(d.transpose(2, 1, 0)), axes="xyz")).render()
    assert np.array_equal(zyx, xyz)
    wrong = nebel.Renderer(blob_scene(d, axes="xyz")).render()
    assert np.abs(wrong - zyx).max() > 0.05
    # the blob is at x = 1.1 m, right of the camera's axis (x = 0.8): the right half is brighter
    assert zyx[:, 16:, 0].sum() > 1.5 * zyx[:, :16, 0].sum()


def test_render_equals_the_exr_nebel_render_writes(tmp_path):
    scene = {"image": {"width": 40, "height": 30}, "sky": {}, "sun": {"direction": [0.3, 1, 0.2]},
             "camera": {"position": [0, 600, 2400], "look_at": [0, 500, 0], "far": 20000},
             "volumes": [{"procedural": {"type": "cumulus", "size": 24}, "optics": "cloud", "extinction": 0.05}]}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scene))
    out = tmp_path / "o.exr"
    subprocess.run([NEBEL, "render", str(path), "-o", str(out), "--quiet"], check=True)
    exr = nebel.read_exr(str(out))
    r = nebel.Renderer(nebel.Scene.load(str(path)))
    img = r.render()
    assert img.shape == (30, 40, 4) and img.dtype == np.float32
    for c, name in enumerate("RGBA"):
        assert np.array_equal(img[..., c], exr[name]), name
    assert img[..., 0].max() > 0.05  # the cloud is there
    # Reused: the same frame again, and another camera is another image.
    assert np.array_equal(r.render(), img)
    other = r.render(camera={"position": [2400, 600, 0], "look_at": [0, 500, 0]})
    assert np.abs(other - img).max() > 0.01
    st = r.stats
    for key in ("device", "frame_ms", "passes", "tets", "validation"):
        assert key in st
    assert st["validation"] is True and st["frames"] == 3


def test_reference_and_bench_agree():
    s = blob_scene(blob())
    img = nebel.Renderer(s).render()
    ref = nebel.reference(s)
    assert ref.shape == img.shape
    assert np.abs(img[..., :3] - ref[..., :3]).max() < 2 / 255  # the default quality's budget
    assert ref[..., 0].max() > 0.3
    rows = nebel.bench(s)
    names = [r["setting"] for r in rows]
    assert names[0] == "default" and "method=exact" in names
    assert rows[0]["max_err"] < 2 / 255 and rows[0]["reference"] == "cpu" and rows[0]["frame_ms"] > 0


def test_layers_recombine():
    s = nebel.Scene.from_dict({"image": {"width": 32, "height": 24}, "sky": {}, "ground": {"height": -0.5},
                               "camera": {"position": [0.8, 1.5, 4.0], "look_at": [0.8, 0.6, 0.8]}})
    s.add_volume(nebel.Volume.from_numpy(blob(), voxel_size=0.1), **EMISSIVE)
    r = nebel.Renderer(s)
    img = r.render()
    L = r.layers()
    assert np.array_equal(L["beauty"], img)
    v, surf = L["volumes"], L["surfaces"]
    rec = v[..., :3] + (1 - v[..., 3:4]) * (L["fog"][..., :3] + (1 - L["fog"][..., 3:4]) *
                                            (L["haze"] + (1 - L["haze_alpha"]) * surf[..., :3]))
    assert np.abs(rec - img[..., :3]).max() < 1e-5
    assert L["depth"].shape == (24, 32) and np.isfinite(L["depth"]).all()


def test_bad_arrays_are_exceptions():
    with pytest.raises(TypeError):
        nebel.Volume.from_numpy(np.zeros((4, 4, 4), dtype=np.int32))
    with pytest.raises(TypeError, match="numpy array"):
        nebel.Volume.from_numpy([[[1.0]]])
    with pytest.raises(ValueError, match="3-D"):
        nebel.Volume.from_numpy(np.array(1.0, dtype=np.float32))  # 0-d
    with pytest.raises(ValueError):
        nebel.Volume.from_numpy(np.zeros((4, 4)))
    nan = np.zeros((4, 4, 4))
    nan[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match=r"density\[1, 2, 3\] is NaN"):
        nebel.Volume.from_numpy(nan)
    with pytest.raises(ValueError):
        nebel.Volume.from_numpy(np.zeros((0, 4, 4)))
    with pytest.raises(ValueError):
        nebel.Volume.from_numpy(np.zeros((4, 4, 4)), voxel_size=-1)
    with pytest.raises(ValueError):
        nebel.Volume.from_numpy(np.zeros((4, 4, 4)), axes="yxz")
    # A huge array (a zero-strided view: no memory) is refused by the grid budget before any copy.
    with pytest.raises(nebel.Error, match="budget|at most"):
        nebel.Volume.from_numpy(np.broadcast_to(np.float32(0.5), (4096, 4096, 4096)))
    # Non-contiguous arrays are copied: the same image as their contiguous copy.
    d = blob(32)[::2, ::2, ::2]
    assert not d.flags["C_CONTIGUOUS"]
    a = nebel.Renderer(blob_scene(d)).render()
    b = nebel.Renderer(blob_scene(np.ascontiguousarray(d))).render()
    assert np.array_equal(a, b)
    # A volume key the scene reader refuses: SceneError, the scene unchanged.
    s = blob_scene(blob())
    with pytest.raises(nebel.SceneError):
        s.add_volume(nebel.Volume.from_numpy(blob()), extinction="thick")
    assert s.volume_count == 1


def test_scene_outlives_nothing_and_threads_share_a_renderer():
    s = blob_scene(blob())
    r = nebel.Renderer(s)
    first = r.render()
    del s  # the renderer holds its own copy
    import gc
    gc.collect()
    results = [None, None]

    def work(i):
        results[i] = r.render(frames=2)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(results[0], first) and np.array_equal(results[1], first)


# The GIL is released while the renderer renders: another Python thread keeps running meanwhile.
def test_rendering_releases_the_gil():
    s = nebel.Scene.load(os.path.join(SOURCE, "scenes", "default.json"))
    s.set("image.width", 128)
    s.set("image.height", 96)
    r = nebel.Renderer(s)
    r.render()
    done = threading.Event()
    counter = [0]

    def render():
        r.render(frames=4)
        done.set()

    t = threading.Thread(target=render)
    t.start()
    while not done.is_set():
        counter[0] += 1
    t.join()
    assert counter[0] > 10000, counter[0]


def test_from_vdb(tmp_path):
    vdb = os.path.join(SOURCE, "..", "shared", "data", "vdb", "fluid_data_0190.vdb")
    if not os.path.exists(vdb):
        pytest.skip(vdb + " is absent")
    with pytest.raises(nebel.Error, match="no grid named 'nothing'"):
        nebel.Volume.from_vdb(vdb, "nothing")
    s = nebel.Scene.from_dict({"image": {"width": 24, "height": 18}, "sky": {},
                               "camera": {"position": [0, 0.5, 6], "look_at": [0, 0.5, 0]}})
    s.add_volume(nebel.Volume.from_vdb(vdb, "density"), emission=[[0, [0, 0, 0]], [1, [1, 1, 1]]],
                 extinction=[[0, 0], [1, 2]])
    img = nebel.Renderer(s).render()
    assert np.isfinite(img).all()
