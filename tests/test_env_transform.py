"""Turning, re-orienting, mirroring and scaling the environment in the lookup
(`environment.rotation`, `up`, `mirror`, `intensity`, `convention`): the matrix against
each tool's own direction-to-uv formula, and the renders against the same environment
turned in its file instead."""

from __future__ import annotations

import numpy as np
import pytest

from vkenv.cubemap import direction_to_equirect_uv
from vkenv.scene import Environment
from vkenv.scenefile import scene_from_dict
from vkenv.transforms import environment_matrix, rotation


def _directions(n=2000):
    d = np.random.default_rng(3).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _wrap(a):
    return np.abs((a + 0.5) % 1 - 0.5)


@pytest.mark.parametrize(
    "convention,formula",
    [
        # Mitsuba 3's envmap: u = atan2(x, -z) / 2pi (no half turn), v = acos(y) / pi
        ("mitsuba", lambda x, y, z: (np.arctan2(x, -z) / (2 * np.pi), np.arccos(y) / np.pi)),
        # three.js equirectUv: u = atan2(z, x) / 2pi + 0.5, v = asin(y) / pi + 0.5, flipY
        (
            "threejs",
            lambda x, y, z: (np.arctan2(z, x) / (2 * np.pi) + 0.5, 0.5 - np.arcsin(y) / np.pi),
        ),
        # Blender's environment texture in its Z-up world, (xb, yb, zb) = (x, -z, y):
        # u = 0.5 - atan2(yb, xb) / 2pi, v (top row 0) = 0.5 - asin(zb) / pi
        (
            "blender",
            lambda x, y, z: (0.5 - np.arctan2(-z, x) / (2 * np.pi), 0.5 - np.arcsin(y) / np.pi),
        ),
    ],
)
def test_each_convention_reads_a_file_where_its_tool_does(convention, formula):
    d = _directions()
    u, v = direction_to_equirect_uv(d @ environment_matrix(Environment(convention=convention)).T)
    want_u, want_v = formula(*d.T)
    assert _wrap(u - want_u).max() < 1e-9 and np.abs(v - want_v).max() < 1e-9


def test_up_axis_rotation_and_mirror_matrices():
    m = environment_matrix(Environment(up="+z"))
    assert np.allclose(m @ [0, 1, 0], [0, 0, 1]) and np.allclose(m @ [0, 0, -1], [0, 1, 0])
    for up in ("+y", "-y", "+z", "-z", "+x", "-x"):
        m = environment_matrix(Environment(up=up))
        axis = {"x": 0, "y": 1, "z": 2}[up[1]]
        want = np.zeros(3)
        want[axis] = 1 if up[0] == "+" else -1
        assert np.allclose(m @ [0, 1, 0], want) and np.isclose(np.linalg.det(m), 1)
    # yaw 90: world direction d reads the data where d turned back by 90 degrees points
    m = environment_matrix(Environment(rotation=(90, 0, 0)))
    assert np.allclose(m, rotation((0, 1, 0), -90))
    m = environment_matrix(Environment(rotation=(10, 20, 30)))
    assert np.allclose(m @ m.T, np.eye(3))
    d = _directions()
    u0, v0 = direction_to_equirect_uv(d)
    u1, v1 = direction_to_equirect_uv(d @ environment_matrix(Environment(mirror=True)).T)
    assert _wrap(u1 - (1 - u0)).max() < 1e-9 and np.allclose(v0, v1)


def test_bad_transform_values_are_refused_naming_the_field():
    from vkenv.errors import SceneError

    for env, field in (
        ({"up": "z"}, "environment.up"),
        ({"intensity": 0}, "environment.intensity"),
        ({"rotation": [0, 400, 0]}, "environment.rotation"),
        ({"convention": "unity"}, "environment.convention"),
    ):
        with pytest.raises(SceneError, match=field.replace(".", r"\.")):
            scene_from_dict({"environment": env})


def _equirect(tmp_path, name, image):
    from vkenv.images import encode_rgbe

    path = tmp_path / name
    path.write_bytes(encode_rgbe(image.astype(np.float32)))
    return str(path)


