"""Scene validation: every bad field is named, with what is allowed."""

import pytest

from vkenv import SceneError, default_scene, load_scene, scene_from_dict
from vkenv.materials import KR_PRESETS


def test_default_scene_has_a_mirror_sphere_and_a_non_convex_metal():
    s = default_scene()
    shapes = {o.shape: o.material for o in s.objects}
    assert shapes["sphere"].model == "mirror"
    assert shapes["knot"].kr == KR_PRESETS["gold"]


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"camera": {"fov": 40}}, "camera: unknown key 'fov' (did you mean 'fov_y'?)"),
        ({"camera": {"eye": [0, 1]}}, "camera.eye: must be a list of 3 numbers"),
        ({"camera": {"near": 0}}, "camera.near: must be in (0, inf]"),
        ({"camera": {"near": 2, "far": 1}}, "camera.far: must be greater than near"),
        ({"render": {"width": 0}}, "render.width: must be in [1, 16384]"),
        ({"render": {"samples": 3}}, "render.samples: must be one of 1, 2, 4, 8"),
        ({"render": {"tonemap": "acse"}}, "(did you mean 'aces'?)"),
        ({"objects": [{"shape": "teapot"}]}, "objects[0].shape: must be one of sphere, cube"),
        (
            {"objects": [{"material": {"roughness": 1.5}}]},
            "objects[0].material.roughness: must be in [0, 1], got 1.5",
        ),
        ({"objects": [{"material": {"kr": "golld"}}]}, "(did you mean 'gold'?)"),
        ({"objects": [{"material": {"kr": [1, 2, 0]}}]}, "kr: components must be in [0, 1]"),
        ({"objects": [{"scale": 0}]}, "objects[0].scale: components must be non-zero"),
        ({"objects": {"shape": "sphere"}}, "objects: must be an array of tables"),
        ({"environment": {"source": ["a.png"]}}, "environment.source: a list of faces must hold 6"),
        ({"environment": {"seamless": "yes"}}, "environment.seamless: must be true or false"),
        ({"extra": 1}, "unknown key 'extra'"),
    ],
)
def test_bad_fields_are_named(data, message):
    with pytest.raises(SceneError) as err:
        scene_from_dict(data, "s.toml")
    assert message in str(err.value)
    assert str(err.value).startswith("s.toml: ")


def test_toml_syntax_error_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[camera\neye = 1\n")
    with pytest.raises(SceneError, match=r"bad\.toml: TOML syntax error"):
        load_scene(p)


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "nope.toml")


def test_material_preset_shorthand_and_relative_paths(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[[objects]]\nmesh = "m.obj"\nmaterial = "copper"\n')
    s = load_scene(p)
    assert s.objects[0].material.kr == KR_PRESETS["copper"]
    assert s.objects[0].shape == "mesh"
    assert s.base_dir == tmp_path.resolve()
