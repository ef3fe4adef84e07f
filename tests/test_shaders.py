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


@pytest.mark.slow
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
    from vkenv.framegraph import FRAME_BINDINGS
    from vkenv.uniforms import CAPTURE_BYTES, FRAME_BYTES, OBJECT_PUSH_BYTES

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
    for variant in ("layered", "multiview", "analytic.layered", "analytic.multiview"):
        faces = manifest_interface(f"reflect.{variant}.frag")
        assert faces["uniform_blocks"] == {"Frame": 6 * FRAME_BYTES, "Capture": CAPTURE_BYTES}
        assert reflected(f"reflect.{variant}.frag") == binding_kinds(FRAME_BINDINGS)
    assert frag["specialization"] == {
        "MATERIAL": 0, "TONEMAP": 1, "SAMPLES": 2, "FILTERED": 3, "LIGHTS": 4, "BOXED": 5,
        "ENCODE": 9,
    }  # fmt: skip
    assert manifest_interface("skybox.frag")["specialization"] == {
        "TONEMAP": 1, "BOXED": 5, "ENCODE": 9
    }  # fmt: skip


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


MODEL_ROW = r"^//\s+(\d+)\s+([a-z]+)\s"
BRANCH = r"MATERIAL == (\d+)"


def model_table(src: str) -> dict[str, int]:
    """reflect.frag's header table of models: name -> id (ids of any number of digits)."""
    import re

    return {name: int(i) for i, name in re.findall(MODEL_ROW, src, re.M)}


def branches(src: str) -> set[int]:
    import re

    return {int(i) for i in re.findall(BRANCH, src)}


def test_the_shaders_model_table_is_the_registry():
    """shaders/glsl/models.glsl (made from the registry) tables every model by its id and
    switches between them: a branch for each model of the maps' switch and each layer of
    the pbr family, the glTF material itself its own variant (PBR in reflect.frag), an
    id with no model magenta; the GL shader's three are the GL models, the lecture's blend
    its else."""
    from vkenv.materials import GL_MODELS, MATERIAL_MODELS

    src = (ROOT / "shaders" / "glsl" / "models.glsl").read_text()
    assert model_table(src) == {n: m.shader_id for n, m in MATERIAL_MODELS.items()}
    pbr = MATERIAL_MODELS["pbr"].shader_id
    assert branches(src) == {m.shader_id for m in MATERIAL_MODELS.values()} - {pbr}
    assert "return lit(vec3(1.0, 0.0, 1.0));  // no model has this id" in src
    reflect = (ROOT / "shaders" / "glsl" / "reflect.frag").read_text()
    assert "#ifdef PBR" in reflect and not branches(reflect)  # no model's branch by hand
    gl = (ROOT / "shaders" / "gl" / "lecture.frag").read_text()
    gl_models = {MATERIAL_MODELS[n].shader_id for n in GL_MODELS}
    gl_ids = branches(gl)
    assert gl_ids <= gl_models and gl_models - gl_ids == {MATERIAL_MODELS["blend"].shader_id}


def test_the_model_table_reads_ids_of_two_digits():
    """An eleventh model (id 10) is read as 10, not as 1 (the pattern matched one digit,
    so a model past 9 broke the table test for the wrong reason)."""
    src = "//   10 glossy      a rough lobe\n//   3 mc   Kr * GGX\nif (MATERIAL == 10) {}\n"
    assert model_table(src) == {"glossy": 10, "mc": 3}
    assert branches(src) == {10}


def test_the_constant_table_is_the_shaders():
    """The one table of specialisation constants (`ShaderConstants`: a field's position
    is its id) names every constant of every graphics shader at its SPIR-V id."""
    from vkenv.uniforms import ShaderConstants

    table = ShaderConstants.shader_names()
    assert list(table) == ["MATERIAL", "TONEMAP", "SAMPLES", "FILTERED", "LIGHTS", "BOXED",
                           "RASTER_SAMPLES", "BOUNCES", "TRACE_SAMPLES", "ENCODE",
                           "LIGHT_SAMPLING", "PATH_POINTS", "TRACE_BRDFS"]  # fmt: skip
    programs = ("reflect.frag", "reflect.analytic.frag", "skybox.frag", "reflect.vert",
                "reflect.traced.frag", "reflect.analytic.traced.rq.frag")  # fmt: skip
    for program in programs:
        for name, i in manifest_interface(program)["specialization"].items():
            assert table[name] == i, (program, name)
    # what traced programs read at run time (the Frame block, the object's flags) is no
    # constant of theirs: one compiled program serves every count and setting
    run_time = {"BOUNCES", "TRACE_SAMPLES", "LIGHT_SAMPLING", "PATH_POINTS"}
    for program in ("reflect.traced.frag", "trace_surfaces.rq.comp"):
        assert not run_time & set(manifest_interface(program)["specialization"]), program


def test_a_material_model_must_say_what_the_path_tracer_renders():
    """A model record without its ground-truth mapping cannot be made (the Mitsuba truth
    once treated every unknown model as a mirror); every model that gathers light has
    one, and the truth refuses a diagnostic in one line."""
    from vkenv.errors import SceneError
    from vkenv.materials import MATERIAL_MODELS, Material, MaterialModel, Reach
    from vkenv.truth import _bsdf

    with pytest.raises(TypeError, match="truth"):
        MaterialModel("glossy", 10, lambda m, c, f: Reach(1, None), "a rough lobe")
    for name, model in MATERIAL_MODELS.items():
        assert (model.truth is not None) == model.gathers, name
    rough = _bsdf(Material(model="prefiltered", roughness=0.5))
    assert rough["type"] == "roughconductor" and rough["alpha"] == 0.25
    assert _bsdf(Material(model="lod", roughness=0.5))["type"] == "conductor"
    with pytest.raises(SceneError, match=r"objects\[2\]\.material\.model = 'normal'"):
        _bsdf(Material(model="normal"), "objects[2].material")


@pytest.mark.skipif(shutil.which("spirv-cross") is None, reason="needs spirv-cross")
def test_recorded_interfaces_are_what_reflection_says():
    sys.path.insert(0, str(ROOT / "tools"))
    import compile_shaders

    for spv in (ROOT / "shaders" / "spv").glob("*.spv"):
        program = spv.name.removesuffix(".spv")
        assert compile_shaders.interface(spv) == manifest_interface(program), program
