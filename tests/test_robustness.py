"""Extreme and stiff cases (docs/robustness.md): each renders finite, with its property."""

import os
import subprocess
import sys

import numpy as np
import pytest

from vkenv import GpuError, Renderer, scene_from_dict
from vkenv.envdata import host_environment
from vkenv.environment import CubeFaces, Equirect
from vkenv.geometry import sphere, write_obj
from vkenv.gpu.cube import CubeMap

pytestmark = pytest.mark.vulkan


def hdr_faces(n, sun=0.0, seed=0):
    rng = np.random.default_rng(seed)
    f = np.ones((6, n, n, 4), np.float32)
    f[..., :3] = rng.random((6, n, n, 3)) * 0.5 + 0.25
    if sun:
        f[2, n // 2, n // 2, :3] = sun
    return f


def level_means(cube):
    return [
        cube.read_level(lv)[..., :3].astype(np.float64).mean((1, 2)) for lv in range(cube.levels)
    ]


def test_nan_and_inf_texels_are_zeroed_and_counted_not_spread(ctx):
    f = hdr_faces(64)
    f[0, 3, 4, 0], f[1, 5, 5, 1], f[3, 0, 0, 2] = np.nan, np.inf, -np.inf
    f[4, 9, 9, :3] = -2.0
    host = host_environment(CubeFaces(f, "bad"))
    assert (host.sanitized.nonfinite, host.sanitized.negative) == (3, 3)
    cube = CubeMap(ctx, host)
    try:
        means = level_means(cube)
        for lv in range(cube.levels):
            assert np.all(np.isfinite(cube.read_level(lv)))
            # Half-float rounding of the chain: measured up to 5e-4 a level (2.3e-3 by the
            # last); bound 7e-4 a level.
            np.testing.assert_allclose(means[lv], means[0], rtol=7e-4 * max(lv, 1))
    finally:
        cube.destroy()


@pytest.mark.parametrize(
    ("sun", "fmt", "rtol"),
    [
        # A sun 10^4 times the sky fits half floats; drift up to 5e-4 a level, bound 7e-4.
        (0.5e4, "rgba16f", 7e-4),
        # 10^6 times the sky (5e5 > 65504) gets a full-float cube: nothing clamped, and the
        # chain's mean drifts 1.05e-7 (float32 rounding); bound 1e-6 per level.
        (0.5e6, "rgba32f", 1e-6),
    ],
)
def test_bright_sun_keeps_every_levels_mean(ctx, sun, fmt, rtol):
    cube = CubeMap(ctx, host_environment(CubeFaces(hdr_faces(64, sun), "sun")))
    try:
        assert cube.format == fmt
        means = level_means(cube)
        for lv in range(cube.levels):
            assert np.all(np.isfinite(cube.read_level(lv)))
            np.testing.assert_allclose(means[lv], means[0], rtol=rtol * max(lv, 1))
    finally:
        cube.destroy()


def test_sun_past_half_float_renders_finite_and_unclamped(render, tmp_path):
    from vkenv.images import write_float

    f = hdr_faces(32, 0.5e6)
    for i, name in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
        write_float(tmp_path / f"{name}.exr", f[i, ..., :3])
    for model in ("mirror", "blend", "mc", "prefiltered"):
        scene = scene_from_dict(
            {
                "camera": {"eye": [0, 0, 3], "target": [0, 0, 0]},
                "environment": {"source": str(tmp_path / "{face}.exr")},
                "render": {"width": 64, "height": 64, "samples": 1},
                "objects": [{"material": {"model": model, "roughness": 0.5, "lod": 3}}],
            }
        )
        img = render(scene, float_output=True)
        assert np.all(np.isfinite(img)), model


def test_equirect_past_half_float_uses_the_full_float_conversion(ctx):
    eq = np.ones((32, 64, 4), np.float32)
    eq[10, 20, :3] = 1e6
    cube = CubeMap(ctx, host_environment(Equirect(eq, "eq"), size=16))
    try:
        assert cube.format == "rgba32f"
        lv0 = cube.read_level(0)
        assert np.all(np.isfinite(lv0)) and lv0.max() > 65504
    finally:
        cube.destroy()


@pytest.mark.slow
@pytest.mark.parametrize("size", [1, 3, 5, 48, 1000])
def test_cube_sizes_from_one_texel_and_not_powers_of_two(render, size, tmp_path):
    f = np.full((6, size, size, 4), 0.5, np.float32)
    f[..., 3] = 1
    from vkenv.images import write_float

    for i, name in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
        write_float(tmp_path / f"{name}.exr", f[i, ..., :3])
    scene = scene_from_dict(
        {
            "environment": {"source": str(tmp_path / "{face}.exr")},
            "render": {"width": 32, "height": 32, "samples": 1},
            "objects": [{"material": {"model": "lod", "lod": 20}}],
        }
    )
    img = render(scene, float_output=True)
    np.testing.assert_allclose(img[..., :3], 0.5, rtol=1e-3)


def test_cube_larger_than_the_device_heap_is_refused_before_allocation(ctx, monkeypatch):
    monkeypatch.setenv("VKENV_MEMORY_BUDGET", "1T")  # past the host's budget, to the device's
    before = set(ctx.live_objects())
    eq = np.ones((16, 32, 4), np.float32)
    with pytest.raises(GpuError, match=r"needs \d+ MiB; the device's largest memory heap"):
        CubeMap(ctx, host_environment(Equirect(eq, "eq"), size=16384))
    assert set(ctx.live_objects()) == before


def test_blur_level_past_the_chain_is_clamped_and_reported(ctx):
    scene = scene_from_dict(
        {
            "environment": {"source": "sky", "size": 32},
            "render": {"width": 16, "height": 16, "samples": 1},
            "objects": [{"material": {"model": "lod", "lod": 9}}],
        }
    )
    with Renderer(scene, context=ctx) as r:
        assert any("past the cube's last level 5" in n for n in r.info.notes)
        clamped = r.render()
    scene5 = scene_from_dict(
        {
            "environment": {"source": "sky", "size": 32},
            "render": {"width": 16, "height": 16, "samples": 1},
            "objects": [{"material": {"model": "lod", "lod": 5}}],
        }
    )
    with Renderer(scene5, context=ctx) as r:
        assert np.array_equal(r.render(), clamped)


@pytest.mark.parametrize("rough", [0.0, 1.0])
@pytest.mark.parametrize("model", ["blend", "mc", "prefiltered"])
def test_roughness_at_its_ends_renders_finite(render, model, rough):
    scene = scene_from_dict(
        {
            "environment": {"source": "sky-hdr"},
            "render": {"width": 32, "height": 32, "samples": 1},
            "objects": [{"material": {"model": model, "roughness": rough}}],
        }
    )
    assert np.all(np.isfinite(render(scene, float_output=True)))


def test_broken_normals_and_degenerate_triangles(ctx, tmp_path):
    m = sphere(32, 16)
    n = m.normals.copy()
    n[::7] = 0.0
    n[3::11] = np.nan
    n[5::13] = -n[5::13]  # facing inwards: grazing and back-facing shading normals
    idx = np.concatenate([m.indices, [[0, 0, 1], [2, 2, 2]]]).astype(np.uint32)
    from vkenv.geometry import Mesh

    path = write_obj(Mesh(m.positions, n, idx, "broken"), tmp_path / "broken.obj")
    scene = scene_from_dict(
        {
            "environment": {"source": "sky-hdr"},
            "render": {"width": 64, "height": 64, "samples": 1},
            "objects": [{"mesh": str(path)}],
        }
    )
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()
        notes = " ".join(r.info.notes)
    assert np.all(np.isfinite(img))
    assert "degenerate triangles dropped" in notes and "normals rebuilt" in notes


@pytest.mark.parametrize("height", [0.3, 0.02])
def test_grazing_views_keep_the_reflection_on_the_viewers_side(ctx, tmp_path, height):
    """A plane seen at grazing angles whose vertex normals face away from the viewer
    (tilted below the plane): every reflected direction must be finite, unit, and leave
    the plane on the viewer's side (r.y >= 0). Unguarded, r would continue into it."""
    from vkenv.geometry import Mesh

    pos = np.array([[-4, 0, -4], [4, 0, -4], [4, 0, 4], [-4, 0, 4]], np.float32)
    away = np.array([0.0, -1.0, 0.4]) / np.linalg.norm([0.0, -1.0, 0.4])
    quad = Mesh(
        pos,
        np.tile(away, (4, 1)).astype(np.float32),
        np.array([[0, 2, 1], [0, 3, 2]], np.uint32),
        "quad",
    )
    path = write_obj(quad, tmp_path / "quad.obj")
    scene = scene_from_dict(
        {
            "camera": {"eye": [0, height, 3], "target": [0, 0, -1]},
            "environment": {"source": "sky", "background": False},
            "render": {"width": 96, "height": 96, "samples": 1},
            "objects": [{"mesh": str(path), "material": {"model": "direction"}}],
        }
    )
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()[..., :3].astype(np.float64)
    covered = np.linalg.norm(img, axis=-1) > 0.5
    assert covered.sum() > 200
    assert np.all(np.isfinite(img))
    np.testing.assert_allclose(np.linalg.norm(img[covered], axis=-1), 1, atol=1e-5)
    assert img[covered][:, 1].min() >= 0.0


@pytest.mark.parametrize("scale", [1e-4, 1e5])
def test_tiny_and_huge_scenes_render_as_the_unit_scene(render, scale):
    def scene(s):
        return scene_from_dict(
            {
                "camera": {"eye": [0, 0.3 * s, 3.2 * s], "near": 0.05 * s, "far": 100 * s},
                "environment": {"source": "sky"},
                "render": {"width": 96, "height": 96, "samples": 1},
                "objects": [{"scale": s}],
            }
        )

    a, b = render(scene(1.0)), render(scene(scale))
    # Float32 positions at 1e5 round to ~1e-2 of a unit: measured at most 1/255 anywhere.
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1


@pytest.mark.parametrize("gap", [1e-3, 1e-5, 1e-7])
def test_reversed_float_depth_resolves_near_far_ratio_of_1e7(render, gap):
    """near 1e-4, far 1e3: two faces ``gap`` of their distance (~496) apart never fight."""
    d = 500.0
    scene = scene_from_dict(
        {
            "camera": {
                "eye": [0, 0, 0],
                "target": [0, 0, -1],
                "near": 1e-4,
                "far": 1e3,
                "fov_y": 2,
            },
            "environment": {"source": "axes", "background": False},
            "render": {"width": 64, "height": 64, "samples": 1},
            "objects": [
                {
                    "shape": "cube",
                    "position": [0, 0, -d],
                    "scale": 5,
                    "material": {"kr": [1, 0, 0]},
                },
                {
                    "shape": "cube",
                    "position": [0, 0, -d - gap * d],
                    "scale": [10, 10, 5],
                    "material": {"kr": [0, 0, 1]},
                },
            ],
        }
    )
    img = render(scene)[20:44, 20:44, :3].astype(int)
    assert int((img[..., 2] > img[..., 0]).sum()) == 0


def _run(code, env=None):
    import os

    full = {**os.environ, **(env or {})}
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=False,
        env=full,
        timeout=120,
    )


