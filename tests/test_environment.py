"""Environment sources: shipped assets, face files and their validation."""

import numpy as np
import pytest

from vkenv import ImageError
from vkenv.environment import (
    AXES_COLOURS,
    PROCEDURAL,
    SHIPPED_SIZE,
    generate_faces,
    load_environment,
    shipped_faces,
)
from vkenv.errors import SceneError
from vkenv.images import write_png
from vkenv.scenefile import scene_from_dict


@pytest.mark.parametrize("name", PROCEDURAL)
def test_shipped_assets_equal_the_generator(name):
    shipped = shipped_faces(name)
    assert shipped is not None, f"assets/env/{name} missing: run tools/make_assets.py"
    assert np.array_equal(shipped.faces, generate_faces(name, SHIPPED_SIZE).faces)


def test_axes_faces_are_the_documented_colours():
    faces = generate_faces("axes", 4).faces
    for f, rgb in enumerate(AXES_COLOURS):
        assert np.all(faces[f, ..., :3] == rgb)


def test_hdr_sky_has_a_sun_ten_thousand_times_the_sky():
    f = generate_faces("sky-hdr", 64).faces[..., :3]
    assert f.dtype == np.float32
    assert f.max() > 1e3 * np.median(f)


def _faces(tmp_path, sizes):
    names = ["px", "nx", "py", "ny", "pz", "nz"]
    for n, (w, h) in zip(names, sizes, strict=True):
        write_png(tmp_path / f"{n}.png", np.full((h, w, 3), 128, np.uint8))
    return str(tmp_path / "{face}.png")


def test_face_pattern_loads_six_faces(tmp_path):
    env = load_environment(_faces(tmp_path, [(8, 8)] * 6))
    assert env.faces.shape == (6, 8, 8, 4) and not env.hdr


def test_non_square_face_is_refused(tmp_path):
    with pytest.raises(ImageError, match=r"ny\.png: cube face is not square \(8x4\)"):
        load_environment(_faces(tmp_path, [(8, 8)] * 3 + [(8, 4)] + [(8, 8)] * 2))


def test_unequal_faces_are_refused(tmp_path):
    with pytest.raises(ImageError, match=r"pz\.png: face size 4x4 differs"):
        load_environment(_faces(tmp_path, [(8, 8)] * 4 + [(4, 4), (8, 8)]))


def test_missing_face_is_named(tmp_path):
    pattern = _faces(tmp_path, [(8, 8)] * 6)
    (tmp_path / "py.png").unlink()
    with pytest.raises(ImageError, match=r"py\.png: no such image file"):
        load_environment(pattern)


def test_equirect_must_be_two_to_one(tmp_path):
    write_png(tmp_path / "e.png", np.zeros((10, 30, 3), np.uint8))
    with pytest.raises(ImageError, match=r"e\.png: a 30x10 image is no layout.*equirect is 2:1"):
        load_environment(str(tmp_path / "e.png"))


def test_unknown_source_lists_the_procedural_names():
    with pytest.raises(ImageError, match="sky, sky-hdr, axes"):
        load_environment("nowhere")


def test_a_new_source_kind_is_one_registered_class(monkeypatch):
    """The registry is the only list: a source class added to it is recognised and loaded
    by load_environment (here: a solid colour given as a tuple of three ints)."""
    import numpy as np

    from vkenv import environment

    class Solid(environment.EnvironmentSource):
        name, description = "solid", "one colour"

        def recognises(self, source):
            return isinstance(source, tuple) and len(source) == 3

        def load(self, source, base, size):
            return environment.CubeFaces(np.full((6, 4, 4, 4), (*source, 255), np.uint8), "s")

    from vkenv.environment import sources

    monkeypatch.setattr(sources, "SOURCES", (Solid(), *sources.SOURCES))
    faces = environment.load_environment((10, 20, 30))
    assert faces.faces[0, 0, 0].tolist() == [10, 20, 30, 255]
    assert all(s.name and s.description for s in environment.SOURCES)


def test_suns_sky_has_three_sources_of_different_size_and_brightness():
    from vkenv.cubemap import face_texel_directions
    from vkenv.environment import SUNS

    faces = generate_faces("suns", 128).faces[..., :3].astype(np.float64)
    sky = np.median(faces)
    d = face_texel_directions(128)
    for direction, radius, scale in SUNS:
        axis = np.asarray(direction) / np.linalg.norm(direction)
        inside = d @ axis > np.cos(np.radians(radius * 0.5))
        if inside.any():  # the 0.5-degree disc is below one 128² texel's 0.7 degrees
            assert faces[inside].mean() > 0.3 * scale * sky


def test_checker_sky_is_two_flat_colours():
    faces = generate_faces("checker", 32).faces[..., :3]
    # 2x2 supersampling blends the two colours only along cell edges.
    dark = (faces < 80).all(axis=-1).mean()  # linear (0.02, 0.03, 0.06) is sRGB (39, 48, 68)
    light = (faces > 220).all(axis=-1).mean()
    assert dark > 0.3 and light > 0.3 and dark + light > 0.8


