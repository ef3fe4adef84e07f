"""The path tracer's own truth of glTF's metal-rough BRDF (`vkenv.truth_pbr.own_bsdf`, the
``vkenv_metal_rough`` Mitsuba plugin): known answers in a white furnace, Mitsuba's own
microfacets for a metal, and traced rays converging to it where Mitsuba's principled BSDF
(Disney's diffuse) cannot be their truth."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest
from helpers import ROOT, coat_normal_spheres, interior

pytest.importorskip("mitsuba")

from vkenv.accuracy.measure import view_rays
from vkenv.accuracy.pbr import sphere_scene
from vkenv.materials import Material
from vkenv.pbr import split_sum_table, table_lookup
from vkenv.truth import LLVM_LIBRARIES, path_trace

pytestmark = pytest.mark.vulkan


@pytest.mark.parametrize("roughness", [0.1, 0.5, 1.0])
def test_a_white_dielectric_of_its_own_brdf_is_white_in_a_white_furnace(white, roughness):
    """White dielectric, light 1 everywhere, one bounce: the specular's directional
    albedo E(n.v) plus the diffuse's (1 - E(n.v)) is 1 at every pixel (measured: the
    interior's mean 0.995-0.998 at 64 paths). Mitsuba's principled is not (Disney's
    diffuse brightens at grazing angles and is not dimmed by the specular: measured
    1.033-1.056), which is why it cannot be the traced rays' truth for a dielectric."""
    sc = sphere_scene(white, 0.0, (1.0, 1.0, 1.0), roughness, 16)
    own = path_trace(sc, samples=64, max_depth=2, brdf="own")
    inner = interior(own.sum(-1) > 0)  # the silhouette's pixels are partly background
    assert abs(own[inner].mean() - 1) < 0.01, own[inner].mean()


def test_a_metal_of_its_own_brdf_is_mitsubas_principled_metal():
    """A gold metal at roughness 0.5 in the studio: Schlick's Fresnel from the base
    colour, GGX and separable Smith, as Mitsuba's principled computes a metal, drawn by
    the plugin's own visible normals (measured: the sums over the sphere equal to 1e-7,
    the two drawing the same directions). A wrong D, G1, Fresnel or sampling density
    moves it by percents."""
    sc = sphere_scene("studio", 1.0, (1.0, 0.78, 0.34), 0.5, 24)
    own = path_trace(sc, samples=64, max_depth=2, brdf="own")
    principled = path_trace(sc, samples=64, max_depth=2)
    lit = principled.sum(-1) > 0
    ratio = own[lit].sum(0) / principled[lit].sum(0)
    assert np.abs(ratio - 1).max() < 0.01, ratio


def _sphere_n_dot_v(scene) -> tuple[np.ndarray, np.ndarray]:
    """n.v at each pixel's centre on the unit sphere at the origin, and where the rays
    meet it."""
    d = view_rays(scene).astype(np.float64)
    e = np.asarray(scene.camera.eye, np.float64)
    b = d @ e
    h = b * b - (e @ e - 1.0)
    t = -b - np.sqrt(np.maximum(h, 0.0))
    n = e + t[..., None] * d
    return -np.einsum("ijk,ijk->ij", n, d), h > 0


@pytest.mark.parametrize("coat", [(1.0, 0.0), (0.6, 0.5)])
def test_a_coat_of_its_own_brdf_in_a_white_furnace_is_the_layerings_albedo(white, coat):
    """A white dielectric (its own BRDF's albedo 1) under a clear coat of strength f and
    roughness r, in light 1: each pixel is 1 - f F(n.v) + f (0.04 A + B)(n.v, r), as
    traced rays make it (tests/test_traced_pbr.py) — measured: the interior's mean within
    0.2% of it at 64 paths. The coat left undimming the base is 3-5% bright."""
    f, rough = coat
    sc = sphere_scene(white, 0.0, (1.0, 1.0, 1.0), 0.4, 16)
    m = Material(model="clearcoat", base_colour=(1.0, 1.0, 1.0), metallic=0.0, roughness=0.4,
                 clearcoat=f, clearcoat_roughness=rough, multiscatter=False)  # fmt: skip
    sc = replace(sc, objects=(replace(sc.objects[0], material=m),))
    own = path_trace(sc, samples=64, max_depth=2, brdf="own").astype(np.float64)
    nv, hit = _sphere_n_dot_v(sc)
    inner = interior(hit) & (nv > 0.2)
    ab = table_lookup(split_sum_table(), nv[inner], np.full(inner.sum(), rough))
    want = 1 - f * (0.04 + 0.96 * (1 - nv[inner]) ** 5) + f * (0.04 * ab[:, 0] + ab[:, 1])
    bias = (own[inner] - want[:, None]).sum(0) / want.sum()
    assert np.abs(bias).max() < 0.005, bias


