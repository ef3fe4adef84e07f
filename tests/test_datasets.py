"""`vkenv batch` datasets as trainers read them (tests/nerf_loaders.py: nerfstudio's and
instant-ngp's conventions): depth images and masks beside each frame, the manifest's
cameras, its box, one manifest a variant, and the refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import run_vkenv
from nerf_loaders import nerfstudio_views, ngp_depth, ngp_inside, ngp_manifests
from PIL import Image

pytestmark = pytest.mark.vulkan

# a sphere of radius 0.7 away from the origin, no sky behind it: what the depth and the
# box must hold
CENTRE, RADIUS = np.array([0.4, -0.2, 0.3]), 0.7
SCENE = """
[camera]
eye = [0.5, 0.6, 3.2]
target = [0.4, -0.2, 0.3]
fov_y = 40
[environment]
source = "sky"
size = 32
background = false
[render]
width = 96
height = 72
samples = 1
[[objects]]
shape = "sphere"
segments = 96
position = [0.4, -0.2, 0.3]
scale = 0.7
"""


def batch(tmp_path: Path, body: str, scene: str = SCENE) -> tuple[Path, object]:
    (tmp_path / "scene.toml").write_text(scene)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('scene = "scene.toml"\n' + body)
    out = tmp_path / "out"
    return out, run_vkenv("batch", sweep, "-o", out, "--workers", "1")


def off_the_sphere(view) -> np.ndarray:
    """How far the points the depth gives at the mask's whole pixels lie from the sphere."""
    inside = view.mask & (view.depth > 0)
    p = view.points(inside)
    return np.abs(np.linalg.norm(p - CENTRE, axis=1) - RADIUS)


DATASET = """aovs = ["depth"]
[cameras]
orbit = 4
elevations = [0.0, 40.0]
[dataset]
depth = "png"
mask = true
"""


def test_nerfstudio_reads_the_depth_and_mask_onto_the_sphere(tmp_path):
    """Every frame's 16-bit depth (millimetres, nerfstudio's default unit) through its
    mask, its intrinsics and its camera-to-world matrix lands on the sphere; the mask is
    where the depth is."""
    out, res = batch(tmp_path, DATASET)
    assert res.returncode == 0, res.stderr
    views = nerfstudio_views(out)
    assert len(views) == 8
    worst = 0.0
    for view in views:
        assert view.depth.dtype == np.float32 and view.mask.shape == view.depth.shape
        assert np.array_equal(view.mask, view.depth > 0)  # no coverage, no depth
        assert view.mask.sum() > 1000
        worst = max(worst, float(off_the_sphere(view).max()))
    # 96 segments: the mesh lies within 0.7 (1 - cos(pi/96)) = 0.37 mm of the sphere; the
    # depth's step is 1 mm
    assert worst < 1.5e-3, worst
    # each stored step the nearest to the float depth of the frame's EXR
    import OpenEXR

    frames = json.loads((out / "transforms.json").read_text())["frames"]
    for frame, view in zip(frames, views, strict=True):
        with OpenEXR.File(str(out / frame["aov_path"])) as f:
            exact = f.channels()["depth"].pixels
        covered = np.isfinite(exact)
        assert np.array_equal(covered, view.depth > 0)
        assert np.abs(view.depth[covered] - exact[covered]).max() <= 0.5e-3 + 1e-6
    # alpha: the picture is transparent where the mask is 0 (instant-ngp reads it so)
    assert views[0].image.shape[2] == 4
    assert (views[0].image[..., 3][~views[0].mask] == 0).all()


def test_instant_ngp_finds_the_objects_in_its_box_and_the_depth_in_scene_units(tmp_path):
    out, res = batch(tmp_path, DATASET)
    assert res.returncode == 0, res.stderr
    (meta,) = ngp_manifests(out)  # the folder: one manifest with frames
    assert meta["aabb_scale"] == 1  # no sky: the objects' box is what there is
    views = nerfstudio_views(out)
    reach = []
    for frame, view in zip(meta["frames"], views, strict=True):
        depth = ngp_depth(meta, frame, out)
        assert np.allclose(depth, view.depth, rtol=1e-6)
        view.depth = depth
        reach.append(ngp_inside(meta, view.points(view.mask)).max())
    # inside the box, and filling 0.8 of it (the sphere touches the scaled box's sides)
    assert 0.75 < max(reach) <= 0.81, reach


def test_a_long_flat_object_away_from_the_origin_is_centred_in_instant_ngp_s_box(tmp_path):
    """Only spheres were tested, whose sides are equal: a box 3.2 x 0.8 x 1.6 placed away
    from the origin must land centred on (0.5, 0.5, 0.5) along each axis with its longest
    side filling 0.8 of instant-ngp's unit box (one scale for every axis, an offset for
    each), as the points its depth images reproject to show."""
    flat = SCENE.replace(
        'shape = "sphere"\nsegments = 96\nposition = [0.4, -0.2, 0.3]\nscale = 0.7',
        'shape = "cube"\nposition = [1.5, 0.6, -0.9]\nscale = [1.6, 0.4, 0.8]',
    )
    assert flat != SCENE
    out, res = batch(tmp_path, DATASET.replace("orbit = 4", "orbit = 8"), flat)
    assert res.returncode == 0, res.stderr
    (meta,) = ngp_manifests(out)
    views = nerfstudio_views(out)
    points = []
    for frame, view in zip(meta["frames"], views, strict=True):
        view.depth = ngp_depth(meta, frame, out)
        points.append(view.points(view.mask))
    p = np.concatenate(points) * meta["scale"] + np.asarray(meta["offset"])
    lo, hi = p.min(0), p.max(0)
    # the cube's corners are 2 units apart before its scale: 3.2, 0.8, 1.6; 1 mm depth steps
    assert np.abs((lo + hi) / 2 - 0.5).max() < 0.01, (lo, hi)
    assert abs((hi - lo).max() - 0.8) < 0.01, hi - lo
    ratios = (hi - lo) / (hi - lo).max()
    assert np.allclose(ratios, [1.0, 0.25, 0.5], atol=0.02), ratios


