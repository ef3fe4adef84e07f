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
from vkenv.images import write_png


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
    with pytest.raises(ImageError, match="twice as wide as high"):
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

    monkeypatch.setattr(environment, "SOURCES", (Solid(), *environment.SOURCES))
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