CONVERGES = """
import sys
from dataclasses import replace
import numpy as np
sys.path.insert(0, "tests")
from helpers import interior
from vkenv.accuracy.pbr import _bias, _render_traced, sphere_scene
from vkenv.truth import path_trace
sc = sphere_scene("studio", 0.0, (0.7, 0.05, 0.04), 0.5, 32)
own = path_trace(sc, samples=2048, max_depth=2, brdf="own")
principled = path_trace(sc, samples=2048, max_depth=2)
traced, _ = _render_traced(sc, None)
lit = own.sum(-1) > 0
print(_bias(traced, own, lit), _bias(traced, principled, lit))
gold = sphere_scene("studio", 1.0, (1.0, 0.78, 0.34), 0.5, 32)
coat = replace(gold.objects[0].material, model="clearcoat", clearcoat=1.0,
               clearcoat_roughness=0.3, multiscatter=False)
gold = replace(gold, objects=(replace(gold.objects[0], material=coat),))
own = path_trace(gold, samples=2048, max_depth=2, brdf="own")
traced, _ = _render_traced(gold, None)
print(_bias(traced, own, interior(own.sum(-1) > 0)))
"""


@pytest.mark.slow
@pytest.mark.skipif(
    not any(os.path.exists(p) for p in LLVM_LIBRARIES), reason="needs LLVM >= 16 (libllvm19)"
)
def test_a_traced_dielectric_and_coat_converge_to_their_own_brdf():
    """The red dielectric sphere of `vkenv accuracy --pbr` at roughness 0.5, traced (64
    paths x 16 passes): against its own BRDF it is unbiased (measured +0.7% here, 32x32
    and 2048 paths; +0.1% at 64x64 and 4096), against Mitsuba's principled 5.2% dark, the
    model's difference; and the gold metal at 0.5 under a clear coat of roughness 0.3 in
    the interior (the silhouette's coverage aside) against its own layering, unbiased
    (measured +0.9%). Mitsuba's llvm variant, in a process of its own: a variant is the
    whole process's."""
    env = {**os.environ, "VKENV_TRUTH_VARIANT": "llvm_ad_rgb"}
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(CONVERGES)], env=env,
                         cwd=ROOT, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    own, principled, coat = (float(x) for x in out.stdout.split()[-3:])
    assert abs(own) < 0.015, own
    assert principled < -0.03, principled
    assert abs(coat) < 0.02, coat


def _glb_truth(tmp_path, name: str) -> np.ndarray:
    """The own truth of glTF sphere ``name`` (turned) alone in the sky, 24x24, 16 paths."""
    from vkenv import scene_from_dict

    sc = scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.0], "target": [0, 0, 0], "fov_y": 30},
            "environment": {"source": "sky", "size": 64, "background": False},
            "render": {"width": 24, "height": 24, "samples": 1},
            "objects": [{"mesh": name, "rotation": [20, 50, -15], "scale": 0.9}],
        },
        base_dir=tmp_path,
    )
    return path_trace(sc, samples=16, max_depth=2, brdf="own")


def test_the_own_truth_bends_each_lobe_by_its_own_normal_map(tmp_path):
    """A coated glTF sphere whose normal map and coat normal map are one tilted texel
    renders in the own truth as the same coated sphere with its vertex normals bent that
    way (measured 3.7% apart at 16 paths: the two draw differently), where with the coat's
    map left out (the coat on the smooth normal, the base bent) it is 16% off: the plugin
    bends the base's and the coat's normals each by its own map. Its tangents' bitangent
    sign is +1: Mitsuba builds the frame from the uv (n x dp/du), whatever sign a file
    declares, so a mirrored frame (w -1) is bent wrong in either truth (measured 23%;
    docs/pbr.md)."""
    # the bitangent cross(n, t): Mitsuba's frames ignore a file's bitangent sign
    bumped, base_only, want = (_glb_truth(tmp_path, n) for n in
                               coat_normal_spheres(tmp_path, sign=1.0))  # fmt: skip
    m = interior(want.sum(-1) > 0)
    diff = np.abs(bumped - want)[m].sum() / want[m].sum()
    smooth = np.abs(base_only - want)[m].sum() / want[m].sum()
    assert diff < 0.05 < 0.1 < smooth, (diff, smooth)
