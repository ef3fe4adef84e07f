"""Property-based tests (hypothesis) of the CPU-side numerics every path relies on."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vkenv import cubemap
from vkenv.transforms import look_at, perspective

# Components from subnormal to huge, with both signed zeros.
component = st.one_of(
    st.floats(min_value=-1e300, max_value=1e300, allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1e-310, -1e-310, 1e300, -1e300]),
)
vector = st.tuples(component, component, component).filter(lambda v: any(c != 0 for c in v))
anything = st.floats(allow_nan=True, allow_infinity=True)
SETTINGS = settings(max_examples=300, deadline=None)


def unit(v):
    v = np.asarray(v, np.float64)
    v = v / np.max(np.abs(v))  # scale first: squares of 1e300 overflow, of 1e-310 vanish
    return v / np.linalg.norm(v)


@SETTINGS
@given(vector)
def test_every_direction_has_one_face_and_coordinates_in_range(v):
    face, s, t = cubemap.direction_to_face_st(np.array([v]))
    assert 0 <= face[0] <= 5
    assert 0.0 <= s[0] <= 1.0 and 0.0 <= t[0] <= 1.0
    back = cubemap.face_st_to_direction(face, s, t)[0]
    np.testing.assert_allclose(back, unit(v), atol=1e-12)


@SETTINGS
@given(vector, st.integers(1, 4096))
def test_texel_indices_stay_on_the_face(v, n):
    face, i, j = cubemap.direction_to_texel(np.array([v]), n)
    assert 0 <= i[0] < n and 0 <= j[0] < n and 0 <= face[0] <= 5


@SETTINGS
@given(st.integers(1, 64), st.integers(0, 5), st.data())
def test_texel_centres_map_to_their_own_texel(n, f, data):
    i, j = data.draw(st.integers(0, n - 1)), data.draw(st.integers(0, n - 1))
    d = cubemap.face_st_to_direction(f, np.array([(j + 0.5) / n]), np.array([(i + 0.5) / n]))
    face, ii, jj = cubemap.direction_to_texel(d, n)
    assert (face[0], ii[0], jj[0]) == (f, i, j)


@given(st.floats(1e-300, 1e300), st.sampled_from([1.0, -1.0]), st.sampled_from([1.0, -1.0]))
def test_exact_ties_go_to_x_then_y_and_signed_zero_follows_its_sign(m, sx, sy):
    f = cubemap.select_face(np.array([[sx * m, sy * m, 0.0], [0.0, sy * m, -m], [-0.0, -0.0, m]]))
    assert f[0] == (0 if sx > 0 else 1)  # |x| = |y|: x wins
    assert f[1] == (2 if sy > 0 else 3)  # |y| = |z|: y wins
    assert f[2] == 4
    assert cubemap.select_face(np.array([[-0.0, -0.0, -0.0]]))[0] == 1  # all zero: -X


@SETTINGS
@given(vector, vector)
def test_reflect_keeps_length_and_is_an_involution(v, n):
    vu, nu = unit(v), unit(n)
    r = cubemap.reflect(vu, nu)
    np.testing.assert_allclose(np.linalg.norm(r), 1.0, atol=1e-12)
    np.testing.assert_allclose(cubemap.reflect(r, nu), vu, atol=1e-12)


@SETTINGS
@given(vector, st.tuples(anything, anything, anything), st.booleans(), vector)
def test_safe_reflect_is_finite_unit_and_on_the_viewers_side(v, n, front, g):
    r = cubemap.safe_reflect(np.array(v), np.array(n), front, face=unit(g))
    assert np.all(np.isfinite(r))
    np.testing.assert_allclose(np.linalg.norm(r), 1.0, atol=1e-9)
    vu, gu = unit(v), unit(g)
    if abs(gu @ vu) < 1e-9:
        # A face seen exactly edge-on has no front: either side is the viewer's.
        assert abs(r @ gu) >= cubemap.GRAZING * 0.5
        return
    gu = -gu if gu @ vu > 0 else gu
    assert r @ gu >= cubemap.GRAZING * 0.5  # above the triangle's plane, facing the viewer


@SETTINGS
@given(vector, vector)
def test_safe_reflect_is_plain_reflect_for_normals_facing_the_viewer(v, n):
    vu, nu = unit(v), unit(n)
    if nu @ vu > -0.01:
        nu = nu - 2 * (nu @ vu) * vu  # mirror it to face the viewer
        nu = nu if nu @ vu < -0.01 else -vu
    np.testing.assert_allclose(cubemap.safe_reflect(vu, nu), cubemap.reflect(vu, nu), atol=1e-12)


@SETTINGS
@given(
    st.floats(-7, 5),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
)
def test_look_at_is_a_rigid_motion_at_any_scale(exp, eye, target):
    scale = 10.0**exp
    eye, target = np.array(eye) * scale, np.array(target) * scale
    if np.linalg.norm(target - eye) < 1e-3 * scale:
        return
    f = (target - eye) / np.linalg.norm(target - eye)
    if abs(f[1]) > 0.999:
        return  # up is parallel to the view: rejected by look_at with a clear error
    m = look_at(eye, target, (0, 1, 0))
    np.testing.assert_allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(m @ [*eye, 1.0], [0, 0, 0, 1], atol=1e-9 * scale)
    ahead = m @ [*target, 1.0]
    assert ahead[2] < 0  # the camera looks down its -Z axis


@SETTINGS
@given(
    st.floats(1e-7, 1.0),
    st.floats(10, 1e9) | st.just(float("inf")),
    st.floats(1, 179),
    st.floats(0.01, 100),
)
def test_reversed_depth_is_finite_monotonic_and_in_range(near, far, fov, aspect):
    p = perspective(fov, aspect, near, far)
    assert np.all(np.isfinite(p))
    far_eval = min(far, 1e9)
    ds = np.geomspace(near, far_eval, 9)
    clip = p @ np.stack([np.zeros(9), np.zeros(9), -ds, np.ones(9)])
    depth = clip[2] / clip[3]
    assert np.all(np.diff(depth) <= 0)  # farther is smaller: reversed depth
    assert depth[0] == np.float64(1.0) or abs(depth[0] - 1) < 1e-9
    assert np.all((depth >= -1e-12) & (depth <= 1 + 1e-9))


@SETTINGS
@given(vector)
def test_equirect_round_trip(v):
    d = unit(v)
    u, w = cubemap.direction_to_equirect_uv(np.array([d]))
    assert 0 <= u[0] <= 1 and 0 <= w[0] <= 1
    np.testing.assert_allclose(cubemap.equirect_uv_to_direction(u, w)[0], d, atol=1e-7)
