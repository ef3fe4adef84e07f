"""Built-in shapes and mesh loading."""

import numpy as np
import pytest

from vkenv import MeshError, geometry


def _face_normals(m):
    p, t = m.positions.astype(np.float64), m.indices
    return np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])


@pytest.mark.parametrize("shape", geometry.SHAPES)
def test_builtin_shapes_wind_outward_with_unit_normals(shape):
    m = geometry.builtin(shape)
    fn = _face_normals(m)
    area = np.linalg.norm(fn, axis=1)
    real = area > 1e-9 * area.max()  # the UV sphere's pole triangles have zero area
    agree = np.sum(fn[real] * m.normals[m.indices[real, 0]], axis=1)
    assert np.all(agree > 0)
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1, atol=1e-6)
    assert m.indices.max() < len(m.positions)


def test_sphere_tessellation_setting():
    m = geometry.sphere(128, 64)
    assert len(m.indices) == 2 * 128 * 64 - 2 * 128  # no zero-area triangles at the poles
    np.testing.assert_allclose(np.linalg.norm(m.positions, axis=1), 1, atol=1e-6)


def test_obj_with_quads_and_negative_indices(tmp_path):
    obj = tmp_path / "quad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n")
    m = geometry.load_mesh(obj)
    assert m.indices.shape == (2, 3)
    np.testing.assert_allclose(m.normals, [[0, 0, 1]] * 4, atol=1e-6)


@pytest.mark.parametrize(
    ("content", "message"), [("", "no triangles"), ("v 0 0 0\nv 1 0 0\n", "no triangles")]
)
def test_bad_mesh_files(tmp_path, content, message):
    p = tmp_path / "bad.obj"
    p.write_text(content)
    with pytest.raises(MeshError, match=message):
        geometry.load_mesh(p)


def test_missing_mesh_file(tmp_path):
    with pytest.raises(MeshError, match="no such mesh file"):
        geometry.load_mesh(tmp_path / "none.obj")


def test_gltf_binary_loads(tmp_path):
    import trimesh

    trimesh.creation.box().export(tmp_path / "box.glb")
    m = geometry.load_mesh(tmp_path / "box.glb")
    assert len(m.indices) == 12
    fn = _face_normals(m)
    assert np.all(np.sum(fn * m.normals[m.indices[:, 0]], axis=1) > 0)


def test_write_obj_round_trips(tmp_path):
    m = geometry.torus(segments=12, sides=6)
    back = geometry.load_mesh(geometry.write_obj(m, tmp_path / "t.obj"))
    np.testing.assert_allclose(back.positions, m.positions, atol=1e-6)
    np.testing.assert_allclose(back.normals, m.normals, atol=1e-6)
    assert np.array_equal(back.indices, m.indices)


def _plain_obj(m, forms="{a}"):
    lines = ["# a plain OBJ", "o thing", "mtllib none.mtl"]
    lines += [f"v {x:.7g} {y:.7g} {z:.7g}" for x, y, z in m.positions]
    lines += ["vt 0 0", "g part", "s 1", "usemtl gold"]
    for a, b, c in m.indices.astype(np.int64) + 1:
        lines.append("f " + " ".join(forms.format(a=i) for i in (a, b, c)))
    return "\r\n".join(lines) + "\r\n"


@pytest.mark.parametrize("forms", ["{a}", "{a}/1", "{a}/1/", "\t{a}"])
def test_the_bulk_obj_reader_matches_trimesh(tmp_path, monkeypatch, forms):
    """A big OBJ of positions and triangles is parsed in bulk; the result equals what
    trimesh's reader gives, crease normals included (a knot: smooth; a box: creased)."""
    for m in (geometry.torus_knot(), geometry.cube()):
        path = tmp_path / "m.obj"
        path.write_text(_plain_obj(m, forms))
        assert geometry.read_plain_obj(path) is not None
        fast = geometry.load_mesh(path)
        with monkeypatch.context() as mp:
            mp.setattr(geometry, "read_plain_obj", lambda p: None)
            slow = geometry.load_mesh(path)
        np.testing.assert_array_equal(fast.positions, slow.positions)
        np.testing.assert_array_equal(fast.normals, slow.normals)
        np.testing.assert_array_equal(fast.indices, slow.indices)