@pytest.mark.slow
def test_a_visible_sky_takes_instant_ngp_s_largest_box_unless_the_sweep_says(tmp_path):
    sky = SCENE.replace("background = false", "background = true")
    out, res = batch(tmp_path, "[cameras]\norbit = 2\n", sky)
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "transforms.json").read_text())["aabb_scale"] == 128
    (tmp_path / "given").mkdir()
    out, res = batch(tmp_path / "given", "[cameras]\norbit = 2\n[dataset]\naabb_scale = 4\n", sky)
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "transforms.json").read_text())["aabb_scale"] == 4


def test_npy_depth_and_a_field_of_view_a_frame(tmp_path):
    """Cameras of two fields of view: the intrinsics go in each frame (nerfstudio reads
    them there), and both reproject; .npy depth in the unit the manifest gives."""
    body = """
[cameras]
list = [{ eye = [0.5, 0.6, 3.2], target = [0.4, -0.2, 0.3], fov_y = 40 },
        { eye = [2.9, 0.4, -0.9], target = [0.4, -0.2, 0.3], fov_y = 65 }]
[dataset]
depth = "npy"
depth_unit = 1.0
mask = true
"""
    out, res = batch(tmp_path, body)
    assert res.returncode == 0, res.stderr
    meta = json.loads((out / "transforms.json").read_text())
    assert "fl_x" not in meta and meta["depth_unit_scale_factor"] == 1.0
    assert [round(f["fl_y"], 3) for f in meta["frames"]] == [
        round(36 / np.tan(np.radians(20)), 3), round(36 / np.tan(np.radians(32.5)), 3)]  # fmt: skip
    for view in nerfstudio_views(out, meta["depth_unit_scale_factor"]):
        assert off_the_sphere(view).max() < 1e-3


@pytest.mark.slow
def test_each_variant_is_a_dataset_of_its_own(tmp_path):
    """Two materials by two shapes: four folders, each a manifest of its own frames
    only, the index saying which is which; pointed at the whole folder, instant-ngp finds
    no manifest to mix them into, nerfstudio no transforms.json."""
    body = """objects = ["sphere", "cube"]
[cameras]
orbit = 3
[[materials]]
model = "mirror"
[[materials]]
model = "blend"
roughness = 0.5
[dataset]
depth = "png"
"""
    out, res = batch(tmp_path, body)
    assert res.returncode == 0, res.stderr
    index = json.loads((out / "variants.json").read_text())["variants"]
    assert [(v["material"], v["shape"]) for v in index] == [
        (0, "sphere"), (0, "cube"), (1, "sphere"), (1, "cube")]  # fmt: skip
    assert not ngp_manifests(out) and not (out / "transforms.json").exists()
    seen = set()
    for v in index:
        folder = out / v["folder"]
        (meta,) = ngp_manifests(folder)
        assert {k: meta["variant"][k] for k in ("material", "shape")} == {
            "material": v["material"], "shape": v["shape"]}  # fmt: skip
        names = {f["file_path"] for f in meta["frames"]}
        assert len(names) == 3 and not names & seen
        seen |= names
        views = nerfstudio_views(folder)
        assert all(view.depth.max() > 0 for view in views)
    assert len(seen) == 12


def test_a_depth_unit_too_fine_for_16_bits_is_refused_before_rendering(tmp_path):
    far = SCENE.replace("eye = [0.5, 0.6, 3.2]", "eye = [0.5, 0.6, 90.0]")
    out, res = batch(tmp_path, '[dataset]\ndepth = "png"\n', far)
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "sweep.toml: dataset.depth_unit: frame_00000" in lines[0], lines
    assert "at most 65.53" in lines[0] and 'depth = "npy"' in lines[0]
    assert not out.exists()
    out, res = batch(tmp_path, '[dataset]\ndepth = "png"\ndepth_unit = 0.002\n', far)
    assert res.returncode == 0, res.stderr
    depth = np.asarray(Image.open(out / "frame_00000.depth.png"))
    assert 44000 < depth.max() < 45000  # about 89.4 in steps of 0.002


@pytest.mark.parametrize(
    "body, message",
    [
        ('[dataset]\ndepth = "exr"\n', "dataset.depth: must be one of png, npy"),
        ("[dataset]\naabb_scale = 3\n", "dataset.aabb_scale: must be one of 1, 2, 4"),
        ("[dataset]\ndepth_unit = 0\n", "dataset.depth_unit"),
        ("[dataset]\nmask = 1\n", "dataset.mask: must be true or false"),
        ('[dataset]\ndpeth = "png"\n', "dataset: unknown key 'dpeth' (did you mean 'depth'?)"),
    ],
)
def test_a_bad_dataset_table_is_one_line_naming_the_field(tmp_path, body, message):
    out, res = batch(tmp_path, body)
    assert res.returncode == 1
    assert message in res.stderr and "sweep.toml" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not out.exists()
