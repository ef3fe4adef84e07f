"""The path-traced ground truth (vkenv.truth, Mitsuba 3): its conventions checked where
the answer is known — a mirror sphere against vkenv's own mirror, rough GGX spheres
against vkenv's full-BRDF integrator (alpha = roughness², Smith shadowing, F = 1)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import interior as _interior

pytest.importorskip("mitsuba")

from vkenv import Material, Renderer, scene_from_dict
from vkenv.accuracy.measure import direction_pass, references
from vkenv.truth import path_trace

pytestmark = pytest.mark.vulkan


def _sphere(source="sky", **render):
    return scene_from_dict(
        {
            "camera": {"eye": [0.0, 0.3, 3.0], "target": [0, 0, 0], "fov_y": 40},
            "environment": {"source": source, "size": 64, "background": False},
            "render": {"width": 64, "height": 48, "samples": 1, **render},
            "objects": [{"shape": "sphere", "segments": 256, "material": {"model": "mirror"}}],
        }
    )


def _rel_rmse(a, b, m):
    return float(np.sqrt(np.mean((a[m] - b[m]) ** 2)) / np.abs(b[m]).mean())


@pytest.mark.slow
@pytest.mark.parametrize(
    "spheres, scale",
    [("mesh", (1.0, 1.0, 1.0)), ("analytic", (1.0, 1.0, 1.0)), ("analytic", (1.2, 0.7, 0.9))],
    ids=["mesh", "analytic", "analytic-ellipsoid"],
)
def test_a_mirror_sphere_agrees_with_vkenvs_mirror(ctx, spheres, scale):
    """Camera, handedness and the envmap's orientation: vkenv's mirror, supersampled 4x4
    (a pixel's area, as Mitsuba's box filter integrates), against 64 paths a pixel.
    Measured: 2.3% relative RMSE (the path tracer's noise and the tessellated sphere),
    means within 0.12%; the picture mirrored left to right is 56% off. An analytic
    sphere goes to Mitsuba as its exact sphere, stretched as a fine mesh."""
    scene = _sphere(supersample=4, spheres=spheres)
    scene = replace(scene, objects=(replace(scene.objects[0], scale=scale),))
    with Renderer(scene, context=ctx, float_output=True) as r:
        vk = r.render()
        mask = _interior(vk[..., 3] > 0.999)
        vk = vk[..., :3]
    truth = path_trace(scene, samples=64, max_depth=2)
    assert mask.sum() > 1000
    assert _rel_rmse(truth, vk, mask) < 0.04
    assert abs(truth[mask].mean() / vk[mask].mean() - 1) < 0.01
    # and a turned camera would not agree: the check can fail
    flipped = truth[:, ::-1]
    assert _rel_rmse(flipped, vk, mask) > 0.1


@pytest.mark.slow
@pytest.mark.parametrize("rough", [0.3, 0.6])
def test_rough_spheres_agree_with_the_full_brdf_integrator(ctx, rough):
    """Mitsuba's rough conductor (GGX, alpha = roughness², Fresnel off) against vkenv's
    own full-BRDF Monte Carlo on the same pixels (4096 x 2 samples, 0.2% noise). Measured:
    relative RMSE 2.8% / 4.0% (256 paths a pixel: the path tracer's noise), means within
    0.07% / 0.23%; alpha = roughness instead of its square is 24% / 27% off."""
    scene = _sphere()
    with Renderer(scene, context=ctx, float_output=True) as r:
        dirs, mask = direction_pass(r)
        ref = references(r, dirs, mask, (rough,), 4096)[0]
    rough_scene = replace(
        scene, objects=(replace(scene.objects[0], material=Material(model="mc", roughness=rough)),)
    )
    truth = path_trace(rough_scene, samples=256, max_depth=2)
    m = _interior(mask)
    assert _rel_rmse(truth, ref.brdf, m) < 0.06
    assert abs(truth[m].mean() / ref.brdf[m].mean() - 1) < 0.01
    # alpha = roughness (not its square) would be far off
    wrong = replace(
        scene,
        objects=(replace(scene.objects[0], material=Material(model="mc", roughness=rough**0.5)),),
    )
    assert _rel_rmse(path_trace(wrong, samples=64, max_depth=2), ref.brdf, m) > 0.15


def test_a_local_environment_is_its_walls(ctx):
    """With a box the truth renders the room as geometry: six walls emitting what the
    capture point sees of them. vkenv's box-projected picture is within 4% of it
    (measured 3.1% at 160x120, 32 paths), the distant lookup 30% off."""
    from vkenv import load_scene
    from vkenv.environment import assets_dir

    room = load_scene(assets_dir() / "scenes" / "room.toml")
    room = replace(room, render=replace(room.render, width=96, height=72, samples=1))
    truth = path_trace(room, samples=16, max_depth=16)
    env = replace(room.environment, box_min=None, box_max=None, capture=None)
    errors = []
    for scene in (room, replace(room, environment=env)):
        with Renderer(scene, context=ctx, float_output=True) as r:
            img = r.render()[..., :3]
        errors.append(float(np.abs(img - truth).sum() / truth.sum()))
    assert errors[0] < 0.06 and errors[1] > 0.2, errors


def test_the_scene_truth_tool_finds_who_reflects_whom(ctx):
    """tools/scene_truth.py's mask: of two spheres side by side each shows the other near
    its inner edge, and neither (convex) ever reflects itself."""
    import importlib.util

    from helpers import ROOT

    spec = importlib.util.spec_from_file_location("scene_truth", ROOT / "tools" / "scene_truth.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    scene = scene_from_dict(
        {
            "camera": {"eye": [0, 0.5, 4], "target": [0, 0, 0], "fov_y": 40},
            "render": {"width": 128, "height": 96, "samples": 1},
            "objects": [
                {"shape": "sphere", "position": [-0.75, 0, 0], "scale": 0.7},
                {"shape": "sphere", "position": [0.75, 0, 0], "scale": 0.7},
            ],
        }
    )
    with Renderer(scene, context=ctx, float_output=True) as r:
        shown, hit = tool.seen_objects(scene, r)
    assert (hit[shown == 0] == 1).sum() > 5 and (hit[shown == 1] == 0).sum() > 5
    assert not (hit[shown >= 0] == shown[shown >= 0]).any()
    assert (hit[shown < 0] == -1).all()
    # the left sphere sees the right one on its right half only
    xs = np.nonzero((shown == 0) & (hit == 1))[1]
    assert xs.min() > np.nonzero(shown == 0)[1].mean()


@pytest.mark.slow
def test_scene_accuracy_writes_its_report(tmp_path):
    """`vkenv accuracy --scene`: the table of every approximation, a CSV and a plot, and
    the dynamic maps' error where objects see each other below the lecture's."""
    import csv

    from helpers import run_vkenv

    out = tmp_path / "s"
    res = run_vkenv(
        "accuracy", "--scene", "--size", "64", "--paths", "8", "--frames", "1", "--rows", "maps",
        "-q", "-o", out,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "s.md").read_text()
    assert "| environment only (the lecture) |" in text and "| dynamic maps, 3 bounces |" in text
    with open(tmp_path / "s.csv") as f:
        rows = {r["approximation"]: r for r in csv.DictReader(f)}
    from vkenv.accuracy.scene import APPROXIMATIONS, TRUTH_NOISE

    maps = [a.name for a in APPROXIMATIONS if a.reflections == "maps"]
    assert list(rows) == [TRUTH_NOISE, *maps]
    lecture = float(rows["environment only (the lecture)"]["error_other"])
    dynamic = float(rows["dynamic maps, 1 bounce"]["error_other"])
    assert dynamic < lecture
    # each row's signed bias beside its error, in the CSV and in its own table
    for r in rows.values():  # |sum of differences| <= sum of |differences|
        assert abs(float(r["bias_all"])) <= float(r["error_all"]) + 1e-6, r
    assert "Bias per class" in text and text.count("| dynamic maps, 3 bounces |") == 2
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_auto_truth_brdf_takes_the_own_brdf_where_mitsuba_runs_it_fast(monkeypatch):
    """``--truth-brdf auto``: a scene with glTF materials is measured against their own
    BRDF where Mitsuba runs JIT-compiled (an llvm or cuda variant named, or none named and
    an LLVM found: the llvm variant is taken), else against the principled BSDF (the
    plugin in the scalar variant is about 100x slower); a scene without them, principled."""
    from vkenv import truth

    monkeypatch.setattr(truth, "LLVM_LIBRARIES", ())
    assert truth.auto_brdf(False, {"VKENV_TRUTH_VARIANT": "llvm_ad_rgb"}) == ("principled", None)
    assert truth.auto_brdf(True, {"VKENV_TRUTH_VARIANT": "llvm_ad_rgb"}) == ("own", None)
    assert truth.auto_brdf(True, {"VKENV_TRUTH_VARIANT": "cuda_rgb"}) == ("own", None)
    assert truth.auto_brdf(True, {"VKENV_TRUTH_VARIANT": "scalar_rgb"}) == ("principled", None)
    assert truth.auto_brdf(True, {}) == ("principled", None)
    llvm = {"DRJIT_LIBLLVM_PATH": "/opt/llvm/libLLVM.so"}
    assert truth.auto_brdf(True, llvm) == ("own", "llvm_ad_rgb")
    monkeypatch.setattr(truth, "LLVM_LIBRARIES", (__file__,))  # a path that exists
    assert truth.auto_brdf(True, {}) == ("own", "llvm_ad_rgb")