def _render(ctx, source, **env):
    from vkenv import Renderer

    sc = scene_from_dict(
        {
            "environment": {"source": source, "size": 64, **env},
            "render": {"width": 64, "height": 48},
        }
    )
    with Renderer(sc, context=ctx, float_output=True) as r:
        return r.render()[..., :3]


@pytest.fixture(scope="module")
def image():
    v, u = np.meshgrid(np.linspace(0, 1, 64), np.linspace(0, 1, 128), indexing="ij")
    rng = np.random.default_rng(5)
    blobs = rng.random((64, 128, 3)) ** 8 * 3
    return np.stack([u, v, 1 - u * v], axis=-1) + blobs


@pytest.mark.vulkan
def test_yaw_in_the_lookup_is_the_file_turned(ctx, tmp_path, image):
    """yaw 90 on an equirect renders as the file with its columns rolled a quarter turn
    (world direction at u reads the data at u + 1/4): the cube is symmetric under a quarter
    turn about Y, so only float rounding of the lookup vectors separates the two."""
    turned = _render(ctx, _equirect(tmp_path, "e.hdr", image), rotation=[90, 0, 0])
    rolled = _render(ctx, _equirect(tmp_path, "r.hdr", np.roll(image, -32, axis=1)))
    assert np.abs(turned - rolled).max() / rolled.mean() < 1e-3


@pytest.mark.vulkan
def test_mirror_is_the_file_flipped_and_intensity_scales(ctx, tmp_path, image):
    path = _equirect(tmp_path, "e.hdr", image)
    mirrored = _render(ctx, path, mirror=True)
    flipped = _render(ctx, _equirect(tmp_path, "f.hdr", image[:, ::-1]))
    assert np.abs(mirrored - flipped).max() / flipped.mean() < 1e-3
    assert np.array_equal(_render(ctx, path, intensity=2.0), 2 * _render(ctx, path))


@pytest.mark.vulkan
def test_spin_keeps_camera_and_environment_still(ctx):
    """A spinning turntable of the default scene: the pixels no object covers in two
    frames are the same in both (to 1/255 in under 0.1% of them: the turned lookup vectors
    round differently), and the objects' pixels change."""
    from vkenv import Renderer, default_scene

    def spin(background):
        sc = default_scene().with_overrides(
            render={"width": 96, "height": 72}, environment={"background": background}
        )
        with Renderer(sc, context=ctx) as r:
            return list(r.turntable(3, spin=True))

    frames, bare = spin(True), spin(False)
    clear = bare[0][0, 0]
    empty = [np.all(b == clear, axis=-1) for b in bare]
    for f, e in zip(frames[1:], empty[1:], strict=True):
        sky = e & empty[0]
        assert 0.5 < sky.mean() < 0.95
        d = np.abs(f[sky].astype(int) - frames[0][sky].astype(int)).max(axis=-1)
        assert d.max() <= 1 and (d > 0).mean() < 1e-3
        moved = np.abs(f[~sky].astype(int) - frames[0][~sky].astype(int)).max(axis=-1)
        assert (moved > 8).mean() > 0.3


@pytest.mark.vulkan
@pytest.mark.parametrize(
    "source, method",
    [("sky", "prefiltered"), ("suns", "prefiltered-sun"), ("studio", "prefiltered-sun")],
)
def test_accuracy_references_follow_the_turned_environment(ctx, source, method):
    """The ground truth reads the same turned data as the render: the prefiltered map (and
    with HDR skies the suns split off per pixel) is as close to it with a turned,
    mirrored, scaled environment as without."""
    from vkenv.accuracy import default_methods, run_accuracy

    def worst(**env):
        sc = scene_from_dict(
            {
                "camera": {"eye": [0, 0.3, 3.2]},
                "environment": {"source": source, "size": 64, **env},
                "objects": [{"shape": "sphere"}],
            }
        )
        rows, _ = run_accuracy(
            sc,
            methods=default_methods((method,), prefilter_samples=(64,)),
            roughness=(0.3,),
            size=32,
            reference_samples=2048,
            frames=1,
            context=ctx,
        )
        return rows[0].rel_rmse, rows[0].rel_rmse_brdf

    plain = worst()
    turned = worst(rotation=[37, 20, 0], mirror=True, intensity=3.0)
    dimmed = worst(rotation=[-120, 0, 15], up="+z", intensity=0.2)
    for other in (turned, dimmed):
        assert other[0] < max(2 * plain[0], 0.03), (plain, other)
        assert other[1] < 1.5 * plain[1] + 0.02, (plain, other)


