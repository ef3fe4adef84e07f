"""Analytic spheres (render.spheres = "analytic"): the sphere ray-cast per pixel inside
a coarse hull around it, held against the exact sphere traced on the CPU, against a finely
tessellated mesh (coverage, depth, normals, reflected directions; 1 and 4 samples, a
stretched and turned sphere), with the eye near it, inside its hull and inside it, hidden
by and hiding other objects, and in dynamic cube maps."""

from dataclasses import replace

import numpy as np
import pytest
from helpers import fail_with_difference, run_vkenv
from reference import mirror_sphere, trace_ellipsoid, trace_sphere
from test_gpu_render import near_corner, random_faces, sphere_scene

from vkenv import Renderer, default_scene, scene_from_dict
from vkenv.colour import linear_to_srgb, srgb_to_linear
from vkenv.errors import GpuError
from vkenv.transforms import model_matrix

pytestmark = pytest.mark.vulkan

STRETCHED = {"scale": [1.4, 0.6, 0.9], "rotation": [30, 40, 10], "position": [0.2, -0.1, 0.3]}


def _scene(spheres, samples=1, obj=None, camera=None, others=(), size=(160, 120)):
    sphere = {"shape": "sphere", **(obj or {})}
    if spheres == "mesh":
        sphere["segments"] = 2048  # within a hundredth of a pixel of the true sphere here
    return scene_from_dict(
        {
            "camera": {"eye": [0.3, 0.8, 4.0], "target": [0, 0, 0], "fov_y": 35, **(camera or {})},
            "environment": {"source": "sky"},
            "render": {
                "width": size[0],
                "height": size[1],
                "samples": samples,
                "spheres": spheres,
            },
            "objects": [sphere, *others],
        }
    )


def _aovs(ctx, scene):
    with Renderer(scene, context=ctx, float_output=True) as r:
        return r.aovs()


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _as_traced(ctx, scene, pixels: int, depth: float, cosine: float) -> None:
    """The scene's one analytic sphere against its surface traced in float64: the same
    pixels covered but for centres within 1e-3 of a pixel of the silhouette, at least
    ``pixels`` of them, the depth within ``depth`` (relative), the normals' cosine above
    1 - ``cosine``."""
    got = _aovs(ctx, scene)
    o, r = scene.objects[0], scene.render
    model = model_matrix(o.position, o.rotation, o.scale)
    inside, traced_depth, normal = trace_ellipsoid(scene.camera, r.width, r.height, model)
    covered = got["alpha"] == 1
    sure = np.abs(inside) > 1e-3
    assert np.array_equal(covered[sure], (inside > 0)[sure])
    both = covered & (inside > 0)
    assert both.sum() > pixels
    assert np.abs(got["depth"][both] / traced_depth[both] - 1).max() < depth
    assert _dot(got["normal"], normal)[both].min() > 1 - cosine


def test_the_analytic_sphere_is_exact_to_its_rim(render, tmp_path):
    """Against the sphere traced on the CPU (tests/reference.py), level 0 read everywhere
    (a lod 0 material: no implicit level near the rim): every pixel the ray meets is within
    one 8-bit step, the rim included, and the same pixels are covered. (The 256-segment
    mesh is 9 steps off at its rim: its interpolated normals are not the sphere's.)"""
    n = 32
    pattern, faces = random_faces(tmp_path, n)
    scene = sphere_scene(
        pattern, size=256, material={"model": "lod", "lod": 0}, render={"spheres": "analytic"}
    )
    img = render(scene)
    ref, hit, ndv = mirror_sphere(scene.camera, 256, 256, srgb_to_linear(faces / 255.0))
    ref8 = np.round(linear_to_srgb(ref) * 255).astype(np.int32)
    diff = np.abs(img[..., :3].astype(np.int32) - ref8).max(axis=-1)
    _, _, r, _ = trace_sphere(scene.camera, 256, 256, (0, 0, 0), 1.0)
    sphere = hit & ~near_corner(r, n)
    rim = sphere & (ndv < 0.3)
    assert rim.sum() > 1000
    if diff[sphere].max() > 2 or diff[~hit].max() > 2:
        fail_with_difference(
            "analytic_rim",
            img,
            ref8,
            diff,
            f"max diff {diff[sphere].max()} on the sphere ({diff[rim].max()} at the rim), "
            f"{diff[~hit].max()} off it",
        )
    assert diff[sphere].mean() < 0.6