def test_no_vulkan_loader_names_the_package(tmp_path):
    # The bindings raise OSError on import when libvulkan.so.1 cannot be opened; a stand-in
    # package first on the path does exactly that.
    fake = tmp_path / "fake" / "vulkan"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise OSError('Cannot find Vulkan SDK version')\n")
    code = (
        "import sys\nfrom vkenv.cli import main\n"
        f"sys.exit(main(['render', '-o', r'{tmp_path}/x.png']))\n"
    )
    import os

    path = os.pathsep.join([str(tmp_path / "fake"), os.environ.get("PYTHONPATH", "")])
    res = _run(code, {"PYTHONPATH": path})
    assert res.returncode == 1
    assert "libvulkan1" in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_no_vulkan_device_names_the_driver_package(tmp_path):
    code = (
        "import sys\nfrom vkenv.cli import main\n"
        f"sys.exit(main(['render', '-o', r'{tmp_path}/x.png']))\n"
    )
    res = _run(
        code,
        {
            "VK_ICD_FILENAMES": str(tmp_path / "none.json"),
            "VK_DRIVER_FILES": str(tmp_path / "none.json"),
        },
    )
    assert res.returncode == 1
    assert "mesa-vulkan-drivers" in res.stderr and "Traceback" not in res.stderr, res.stderr


