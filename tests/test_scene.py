"""Scene validation: every bad field is named, with what is allowed."""

import pytest

from vkenv import (
    Camera,
    Environment,
    Material,
    RenderSettings,
    Scene,
    SceneError,
    SceneObject,
    default_scene,
    load_scene,
    scene_from_dict,
)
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
        ({"camera": {"near": 0}}, "camera.near: must be in [1e-06, 1e+18]"),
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


def test_readme_scene_table_is_generated_from_the_schema():
    import subprocess
    import sys
    from pathlib import Path

    tool = Path(__file__).resolve().parent.parent / "tools" / "update_docs_tables.py"
    res = subprocess.run([sys.executable, str(tool), "--check"], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Material(model="foo"), "Material: model: must be one of mirror"),
        (lambda: Material(roughness=5), "Material: roughness: must be in [0, 1], got 5"),
        (lambda: Material(kr="unobtainium"), "Material: kr: must be one of mirror, gold"),
        (lambda: Material(kr=(2, 0, 0)), "Material: kr: components must be in [0, 1]"),
        (lambda: Material(samples=0), "Material: samples: must be in [1, 4096]"),
        (lambda: Camera(eye=(0, 0, 0), target=(0, 0, 0)), "eye and target are the same"),
        (lambda: Camera(near=2, far=1), "Camera: far: must be greater than near"),
        (lambda: Camera(fov_y=float("nan")), "Camera: fov_y: must be a finite number"),
        (lambda: Environment(size=0), "Environment: size: must be in [1, 16384]"),
        (lambda: RenderSettings(samples=3), "RenderSettings: samples: must be one of 1, 2"),
        (lambda: SceneObject(scale=(1, 0, 1)), "SceneObject: scale: components must be non-zero"),
        (lambda: SceneObject(shape="teapot"), "SceneObject: shape: must be one of sphere"),
        (lambda: Scene(objects=("sphere",)), "Scene: objects[0]: must be a SceneObject"),
    ],
)
def test_scenes_built_in_code_are_validated_like_files(make, message):
    with pytest.raises(SceneError) as err:
        make()
    assert message in str(err.value)


def test_code_built_values_are_normalised_as_files_are():
    assert Material(kr="gold").kr == (1.0, 0.782, 0.344)
    assert SceneObject(scale=2).scale == (2.0, 2.0, 2.0)
    assert SceneObject(mesh="bunny.obj").shape == "mesh"
    assert Camera(eye=[1, 2, 3]).eye == (1.0, 2.0, 3.0)
