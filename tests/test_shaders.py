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