def test_out_of_device_memory_is_clear_and_leaves_nothing_alive(ctx, monkeypatch):
    import vkenv.gpu.resources as res
    from vkenv.gpu.vk import vk

    real = vk.vkAllocateMemory
    calls = {"n": 0}

    def allocate(*args):
        calls["n"] += 1
        if calls["n"] == 6:
            raise vk.VkErrorOutOfDeviceMemory()
        return real(*args)

    monkeypatch.setattr(res.vk, "vkAllocateMemory", allocate)
    before = set(ctx.live_objects())
    scene = scene_from_dict({"render": {"width": 32, "height": 32, "samples": 1}, "objects": [{}]})
    with pytest.raises(GpuError, match="out of memory"):
        Renderer(scene, context=ctx)
    assert set(ctx.live_objects()) == before


def test_exr_with_absurd_declared_size_is_refused_from_its_header(tmp_path):
    from vkenv import ImageError
    from vkenv.images import read_image, write_float

    path = write_float(tmp_path / "a.exr", np.zeros((4, 4, 3), np.float32))
    data = bytearray(path.read_bytes())
    # Rewrite the dataWindow's max corner (box2i: four int32 after the attribute name).
    at = data.find(b"dataWindow\x00box2i\x00") + len(b"dataWindow\x00box2i\x00") + 4
    data[at + 8 : at + 16] = np.array([200000, 200000], "<i4").tobytes()
    path.write_bytes(bytes(data))
    with pytest.raises(ImageError, match="exceeds"):
        read_image(path)