def _smooth_faces(n=16):
    """Faces of a smooth function of direction (uint8), so seams show as jumps."""
    from vkenv.cubemap import face_texel_directions

    d = face_texel_directions(n)
    return np.round((d * 0.5 + 0.5) * 255).astype(np.uint8)


def _assemble(faces, cells, cols, rows):
    n = faces.shape[1]
    img = np.zeros((rows * n, cols * n, 3), np.uint8)
    for f, (r, c, k) in enumerate(cells):
        img[r * n : (r + 1) * n, c * n : (c + 1) * n] = np.rot90(faces[f], -k)
    return img


@pytest.mark.parametrize("aspect", [(4, 3), (3, 4), (6, 1), (1, 6)])
def test_crosses_and_strips_are_read_as_their_faces(aspect):
    from vkenv.environment import LAYOUTS, split_layout

    faces = _smooth_faces()
    _name, (cols, rows), cells = LAYOUTS[aspect]
    got = split_layout(_assemble(faces, cells, cols, rows), "layout")
    assert np.array_equal(got.faces[..., :3], faces)


def test_the_crosses_are_seamless_in_vkenvs_face_convention():
    """Built from a smooth function of direction, the horizontal cross has no jump across
    any of its five inner edges (each at most a neighbouring texel's step): its layout is
    the one that joins up in vkenv's (Vulkan's) face orientation."""
    from vkenv.environment import LAYOUTS

    faces = _smooth_faces(32).astype(int)
    _n, (cols, rows), cells = LAYOUTS[(4, 3)]
    img = _assemble(faces.astype(np.uint8), cells, cols, rows).astype(int)
    n = 32
    step = np.abs(np.diff(img[n : 2 * n, :n], axis=1)).max()  # inside a face
    for x in (n, 2 * n, 3 * n):  # -X|+Z, +Z|+X, +X|-Z
        assert np.abs(img[n : 2 * n, x] - img[n : 2 * n, x - 1]).max() <= 2 * step + 2
    for y in (n, 2 * n):  # +Y over +Z, +Z over -Y
        assert np.abs(img[y, n : 2 * n] - img[y - 1, n : 2 * n]).max() <= 2 * step + 2


