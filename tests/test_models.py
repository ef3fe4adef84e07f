"""One module a material model (vkenv/models): each registered once, its fields in
`Material` and nowhere else, its capabilities said, its data block whole vec4s; and the
stages below the scene never ask a model or a technique by its name."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from vkenv.materials import MATERIAL_MODELS, Material
from vkenv.models import FIELDS

ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = ROOT / "vkenv" / "models"


def test_every_model_module_is_registered_and_every_field_made_once():
    modules = {p.stem for p in MODELS_DIR.glob("*.py")} - {"__init__", "base", "common", "glsl"}
    source = (MODELS_DIR / "__init__.py").read_text()
    for name in modules:
        assert f"    {name},\n" in source, name  # its one line in the registry
    names = [f.name for f in FIELDS]
    assert len(names) == len(set(names))
    assert names == [f.name for f in dataclasses.fields(Material)]
    for model in MATERIAL_MODELS.values():
        assert set(model.fields) <= set(names), model.name


@pytest.mark.parametrize("name", list(MATERIAL_MODELS))
def test_a_models_record_is_whole_vec4s_and_starts_with_the_lobe(name):
    m = Material(model=name, kr=(0.5, 0.25, 0.125), roughness=0.5, lod=3)
    record = m.spec.record(m, None)
    assert len(record) % 4 == 0 and record[:5] == (0.5, 0.25, 0.125, 0.5, 3.0)


def test_a_model_says_what_it_can():
    for model in MATERIAL_MODELS.values():
        if model.truth is None:  # a diagnostic reflects nothing
            assert not model.lobes and not model.traceable and not model.hittable
        for slot, fmt in model.textures:
            assert fmt in ("rgba8", "rgba8-srgb"), (model.name, slot)
        if model.gltf:  # a glTF extension's model reads it
            assert model.from_gltf is not None, model.name


NAMES = set(MATERIAL_MODELS) | {"traced", "dynamic", "box", "environment"}
BELOW = ["prepare.py", "plan.py", "framegraph.py", *(f"passes/{p.name}" for p in
         sorted((ROOT / "vkenv" / "passes").glob("*.py")))]  # fmt: skip


def compared_names(source: str) -> list[str]:
    """Model or technique names a comparison (==, !=, in) tests a ``model``,
    ``technique`` or ``name`` against."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            sides = (node.left, *node.comparators)
            asked = any(
                isinstance(s, ast.Attribute) and s.attr in ("model", "technique", "name")
                for s in sides
            )
            found += [
                s.value for s in sides if asked and isinstance(s, ast.Constant) and s.value in NAMES
            ]
    return found


def test_nothing_below_the_scene_switches_on_a_model_or_technique_name():
    """prepare, the planner, the frame and the passes ask a model's record or a
    technique's (its shading, what it reads), never its name (the objects pass tested
    'traced' and 'dynamic', prepare 'pbr')."""
    found = {p: compared_names((ROOT / "vkenv" / p).read_text()) for p in BELOW}
    assert not {k: v for k, v in found.items() if v}
    assert compared_names('if p.technique == "dynamic":\n    pass\n') == ["dynamic"]