@pytest.mark.parametrize(
    "box", [(5000, 5000, 5003, 5003), (0, 0, -5, 3), (2, 1, 5, 4)], ids=["moved", "inverted", "off"]
)
def test_an_exr_whose_data_window_lies_is_one_line_and_nothing_on_stdout(tmp_path, box):
    """A data window of the right size but elsewhere than its scanlines: OpenEXR printed
    a warning on stdout and a line on stderr before the one-line error (the C library
    writes to the file descriptors itself)."""
    from helpers import run_vkenv

    from vkenv.images import write_float

    path = write_float(tmp_path / "a.exr", np.ones((4, 4, 3), np.float32))
    data = bytearray(path.read_bytes())
    at = data.find(b"dataWindow\x00box2i\x00") + len(b"dataWindow\x00box2i\x00") + 4
    data[at : at + 16] = np.array(box, "<i4").tobytes()
    path.write_bytes(bytes(data))
    res = run_vkenv("render", "--env", path, "--size", "16x12", "-o", tmp_path / "o.png")
    assert res.returncode == 1 and res.stdout == "", (res.stdout, res.stderr)
    assert len(res.stderr.strip().splitlines()) == 1 and str(path) in res.stderr, res.stderr
    assert not (tmp_path / "o.png").exists()


def test_target_beyond_the_device_heap_is_refused_before_allocation(ctx):
    before = set(ctx.live_objects())
    scene = scene_from_dict(
        {"render": {"width": 16384, "height": 16384, "samples": 4}, "objects": [{}]}
    )
    with pytest.raises(GpuError, match="target with 4 samples needs"):
        Renderer(scene, context=ctx)
    assert set(ctx.live_objects()) == before


@pytest.mark.slow
def test_the_largest_power_of_two_cube_lavapipe_holds(ctx):
    """4096² sRGB with its 13 levels (512 MiB): the largest power of two within half of
    lavapipe's 2 GiB heap (8192² needs 2048 MiB and is refused). About 5 s here."""
    size = 4096 if ctx.largest_heap() >= 2 * 2**30 else 1024
    cube = CubeMap(
        ctx, host_environment(CubeFaces(np.full((6, size, size, 4), 128, np.uint8), "big"))
    )
    try:
        assert cube.levels == size.bit_length()
        assert np.all(cube.read_level(cube.levels - 1)[..., :3] == 128)
    finally:
        cube.destroy()