@pytest.mark.opengl
def test_the_gl_comparison_refuses_a_turned_environment():
    from vkenv.errors import GpuError
    from vkenv.gl import GLRenderer

    sc = scene_from_dict({"environment": {"rotation": [10, 0, 0]}})
    with pytest.raises(GpuError, match=r"environment\.rotation"):
        GLRenderer(sc)


@pytest.mark.vulkan
def test_mirror_flips_the_file_and_the_rotation_then_turns_it(ctx, tmp_path, image):
    """Mirror and yaw together: the file is flipped first (the mirror is the data's), then
    the flipped sky is turned by the yaw in the world; the other order is the flipped
    file turned the other way (the two do not commute), which nothing checked."""
    path = _equirect(tmp_path, "e.hdr", image)
    both = _render(ctx, path, mirror=True, rotation=[90, 0, 0])
    flipped = image[:, ::-1]
    right = _render(ctx, _equirect(tmp_path, "fr.hdr", np.roll(flipped, -32, axis=1)))
    wrong = _render(ctx, _equirect(tmp_path, "fw.hdr", np.roll(flipped, 32, axis=1)))
    assert np.abs(both - right).max() / right.mean() < 1e-3
    assert np.abs(both - wrong).max() / wrong.mean() > 0.1


def _blender_uv(d_blender: np.ndarray, mapping_deg: tuple[float, float, float]) -> tuple:
    """Blender's world: a Mapping node (Point, rotation X, Y, Z in degrees, Euler XYZ: the
    vector turned about X, then Y, then Z) in front of an Environment Texture
    (equirectangular: u = -atan2(y, x) / 2pi + 0.5, v = atan2(z, hypot(x, y)) / pi + 0.5
    counted from the bottom row), as a top-row-0 v like vkenv's."""
    rx, ry, rz = np.radians(mapping_deg)
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    r_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    r_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    r_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    x, y, z = (d_blender @ (r_z @ r_y @ r_x).T).T
    u = -np.arctan2(y, x) / (2 * np.pi) + 0.5
    v = np.arctan2(z, np.hypot(x, y)) / np.pi + 0.5
    return u, 1 - v


@pytest.mark.parametrize("theta", [-170.0, -90.0, -35.0, 0.0, 12.5, 90.0, 135.0, 180.0])
def test_blenders_mapping_z_is_minus_the_yaw(theta):
    """docs/conventions.md's recipe: Blender's world with a Mapping node's Z rotation = θ
    is `--env-convention blender --env-rotation -θ,0,0`, every direction reading the same
    texel; its X rotation = α is pitch -α, its Y rotation = β is roll +β (vkenv's -Z is
    Blender's +Y)."""
    d = _directions()
    to_blender = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])  # (x, y, z) -> (x, -z, y)
    for mapping, rotation_ in (
        ((0, 0, theta), (-theta, 0, 0)),
        ((theta / 2, 0, 0), (0, -theta / 2, 0)),
        ((0, theta, 0), (0, 0, theta)),
    ):
        want_u, want_v = _blender_uv(d @ to_blender.T, mapping)
        env = Environment(convention="blender", rotation=rotation_)
        u, v = direction_to_equirect_uv(d @ environment_matrix(env).T)
        assert _wrap(u - want_u).max() < 1e-9 and np.abs(v - want_v).max() < 1e-9, mapping


def test_blenders_combined_mapping_is_not_three_numbers_of_vkenvs():
    """Blender turns X, then Y, then Z; vkenv roll, then pitch, then yaw (about Y): with
    two axes at once the single-axis recipe no longer holds (the docs say so)."""
    d = _directions()
    to_blender = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    want_u, _ = _blender_uv(d @ to_blender.T, (30, 0, 60))
    u, _ = direction_to_equirect_uv(
        d @ environment_matrix(Environment(convention="blender", rotation=(-60, -30, 0))).T
    )
    assert _wrap(u - want_u).max() > 0.01
