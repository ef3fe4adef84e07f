"""The committed SPIR-V is in step with its GLSL."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TOOL = ROOT / "tools" / "compile_shaders.py"


def run(tool, *args):
    return subprocess.run(
        [sys.executable, str(tool), *args], capture_output=True, text=True, check=False
    )


def test_committed_spirv_is_up_to_date():
    res = run(TOOL, "--check")
    assert res.returncode == 0, res.stdout + res.stderr


def test_check_detects_an_edited_source(tmp_path):
    copy = tmp_path / "repo"
    for part in ("tools", "shaders"):
        shutil.copytree(ROOT / part, copy / part)
    frame = copy / "shaders" / "glsl" / "frame.glsl"  # an include: stale for all users of it
    frame.write_text(frame.read_text() + "\n// edited\n")
    res = run(copy / "tools" / "compile_shaders.py", "--check")
    assert res.returncode == 1
    assert "reflect.frag: source changed" in res.stdout
    assert "skybox.frag: source changed" in res.stdout


@pytest.mark.skipif(shutil.which("glslangValidator") is None, reason="needs glslang-tools")
def test_recompiling_reproduces_the_committed_spirv(tmp_path):
    copy = tmp_path / "repo"
    for part in ("tools", "shaders"):
        shutil.copytree(ROOT / part, copy / part)
    res = run(copy / "tools" / "compile_shaders.py", "--force")
    assert res.returncode == 0, res.stdout + res.stderr
    for spv in (ROOT / "shaders" / "spv").glob("*.spv"):
        assert (copy / "shaders" / "spv" / spv.name).read_bytes() == spv.read_bytes(), spv.name


# -- the Python side against the SPIR-V's own interface (manifest.json, from reflection) --


def manifest_interface(program: str) -> dict:
    import json

    return json.loads((ROOT / "shaders" / "spv" / "manifest.json").read_text())[program][
        "interface"
    ]


def binding_kinds(table) -> list[list]:
    return [[0, b, kind] for b, kind, _ in table]


def reflected(program: str) -> list[list]:
    return [b[:3] for b in manifest_interface(program)["bindings"]]


def test_graphics_interface_matches_the_renderer():
    from vkenv.plan import CAPTURE_BYTES, FRAME_BYTES
    from vkenv.prepare import OBJECT_PUSH_BYTES
    from vkenv.renderer import FRAME_BINDINGS

    frag = manifest_interface("reflect.frag")
    assert reflected("reflect.frag") == binding_kinds(FRAME_BINDINGS)
    # The vertex stage sees the first two bindings; every stage the renderer lists for a
    # binding must declare it.
    for program, stage in (("reflect.vert", "vert"), ("skybox.frag", "frag")):
        used = [[0, b, k] for b, k, stages in FRAME_BINDINGS if stage in stages]
        assert set(map(tuple, reflected(program))) <= set(map(tuple, used)), program
    assert frag["push_bytes"] == manifest_interface("reflect.vert")["push_bytes"]
    assert frag["push_bytes"] == OBJECT_PUSH_BYTES
    assert frag["uniform_blocks"] == {"Frame": FRAME_BYTES, "Capture": CAPTURE_BYTES}
    # the layered variant (a dynamic cube map's six faces at once) holds six frames
    layered = manifest_interface("reflect.layered.frag")
    assert layered["uniform_blocks"] == {"Frame": 6 * FRAME_BYTES, "Capture": CAPTURE_BYTES}
    assert reflected("reflect.layered.frag") == binding_kinds(FRAME_BINDINGS)
    assert frag["specialization"] == {
        "MATERIAL": 0, "TONEMAP": 1, "SAMPLES": 2, "FILTERED": 3, "LIGHTS": 4, "BOXED": 5
    }  # fmt: skip
    assert manifest_interface("skybox.frag")["specialization"] == {"TONEMAP": 1, "BOXED": 5}


def test_compute_interfaces_match_their_programs():
    import struct

    from vkenv.gpu.cube import EQUIRECT_BINDINGS, EQUIRECT_PUSH_BYTES
    from vkenv.gpu.prefilter import PREFILTER_BINDINGS, PREFILTER_PUSH
    from vkenv.gpu.reference import REFERENCE_BINDINGS, REFERENCE_PUSH

    for program, table, push in (
        ("prefilter_ggx.comp", PREFILTER_BINDINGS, struct.calcsize(PREFILTER_PUSH)),
        ("reference_ggx.comp", REFERENCE_BINDINGS, struct.calcsize(REFERENCE_PUSH)),
        ("equirect_to_cube.comp", EQUIRECT_BINDINGS, EQUIRECT_PUSH_BYTES),
        ("equirect_to_cube_f32.comp", EQUIRECT_BINDINGS, EQUIRECT_PUSH_BYTES),
    ):
        assert reflected(program) == binding_kinds(table), program
        assert manifest_interface(program)["push_bytes"] == push, program


def test_the_shaders_model_table_is_the_registry():
    """reflect.frag's header table and its MATERIAL branches name exactly the registry's
    models with their shader ids; the GL shader's three are the GL models."""
    import re

    from vkenv.materials import GL_MODELS, MATERIAL_MODELS

    src = (ROOT / "shaders" / "glsl" / "reflect.frag").read_text()
    header = dict((name, int(i)) for i, name in re.findall(r"^//\s+(\d)\s+([a-z]+)\s", src, re.M))
    assert header == {n: m.shader_id for n, m in MATERIAL_MODELS.items()}
    # Every model has a branch: all but one are tested by id, the last is the final else
    # (blend, in both shaders); no branch tests an id the registry does not have.
    branches = {int(i) for i in re.findall(r"MATERIAL == (\d)", src)}
    ids = set(header.values())
    assert branches <= ids and ids - branches == {MATERIAL_MODELS["blend"].shader_id}
    gl = (ROOT / "shaders" / "gl" / "lecture.frag").read_text()
    gl_ids = {int(i) for i in re.findall(r"MATERIAL == (\d)", gl)}
    gl_models = {MATERIAL_MODELS[n].shader_id for n in GL_MODELS}
    assert gl_ids <= gl_models and gl_models - gl_ids == {MATERIAL_MODELS["blend"].shader_id}


@pytest.mark.skipif(shutil.which("spirv-cross") is None, reason="needs spirv-cross")
def test_recorded_interfaces_are_what_reflection_says():
    sys.path.insert(0, str(ROOT / "tools"))
    import compile_shaders

    for spv in (ROOT / "shaders" / "spv").glob("*.spv"):
        program = spv.name.removesuffix(".spv")
        assert compile_shaders.interface(spv) == manifest_interface(program), program