@pytest.mark.parametrize(
    "text",
    [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",  # normals
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",  # a quad
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # relative indices
        "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nf 1 2 3\n",  # w coordinates
        "v 0 0 0\nv 1 0 \\\n0\nv 0 1 0\nf 1 2 3\n",  # a continued line
    ],
)
def test_other_obj_files_go_to_trimesh(tmp_path, text):
    path = tmp_path / "m.obj"
    path.write_text(text)
    assert geometry.read_plain_obj(path) is None
    assert len(geometry.load_mesh(path).indices) >= 1


def _cone(n):
    """A cone of ``n`` sides: an apex of valence n (its faces' normals all differ), a
    base centre of valence n (all alike)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([np.cos(a), np.zeros(n), np.sin(a)], 1)
    pos = np.vstack([[0, 1, 0], ring, [0, 0, 0]])
    i = np.arange(n)
    side = np.stack([np.zeros(n, int), 1 + (i + 1) % n, 1 + i], 1)
    base = np.stack([np.full(n, n + 1), 1 + i, 1 + (i + 1) % n], 1)
    return pos, np.concatenate([side, base])


def test_crease_normals_of_a_vertex_of_many_faces_are_the_pairs_rule(monkeypatch):
    """A vertex of more than MANY_FACES faces takes the blocked matrix product; it gives
    what listing its pairs gives."""
    from vkenv import normals

    pos, tri = _cone(700)
    blocked = normals.crease_normals(pos, tri)
    monkeypatch.setattr(normals, "MANY_FACES", 10**9)
    paired = normals.crease_normals(pos, tri)
    for a, b in zip(blocked, paired, strict=True):
        assert a.shape == b.shape and np.allclose(a, b, atol=1e-12)


def test_crease_normals_at_a_cone_apex_of_20000_faces_stay_in_memory():
    """A 0.96 MB OBJ cone whose apex has 20,000 neighbours asked for 9.2 GiB (pairs are the
    valence squared); blocked, it stays under 256 MiB (measured 81)."""
    import tracemalloc

    from vkenv.geometry import crease_normals

    pos, tri = _cone(20000)
    tracemalloc.start()
    try:
        _, normals, _ = crease_normals(pos, tri)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 256 * 2**20, peak / 2**20
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)


def test_the_crease_rule_where_smooth_and_sharp_faces_meet():
    """One vertex shared by a folded strip (faces 20° apart: within the 30° crease angle,
    so smooth, but not within half of it) and a wall at 90° to them (sharp). Each corner
    averages the faces within 30° of its own face: the strip's corners the strip's faces
    (area-weighted), the wall's its own, and no corner of the one takes the other's
    normal. Known truth worked by hand."""
    from vkenv.geometry import crease_normals

    def unit(v):
        v = np.asarray(v, float)
        return v / np.linalg.norm(v)

    t = np.radians(20.0)
    # vertex 0 at the origin; the strip's two faces tilt +-10 degrees about the x axis
    pos = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [0, np.sin(t / 2), -np.cos(t / 2)],
            [0, np.sin(t / 2), np.cos(t / 2)],
            [0, -1, 0],
        ]
    )
    tri = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 4]])  # strip, strip, wall (x = 0 plane)
    _, n, idx = crease_normals(pos, tri)
    corner = {(f, k): n[idx[f, k]] for f in range(3) for k in range(3)}
    f0 = np.cross(pos[1] - pos[0], pos[2] - pos[0])
    f1 = np.cross(pos[3] - pos[0], pos[1] - pos[0])
    strip = unit(f0 + f1)  # equal areas: the mean of the two
    for f in (0, 1):
        assert np.allclose(corner[f, 0], strip, atol=1e-9), (f, corner[f, 0], strip)
    wall = unit(np.cross(pos[2] - pos[0], pos[4] - pos[0]))
    assert np.allclose(corner[2, 0], wall, atol=1e-9)
    assert abs(float(corner[2, 0] @ strip)) < 0.2  # not blended across the crease