@pytest.mark.parametrize(
    "args,message",
    [
        (["--eye", "0,0,5", "--target", "0,0,0", "--up", "0,0,1"], "up: .* parallel"),
        (["--up", "0,0,0"], "up: .* zero or parallel"),
        (["--fov", "1e-320"], "--fov"),
        (["-o", "/proc/x.png"], "/proc/x.png: cannot write"),
        (["--env", "a" * 300 + ".png"], "File name too long|no such"),
        (["-o", "b" * 300 + ".png"], "File name too long"),
    ],
)
def test_more_bad_inputs_are_one_line_errors(tmp_path, args, message):
    import re

    from helpers import run_vkenv

    res = run_vkenv("render", "--size", "32x24", *args, cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert re.search(message, res.stderr), res.stderr


def test_a_scene_nested_too_deeply_is_one_line(tmp_path):
    from helpers import run_vkenv

    (tmp_path / "deep.toml").write_text("a = " + "[" * 500 + "]" * 500 + "\n")
    res = run_vkenv("render", tmp_path / "deep.toml")
    assert res.returncode == 1 and "nested too deeply" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.slow
def test_non_regular_files_are_refused_and_modes_kept(tmp_path):
    """A FIFO or a device as the scene is refused at once (it used to hang or grow to
    gigabytes); a device as the output is refused; replacing an output keeps its mode."""
    import os
    import stat

    from helpers import run_vkenv

    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    for scene in (fifo, "/dev/zero"):
        res = run_vkenv("render", scene)
        assert res.returncode == 1 and "not a regular file" in res.stderr
    res = run_vkenv("render", "--size", "16x12", "-o", "/dev/null")
    assert res.returncode == 1 and "not a regular file" in res.stderr
    out = tmp_path / "keep.png"
    out.write_bytes(b"old")
    out.chmod(0o600)
    res = run_vkenv("render", "--size", "16x12", "-q", "-o", out)
    assert res.returncode == 0, res.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o600 and out.read_bytes()[:4] == b"\x89PNG"


COORD = r"\[-1e\+18, 1e\+18\]"
SPHERE = "[[objects]]\nshape = 'sphere'\n"


@pytest.mark.parametrize(
    ("scene", "args", "message"),
    [
        ("", ["--exposure", "inf"], r"--exposure: must be a finite number in \(0, 1e\+09\]"),
        ("", ["--env-intensity", "1e300"], r"--env-intensity: must be in \(0, 1e\+09\]"),
        ("[camera]\nnear = inf\n", [], r"near: must be a finite number in \[1e-06, 1e\+18\]"),
        (SPHERE + "scale = 1e300\n", [], "scale: components must be in " + COORD),
        (SPHERE + "scale = 1e-30\n", [], "scale: components must be non-zero, at least 1e-18"),
        (SPHERE + "position = [1e300, 0, 0]\n", [], "position: components must be in " + COORD),
        ("[camera]\neye = [0, 0, 1e-301]\n", ["--target", "0,0,0"], "eye and target are the same"),
        (
            "[[objects]]\nmesh = 'big.obj'\n",
            [],
            r"big.obj: vertex coordinate 1e\+39 is outside " + COORD,
        ),
    ],
)
def test_values_that_would_render_garbage_are_refused_with_their_range(
    tmp_path, scene, args, message
):
    """Each of these rendered with exit 0: all white (exposure inf), nothing (scale or
    position 1e300, coordinates whose squares overflow float32), numpy warnings on stderr."""
    import re

    from helpers import run_vkenv

    (tmp_path / "big.obj").write_text("v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "s.toml").write_text(scene)
    res = run_vkenv("render", "s.toml", "--size", "16x12", *args, "-o", "x.png", cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Warning" not in res.stderr, res.stderr
    assert re.search(message, res.stderr), res.stderr
    assert not (tmp_path / "x.png").exists()


def test_fifo_and_device_inputs_are_refused(tmp_path):
    """An environment image, a mesh or a KTX2 file that is a FIFO or a device would hang
    or read for ever."""
    import os

    from helpers import run_vkenv

    for name in ("env.png", "m.obj", "c.ktx2"):
        os.mkfifo(tmp_path / name)
    (tmp_path / "m.toml").write_text("[[objects]]\nmesh = 'm.obj'\n")
    for args in (["--env", "env.png"], ["m.toml"], ["--env", "c.ktx2"], ["--env", "/dev/zero"]):
        res = run_vkenv("render", *args, "--size", "16x12", "-o", "x.png", cwd=tmp_path)
        assert res.returncode == 1 and "not a regular file" in res.stderr, (args, res.stderr)


def test_an_exr_write_that_fails_is_one_error_and_leaves_the_old_file(tmp_path, monkeypatch):
    """OpenEXR reports a full disk as RuntimeError, which used to escape as a traceback."""
    import OpenEXR

    from vkenv.errors import ImageError
    from vkenv.images import write_float

    out = tmp_path / "a.exr"
    out.write_bytes(b"old")

    def full(self, name):
        with open(name, "wb") as f:
            f.write(b"partial")
        raise RuntimeError("Cannot write image file: No space left on device")

    monkeypatch.setattr(OpenEXR.File, "write", full)
    with pytest.raises(ImageError, match=r"a.exr: cannot write .*No space left"):
        write_float(out, np.zeros((4, 4, 3), np.float32))
    assert sorted(os.listdir(tmp_path)) == ["a.exr"] and out.read_bytes() == b"old"


def test_an_output_set_lands_whole_or_not_at_all(tmp_path):
    import errno

    from vkenv.errors import ImageError
    from vkenv.images import OutputSet

    (tmp_path / "b.txt").write_text("old b")

    def fail(p):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(ImageError, match=r"c\.txt: cannot write"), OutputSet() as out:
        out.write(tmp_path / "a.txt", lambda p: p.write_text("a"))
        out.write(tmp_path / "b.txt", lambda p: p.write_text("b"))
        out.write(tmp_path / "c.txt", fail)
    assert sorted(os.listdir(tmp_path)) == ["b.txt"] and (tmp_path / "b.txt").read_text() == "old b"
    with OutputSet() as out:
        out.write(tmp_path / "a.txt", lambda p: p.write_text("a"))
        out.write(tmp_path / "b.txt", lambda p: p.write_text("b"))
    assert (
        sorted(os.listdir(tmp_path)) == ["a.txt", "b.txt"]
        and (tmp_path / "b.txt").read_text() == "b"
    )


@pytest.mark.parametrize("moment", ["file made", "file written", "set flushed"])
def test_a_signal_anywhere_in_an_output_set_leaves_no_temporary_file(tmp_path, monkeypatch, moment):
    """Ctrl-C at each step of writing a set (the temporary file just made, being written,
    the set being flushed before its renames): Interrupted, the old file kept, nothing
    else in the folder. A signal just after mkstemp used to leave its file (a batch run
    interrupted in CI kept a `.frame_00009.png.*.part.png`)."""
    import signal
    import tempfile

    from vkenv.errors import Interrupted
    from vkenv.images import output as images  # the atomic writers
    from vkenv.signals import handled

    (tmp_path / "b.txt").write_text("old b")
    real_mkstemp, real_syncfs = tempfile.mkstemp, images._syncfs

    def mkstemp(*a, **k):
        made = real_mkstemp(*a, **k)
        signal.raise_signal(signal.SIGINT)  # the handler runs at the next bytecode
        return made

    def syncfs(folder):
        signal.raise_signal(signal.SIGINT)
        return real_syncfs(folder)

    def write(p):
        if moment == "file written":
            signal.raise_signal(signal.SIGINT)
        p.write_text("new")

    if moment == "file made":
        monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    if moment == "set flushed":
        monkeypatch.setattr(images, "_syncfs", syncfs)
    with pytest.raises(Interrupted), handled(), images.OutputSet() as out:
        out.write(tmp_path / "a.txt", write)
        out.write(tmp_path / "b.txt", write)
    assert sorted(os.listdir(tmp_path)) == ["b.txt"] and (tmp_path / "b.txt").read_text() == "old b"


@pytest.mark.vulkan
def test_numbered_frames_vanish_when_a_frame_fails(tmp_path, monkeypatch, capsys):
    """An error at frame 3 of 6 leaves no frame and not the folder made for them (2 of
    3 frames used to stay)."""
    from vkenv import Renderer
    from vkenv.cli import main
    from vkenv.errors import GpuError

    real, count = Renderer.render, [0]

    def flaky(self, *a, **k):
        count[0] += 1
        if count[0] == 3:
            raise GpuError(
                "vkQueueSubmit (frame) failed with VkErrorDeviceLost: the device was lost"
            )
        return real(self, *a, **k)

    monkeypatch.setattr(Renderer, "render", flaky)
    rc = main(
        ["render", "--turntable", "6", "--size", "16x12", "-q", "-o", str(tmp_path / "f" / "x.png")]
    )
    assert rc == 1 and "device was lost" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


@pytest.mark.vulkan
@pytest.mark.opengl
def test_compare_gl_writes_its_three_pictures_or_none(tmp_path, monkeypatch, capsys):
    import errno

    import vkenv.compare
    from vkenv.cli import main

    def no_space(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(vkenv.compare, "heatmap", no_space)
    rc = main(["compare-gl", "--size", "16x12", "--frames", "1", "-o", str(tmp_path / "c")])
    assert rc == 1 and "No space left" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


_BROKEN_DISPATCH = """
import sys
import vkenv.gpu.pipelines as p
p.PIPELINE_CREATE_DISPATCH_BASE = 0  # a bug: split dispatches without the pipeline flag
{body}
"""


@pytest.mark.slow
@pytest.mark.vulkan
def test_validation_messages_fail_the_command_and_the_api(tmp_path):
    """A (deliberately planted) Vulkan usage error: the command line prints the layer's
    messages and exits 4; `vkenv.render(validation=True)` raises them."""
    args = ["render", "--material", "prefiltered", "--roughness", "0.3", "--env-size", "32"]
    args += ["--prefilter-samples", "65536", "--size", "16x12", "-o", str(tmp_path / "x.png")]
    cli = f"from vkenv.cli import main\nsys.exit(main({args!r} + ['--validation']))"
    res = _run(_BROKEN_DISPATCH.format(body=cli))
    assert res.returncode == 4, res.stderr
    assert "vkenv: validation: [error]" in res.stderr and "VUID-vkCmdDispatchBase" in res.stderr
    api = (
        "import vkenv\n"
        "s = vkenv.scene_from_dict({'render': {'width': 16, 'height': 12}, 'environment': "
        "{'size': 32, 'prefilter_samples': 65536}, 'objects': [{'shape': 'sphere', "
        "'material': {'model': 'prefiltered', 'roughness': 0.3}}]})\n"
        "try:\n    vkenv.render(s, validation=True)\n"
        "except vkenv.ValidationError as e:\n"
        "    print(len(e.messages), e.result.shape); sys.exit(5)\n"
    )
    res = _run(_BROKEN_DISPATCH.format(body=api))
    assert res.returncode == 5, res.stdout + res.stderr


@pytest.mark.vulkan
def test_repeated_renders_reuse_one_device():
    """`vkenv.render` shares one device per process: 10 renders grow the address space by
    under 20 MiB (measured 2 MiB; 10 renderers with their own devices grew it by 432)."""
    code = (
        "import vkenv\n"
        "s = vkenv.scene_from_dict({'render': {'width': 32, 'height': 24}})\n"
        "def vm():\n"
        "    status = open('/proc/self/status').read().split('VmSize:')[1]\n"
        "    return int(status.split()[0])\n"
        "vkenv.render(s); a = vm()\n"
        "for _ in range(10): vkenv.render(s)\n"
        "print((vm() - a) // 1024)\n"
    )
    res = _run(code)
    assert res.returncode == 0, res.stderr
    assert int(res.stdout.split()[-1]) < 20, res.stdout


def test_a_replaced_output_keeps_its_hard_links(tmp_path):
    from vkenv.images import atomic_write

    out, other = tmp_path / "out.txt", tmp_path / "link.txt"
    out.write_text("old")
    os.link(out, other)
    atomic_write(out, lambda p: p.write_text("new"))
    assert other.read_text() == "new" and out.stat().st_ino == other.stat().st_ino
    assert sorted(os.listdir(tmp_path)) == ["link.txt", "out.txt"]
