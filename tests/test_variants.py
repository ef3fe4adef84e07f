"""Shader variants from one table (vkenv/variants.py): the programs it names are exactly
those compiled, each object's variant says what it draws with, and no other module builds
a program's name from suffixes (four places did: prepare, the objects pass, the frame's
pipelines, the surfaces' reader)."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

from vkenv.variants import Variant, compiled

ROOT = Path(__file__).resolve().parent.parent
SUFFIX = re.compile(r"\.(analytic|pbr|traced|rq|layered|multiview)\b")


def test_the_table_names_exactly_the_compiled_variant_programs():
    manifest = json.loads((ROOT / "shaders" / "spv" / "manifest.json").read_text())
    graphics = {
        k
        for k in manifest
        if k.split(".")[0] in ("reflect", "skybox", "gbuffer", "floor_sphere", "trace_surfaces")
    }
    assert set(compiled()) == graphics


@pytest.mark.parametrize(
    ("variant", "vert", "frag"),
    [
        (Variant(), "reflect.vert", "reflect.frag"),
        (Variant(geometry="analytic", shading="pbr"), "reflect.analytic.vert",
         "reflect.analytic.pbr.frag"),
        (Variant(shading="pbr", views="layered"), "reflect.pbr.layered.vert",
         "reflect.pbr.layered.frag"),
        (Variant(shading="traced", traversal="ray-query"), "reflect.vert",
         "reflect.traced.rq.frag"),
        (Variant(traversal="ray-query"), "reflect.vert", "reflect.frag"),
        (Variant("skybox", views="multiview"), "skybox.multiview.vert",
         "skybox.multiview.frag"),
    ],
)  # fmt: skip
def test_a_variant_names_its_stages(variant, vert, frag):
    assert (variant.stage("vert"), variant.stage("frag")) == (vert, frag)
    assert variant.surface_input == (vert == "reflect.pbr.layered.vert")


def test_an_unknown_axis_value_is_refused():
    with pytest.raises(ValueError, match="shading 'glossy'"):
        Variant(shading="glossy")


def _code_strings(tree: ast.AST) -> list[str]:
    """String constants that are not docstrings."""
    docs = {
        id(n.body[0].value)
        for n in ast.walk(tree)
        if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef))
        and n.body
        and isinstance(n.body[0], ast.Expr)
        and isinstance(n.body[0].value, ast.Constant)
    }
    return [
        n.value
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs
    ]


def test_no_other_module_builds_a_program_name():
    found = {}
    for path in sorted((ROOT / "vkenv").rglob("*.py")):
        if path.name == "variants.py":
            continue
        hits = [s for s in _code_strings(ast.parse(path.read_text())) if SUFFIX.search(s)]
        if hits:
            found[str(path.relative_to(ROOT))] = hits
    assert not found