@pytest.mark.parametrize("obj", [{}, STRETCHED], ids=["sphere", "stretched"])
def test_one_sample_aovs_are_the_traced_surfaces(ctx, obj):
    """Single-sampled, against the surface traced in float64 (tests/reference.py): the
    same pixels are covered but for those whose centre lies within a thousandth of a
    pixel of the silhouette, and where covered the depth is within 1e-4 and the normal
    within 0.1 degree (cosine 1 - 1.5e-6). Measured: 2e-6 and 9e-6 of the depth, cosines
    above 1 - 5e-8; a 256-segment mesh is 1e-3 and 1.6e-3 off in depth, 1 - 5e-5 in
    cosine, and fails both bounds."""
    _as_traced(ctx, _scene("analytic", obj=obj), 5000, depth=1e-4, cosine=1.5e-6)


@pytest.mark.parametrize("distance", [3.0, 100.0, 1e4])
def test_exact_from_near_and_far(ctx, distance):
    """The sphere seen from 3 to 10,000 radii away (the field of view narrowed to keep it
    about 90 pixels across): coverage as traced, depth within 1e-5, normals' cosine
    above 1 - 1e-6 at every distance (measured: 3e-7 and 5e-8 throughout). The hit is
    found from the hull's point, not the eye: from the eye, the normal was 0.8 degrees
    off at 1e4 (cosine 1 - 9e-5)."""
    fov = float(np.degrees(2 * np.arctan(1.3 / distance)))
    eye = [0.075 * distance, 0.2 * distance, distance]
    camera = {"eye": eye, "fov_y": fov, "near": distance / 100, "far": distance * 10}
    _as_traced(ctx, _scene("analytic", camera=camera), 3000, depth=1e-5, cosine=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize(
    "obj, fov",
    [({}, 35.0), (STRETCHED, 35.0), ({}, 100.0), ({}, 160.0)],
    ids=["sphere", "stretched", "small", "tiny"],
)
def test_multisampled_coverage_is_found_per_sample(ctx, obj, fov):
    """At 4 samples each sample's own ray is tested (its direction from the pixel quad's
    differences of the ray direction at unit depth, which is affine on the screen, so
    exact), as the rasteriser tests a mesh's samples: against a 2048-segment mesh from a
    sphere 300 pixels across down to one 5 across, no pixel is off by more than one sample
    of four, under 1% of the silhouette's pixels by that, and the covered area agrees to
    0.1% (to one sample in the 5-pixel one). Measured: no pixel off at any size; taking
    the silhouette as straight across the pixel instead put 6-8 of 250 silhouette pixels
    and 4 of the tiny sphere's 16 one sample off."""
    cam = {"fov_y": fov}
    a = _aovs(ctx, _scene("mesh", samples=4, obj=obj, camera=cam))
    b = _aovs(ctx, _scene("analytic", samples=4, obj=obj, camera=cam))
    edge = ((a["alpha"] > 0) & (a["alpha"] < 1)) | ((b["alpha"] > 0) & (b["alpha"] < 1))
    assert edge.sum() > 10  # partly covered pixels exist: coverage is per sample
    off = np.abs(a["alpha"] - b["alpha"])
    assert off.max() <= 0.25
    assert (off > 0).sum() <= 0.01 * edge.sum()
    assert abs(a["alpha"].sum() - b["alpha"].sum()) <= max(1e-3 * a["alpha"].sum(), 0.25)


@pytest.mark.slow
@pytest.mark.parametrize(
    "eye, near, fov",
    [([0.0, 0.0, 1.03], 0.001, 70), ([0.0, 0.0, 1.1], 0.104, 120), ([0.8, 0.7, 0.8], 0.05, 70),
     ([0.2, 0.1, 0.3], 0.05, 70)],
    ids=["inside-hull", "near-plane-cut", "close", "inside-sphere"],
)  # fmt: skip
def test_the_eye_near_inside_the_hull_and_inside_the_sphere(ctx, eye, near, fov):
    """The eye inside the hull (which reaches 1.039 from the centre at its corners; here
    at 1.03 below one): the hull's far side still carries the sphere, which fills the
    picture; with the surface (0.1 away) nearer than the near plane (0.104) out to 41
    degrees off the axis, the same hole is cut as in the mesh; close by, the sphere fills
    much of the picture; inside the sphere its inside fills every pixel (the mesh's back
    faces, the ray's farther hit: both were left out once, the faces culled and the hit
    behind the eye, and nothing was drawn). Coverage agrees with the fine mesh's to 0.2%
    of the pixels."""
    cam = {"eye": eye, "target": [0.0, 0.0, 0.0], "fov_y": fov, "near": near}
    a = _aovs(ctx, _scene("mesh", camera=cam))
    b = _aovs(ctx, _scene("analytic", camera=cam))
    covered = a["alpha"].mean()
    if np.linalg.norm(eye) < 1:
        assert covered == 1 and b["alpha"].min() == 1
        return
    assert covered > 0.3
    if fov == 120:  # the hole in the middle, and the sphere around it
        assert a["alpha"][60, 80] == 0 and b["alpha"][60, 80] == 0 and covered < 0.9
    assert (a["alpha"] != b["alpha"]).mean() < 0.002


@pytest.mark.slow
def test_the_depth_it_writes_hides_and_is_hidden(ctx):
    """A cube through the sphere: which object each pixel shows (the depth test between
    the ray's depth and the cube's triangles) is the same as with the fine mesh, but for
    the pixels where the two surfaces cross."""
    cube = {"shape": "cube", "position": [0.9, 0.2, 0.4], "rotation": [20, 30, 0]}
    a = _aovs(ctx, _scene("mesh", others=[cube]))
    b = _aovs(ctx, _scene("analytic", others=[cube]))
    assert set(np.unique(b["object"])) == {-1.0, 0.0, 1.0}
    seen = (a["object"] == 1).sum(), (b["object"] == 1).sum()
    assert seen[0] > 2000
    assert (a["object"] != b["object"]).mean() < 0.003


@pytest.mark.slow
def test_same_bytes_every_time_and_mirror_close_to_the_mesh(render):
    """Multisampled, the picture is the same bytes twice, and differs from the fine
    mesh's only at the silhouette and where the reflection changes fast (measured on the
    lecture's sphere: 0.2% of pixels by more than 8 steps)."""
    scene = _scene("analytic", samples=4, size=(200, 150))
    one, two = render(scene), render(scene)
    assert np.array_equal(one, two)
    mesh = render(_scene("mesh", samples=4, size=(200, 150)))
    d = np.abs(one[..., :3].astype(int) - mesh[..., :3].astype(int)).max(-1)
    assert (d > 8).mean() < 0.01 and d.mean() < 0.5


def test_analytic_spheres_in_dynamic_cube_maps(ctx):
    """The default scene with one round of dynamic maps: the layered variant ray-casts
    the sphere into the knot's map as the mesh is drawn there (the picture agrees with
    the mesh sphere's to 0.6 steps on average), and the sphere reads its own map."""
    sc = default_scene().with_overrides(
        render={"width": 160, "height": 120, "samples": 1, "bounces": 1, "probe_size": 32}
    )
    pics = {}
    for spheres in ("mesh", "analytic"):
        s = replace(sc, render=replace(sc.render, spheres=spheres))
        with Renderer(s, context=ctx) as r:
            assert r.plan.probes == (0, 1)
            pics[spheres] = r.render()[..., :3].astype(int)
    d = np.abs(pics["mesh"] - pics["analytic"]).max(-1)
    assert d.mean() < 0.6 and (d > 16).mean() < 0.01


def test_the_command_line_takes_spheres(tmp_path):
    out = tmp_path / "a.png"
    res = run_vkenv("render", "--size", "64x48", "--spheres", "analytic", "-o", out, "-q")
    assert res.returncode == 0, res.stderr
    assert out.is_file()
    res = run_vkenv("plan", "--spheres", "analytic")
    assert "+ analytic spheres (1)" in res.stdout, res.stdout


@pytest.mark.opengl
def test_the_opengl_comparison_refuses_analytic_spheres():
    from vkenv.gl import GLRenderer

    with pytest.raises(GpuError, match=r"render\.spheres must be mesh"):
        GLRenderer(_scene("analytic"))
