"""The cube-map and equirect conventions of docs/conventions.md, without a GPU."""

import numpy as np
import pytest

from vkenv import cubemap


@pytest.mark.parametrize(
    ("d", "face", "s", "t"),
    [
        # Face centres, then points chosen so that sc and tc are both non-zero: each pins one row
        # of the specification's table (sc, tc for the face's major axis).
        ((1, 0, 0), 0, 0.5, 0.5),
        ((-1, 0, 0), 1, 0.5, 0.5),
        ((0, 1, 0), 2, 0.5, 0.5),
        ((0, -1, 0), 3, 0.5, 0.5),
        ((0, 0, 1), 4, 0.5, 0.5),
        ((0, 0, -1), 5, 0.5, 0.5),
        ((1, 0.5, 0.25), 0, (-0.25 + 1) / 2, (-0.5 + 1) / 2),  # +X: sc = -z, tc = -y
        ((-1, 0.5, 0.25), 1, (0.25 + 1) / 2, (-0.5 + 1) / 2),  # -X: sc = +z, tc = -y
        ((0.25, 1, 0.5), 2, (0.25 + 1) / 2, (0.5 + 1) / 2),  # +Y: sc = +x, tc = +z
        ((0.25, -1, 0.5), 3, (0.25 + 1) / 2, (-0.5 + 1) / 2),  # -Y: sc = +x, tc = -z
        ((0.25, 0.5, 1), 4, (0.25 + 1) / 2, (-0.5 + 1) / 2),  # +Z: sc = +x, tc = -y
        ((0.25, 0.5, -1), 5, (-0.25 + 1) / 2, (-0.5 + 1) / 2),  # -Z: sc = -x, tc = -y
    ],
)
def test_face_table_matches_the_vulkan_specification(d, face, s, t):
    f, ss, tt = cubemap.direction_to_face_st(np.array([d], float))
    assert (f[0], ss[0], tt[0]) == (face, pytest.approx(s), pytest.approx(t))


def test_face_st_round_trips_through_direction():
    rng = np.random.default_rng(1)
    d = rng.normal(size=(5000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    f, s, t = cubemap.direction_to_face_st(d)
    np.testing.assert_allclose(cubemap.face_st_to_direction(f, s, t), d, atol=1e-12)


def test_texel_directions_select_their_own_face_and_texel():
    n = 8
    d = cubemap.face_texel_directions(n)
    f, s, t = cubemap.direction_to_face_st(d.reshape(-1, 3))
    faces, rows, cols = np.meshgrid(range(6), range(n), range(n), indexing="ij")
    assert np.array_equal(f, faces.ravel())
    np.testing.assert_allclose(s, (cols.ravel() + 0.5) / n)
    np.testing.assert_allclose(t, (rows.ravel() + 0.5) / n)


def test_ties_go_to_x_then_y():
    f = cubemap.select_face(np.array([[1, 1, 1], [0, 1, 1], [-1, 1, 0]], float))
    assert list(f) == [0, 2, 1]


def test_equirect_centre_looks_down_minus_z_and_row_zero_is_up():
    u, v = cubemap.direction_to_equirect_uv(np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], float))
    np.testing.assert_allclose(u[[0, 2]], [0.5, 0.75])
    np.testing.assert_allclose(v[[0, 1, 2]], [0.5, 0.0, 0.5])


def test_equirect_round_trip():
    rng = np.random.default_rng(2)
    u, v = rng.random(1000), rng.uniform(0.01, 0.99, 1000)
    u2, v2 = cubemap.direction_to_equirect_uv(cubemap.equirect_uv_to_direction(u, v))
    np.testing.assert_allclose(u2, u, atol=1e-12)
    np.testing.assert_allclose(v2, v, atol=1e-12)


def test_mip_levels_is_log2_plus_one():
    from vkenv.formats import mip_levels

    assert [mip_levels(n) for n in (1, 2, 3, 256, 1000, 1024)] == [1, 2, 2, 9, 10, 11]
    with pytest.raises(ValueError):
        mip_levels(0)


def test_bilinear_lookup_is_exact_at_texel_centres_and_seamless_at_edges():
    n = 4
    faces = np.random.default_rng(3).random((6, n, n, 3))
    d = cubemap.face_texel_directions(n)
    np.testing.assert_allclose(cubemap.sample_cube_bilinear(faces, d), faces, atol=1e-12)
    # On the edge between +X and +Z both faces' edge texels weigh in equally when seamless.
    edge = cubemap.face_st_to_direction(4, np.array([1.0]), np.array([(1 + 0.5) / n]))
    got = cubemap.sample_cube_bilinear(faces, edge)[0]
    np.testing.assert_allclose(got, 0.5 * faces[4, 1, n - 1] + 0.5 * faces[0, 1, 0], atol=1e-9)
    clamped = cubemap.sample_cube_bilinear(faces, edge, seamless=False)[0]
    f = cubemap.select_face(edge)[0]
    np.testing.assert_allclose(clamped, faces[f, 1, n - 1 if f == 4 else 0], atol=1e-9)


def test_reflect_matches_glsl_definition():
    v = np.array([0.0, 0.0, -1.0])
    n = np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5)])
    np.testing.assert_allclose(cubemap.reflect(v, n), [1.0, 0.0, 0.0], atol=1e-12)