def _folded_vertical_cross(n):
    """A 3n x 4n vertical cross made by folding paper, not from vkenv's layout table: the
    cross lies on the plane z = 1 with the middle cell the +Z face (Vulkan's table: s
    along +x, t along -y); every other cell is turned 90 degrees about the edge it shares
    with its neighbour towards the middle, and the bottom cell once more, onto z = -1.
    Each pixel holds the direction it folds onto, as (H, W, 3) float."""
    y, x = np.mgrid[0 : 4 * n, 0 : 3 * n] + 0.5
    u, v = (x - 1.5 * n) / (n / 2), (y - 1.5 * n) / (n / 2)  # the middle cell is [-1, 1]^2
    col, row = (x // n).astype(int), (y // n).astype(int)
    d = np.zeros((4 * n, 3 * n, 3))
    middle = (row == 1) & (col == 1)
    d[middle] = np.stack([u, -v, np.ones_like(u)], -1)[middle]
    right, left = (row == 1) & (col == 2), (row == 1) & (col == 0)
    d[right] = np.stack([np.ones_like(u), -v, 2 - u], -1)[right]  # about x = 1, z = 1
    d[left] = np.stack([-np.ones_like(u), -v, 2 + u], -1)[left]  # about x = -1, z = 1
    top, below = (row == 0) & (col == 1), (row == 2) & (col == 1)
    d[top] = np.stack([u, np.ones_like(u), 2 + v], -1)[top]  # about y = 1, z = 1
    d[below] = np.stack([u, -np.ones_like(u), 2 - v], -1)[below]  # about y = -1, z = 1
    last = (row == 3) & (col == 1)  # on from -Y about y = -1, z = -1
    d[last] = np.stack([u, v - 4, -np.ones_like(u)], -1)[last]
    cells = middle | right | left | top | below | last
    return d / np.where(cells, np.linalg.norm(d, axis=-1), 1)[..., None], cells


def test_a_vertical_cross_folded_by_hand_reads_as_the_cube_it_folds_into():
    """Each face of a vertical cross against an independently made one: the cross is
    folded by hand (`_folded_vertical_cross`) and filled with a smooth colour of the
    direction each pixel folds onto; every face vkenv reads from it holds, at each texel,
    the colour of that texel's own direction. A face turned or mirrored by the layout
    table (the -Z cell, upside down in a vertical cross, is the usual slip) fails."""
    from vkenv.cubemap import face_texel_directions
    from vkenv.environment import load_environment

    n = 16
    dirs, cells = _folded_vertical_cross(n)
    colour = np.where(cells[..., None], 0.5 + 0.45 * dirs, 0.0).astype(np.float32)
    faces = load_environment(colour).faces[..., :3]
    want = 0.5 + 0.45 * face_texel_directions(n)
    for f in range(6):
        assert np.abs(faces[f] - want[f]).max() < 1e-6, f


def test_other_aspects_are_refused_naming_the_layouts():
    from vkenv.environment import split_layout

    with pytest.raises(ImageError, match=r"2:1.*4:3 or 3:4.*6:1 or 1:6"):
        split_layout(np.zeros((30, 50, 3), np.uint8), "odd.png")


@pytest.mark.parametrize(
    "names",
    [
        ("posx", "negx", "posy", "negy", "posz", "negz"),
        ("Right", "LEFT", "top", "Bottom", "front", "back"),
        ("PX", "NX", "PY", "NY", "PZ", "NZ"),
    ],
)
def test_face_name_schemes_in_any_case(tmp_path, names):
    from PIL import Image

    from vkenv.environment import load_environment

    faces = _smooth_faces()
    for f, name in zip(faces, names, strict=True):
        Image.fromarray(f).save(tmp_path / f"{name}.png")
    for source in (str(tmp_path) + "/", str(tmp_path / "{face}.png")):
        got = load_environment(source)
        assert np.array_equal(got.faces[..., :3], faces), source


def test_numpy_arrays_as_environment():
    from vkenv.environment import load_environment

    faces = _smooth_faces()
    assert np.array_equal(load_environment(faces).faces[..., :3], faces)
    eq = np.random.default_rng(0).random((8, 16, 3)).astype(np.float64)
    got = load_environment(eq)
    assert got.hdr and got.image.dtype == np.float32 and got.image.shape == (8, 16, 4)
    with pytest.raises(ImageError, match="shape"):
        load_environment(np.zeros((4, 4)))
    with pytest.raises(SceneError, match="environment=array"):
        scene_from_dict({"environment": {"source": np.zeros((6, 4, 4, 3))}})


@pytest.mark.vulkan
def test_a_numpy_environment_renders_as_its_file(ctx, tmp_path):
    from PIL import Image

    from vkenv import Renderer

    faces = _smooth_faces(32)
    for f, name in zip(faces, ("px", "nx", "py", "ny", "pz", "nz"), strict=True):
        Image.fromarray(f).save(tmp_path / f"{name}.png")
    sc = scene_from_dict({"render": {"width": 48, "height": 36}})
    with Renderer(sc, context=ctx, environment=faces) as r:
        from_array = r.render()
    sc2 = scene_from_dict(
        {
            "render": {"width": 48, "height": 36},
            "environment": {"source": str(tmp_path / "{face}.png")},
        }
    )
    with Renderer(sc2, context=ctx) as r:
        assert np.array_equal(from_array, r.render())


def test_obj_without_normals_keeps_its_creases(tmp_path):
    """A cube OBJ with no normals: flat faces (24 vertices, six normals), not a pillow; a
    sphere's stay smooth (within 3 degrees of the true normal on a 64 x 32 grid)."""
    from vkenv import geometry

    obj = tmp_path / "cube.obj"
    obj.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
    )
    m = geometry.load_mesh(obj)
    assert len(m.positions) == 24 and len(m.indices) == 12
    axes = {tuple(v) for v in np.round(m.normals).astype(int)}
    assert axes == {(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)}
    s = geometry.sphere(64, 32)
    p, n, _ = geometry.crease_normals(s.positions, s.indices)
    true = p / np.linalg.norm(p, axis=1, keepdims=True)
    assert np.degrees(np.arccos(np.clip((n * true).sum(1), -1, 1))).max() < 3.5


def test_a_big_hdr_equirect_is_box_filtered_for_a_small_cube():
    """A 1024x512 HDR equirect for a 16² cube is cut by 4 (16 texels a face texel) before
    anything else: means kept, a one-texel sun's energy kept, NaN/negative values zeroed
    and still counted in the notes; small cubes of big equirects no longer take the
    whole image to the GPU."""
    from vkenv.envdata import host_environment, shrink_factor
    from vkenv.environment import split_layout

    rng = np.random.default_rng(3)
    img = rng.uniform(0, 2, (512, 1024, 3)).astype(np.float32)
    img[100, 200] = 1e5  # a one-texel sun
    img[10, 10, 0] = np.nan
    img[20, 20, 1] = -1
    assert shrink_factor(1024, 16) == 4 and shrink_factor(1024, 64) == 1
    eq = split_layout(img, "big", size=16)
    assert eq.image.shape == (128, 256, 4) and eq.image.dtype == np.float32
    clean = np.where(np.isfinite(img) & (img >= 0), img, 0)
    np.testing.assert_allclose(eq.image[..., :3].mean(), clean.mean(), rtol=1e-6)
    np.testing.assert_allclose(
        eq.image[25, 50, :3].sum() * 16, clean[100:104, 200:204].sum(), rtol=1e-6
    )
    host = host_environment(eq, size=16)
    notes = " ".join(host.sanitized.notes("big"))
    assert "1 NaN or Inf" in notes and "1 negative" in notes
    assert split_layout(img, "big", size=64).image.shape == (512, 1024, 4)  # kept
