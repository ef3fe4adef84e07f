"""Every command in the README runs as written: each ``vkenv`` line of its shell blocks is
run in a fresh folder holding the files the examples name (scene.toml, six cube faces, an
equirect), and must exit 0 and write its output; the Python block runs too. Synopsis lines
(with [optional] parts) are usage, not commands, and are checked only for their flags."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys

import numpy as np
import pytest
from helpers import ROOT

pytestmark = [pytest.mark.vulkan, pytest.mark.slow]

README = (ROOT / "README.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _commands() -> list[tuple[dict[str, str], list[str]]]:
    """(environment assignments, argv) of every runnable vkenv line of the sh blocks."""
    out = []
    for block in _blocks("sh"):
        for line in block.splitlines():
            words = shlex.split(line, comments=True)
            env = {}
            while words and re.fullmatch(r"[A-Z_]+=.*", words[0]):
                k, v = words.pop(0).split("=", 1)
                env[k] = v
            if words[:1] == ["vkenv"] and "[" not in line:
                out.append((env, words[1:]))
    return out


COMMANDS = _commands()


def test_the_readme_has_commands_to_run():
    assert len(COMMANDS) >= 15
    assert any(argv[:1] == ["render"] for _, argv in COMMANDS)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """What the README's examples refer to: scene.toml, cube/{face}.jpg, studio.hdr,
    sweep.toml, model.glb (the shipped glTF asset)."""
    from PIL import Image

    from vkenv.cubemap import FACE_NAMES, face_texel_directions
    from vkenv.environment import procedural_radiance
    from vkenv.images import encode_rgbe

    d = tmp_path_factory.mktemp("readme")
    shutil.copy(ROOT / "assets" / "scenes" / "default.toml", d / "scene.toml")
    shutil.copytree(ROOT / "assets" / "scenes", d / "assets" / "scenes")  # as in a clone
    shutil.copytree(ROOT / "assets" / "models", d / "assets" / "models")
    shutil.copy(ROOT / "assets" / "models" / "showcase.glb", d / "model.glb")
    (d / "cube").mkdir()
    dirs = face_texel_directions(32)
    for i, name in enumerate(FACE_NAMES):
        rgb = np.clip(procedural_radiance("sky", dirs[i]) ** (1 / 2.2), 0, 1)
        Image.fromarray((rgb * 255).astype(np.uint8)).save(d / "cube" / f"{name}.jpg")
    v, u = np.meshgrid(np.linspace(0, 1, 32), np.linspace(0, 1, 64), indexing="ij")
    equirect = np.stack([u, v, 1 - u], axis=-1).astype(np.float32) * 4
    (d / "studio.hdr").write_bytes(encode_rgbe(equirect))
    (d / "sweep.toml").write_text(  # docs/batch.md's format, small
        'scene = "scene.toml"\naovs = ["depth"]\n[cameras]\norbit = 2\n'
        '[[materials]]\nmodel = "mirror"\nkr = "gold"\n[dataset]\ndepth = "png"\nmask = true\n'
    )
    return d


def _expected_output(argv: list[str]) -> str | None:
    if argv[0] != "render":
        return None
    out = argv[argv.index("-o") + 1] if "-o" in argv else "render.png"
    if "--turntable" in argv and out.endswith(".png"):
        stem, suffix = os.path.splitext(out)
        return f"{stem}_0000{suffix}"
    return out


@pytest.mark.parametrize("env,argv", COMMANDS, ids=[" ".join(a) for _, a in COMMANDS])
def test_readme_command_runs_as_written(folder, env, argv):
    out = _expected_output(argv)
    if out is not None:
        (folder / out).unlink(missing_ok=True)
    run = subprocess.run(
        [sys.executable, "-m", "vkenv.cli", *argv],
        cwd=folder,
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert run.returncode == 0, f"vkenv {' '.join(argv)}: {run.stderr.strip()}"
    if out is not None:
        assert (folder / out).stat().st_size > 0, f"no {out}"


def test_readme_synopsis_lines_use_real_flags():
    """Lines like `vkenv accuracy [scene.toml] [--env sky-hdr] ...` name flags that exist."""
    from vkenv.cli import _parser

    sub = _parser()._subparsers._group_actions[0].choices
    for block in _blocks("sh"):
        for line in block.splitlines():
            if line.startswith("vkenv ") and "[" in line:
                command = line.split()[1]
                known = set(sub[command]._option_string_actions)
                for flag in re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line):
                    assert flag in known, f"{line!r}: {flag} is not a flag of {command}"


def test_readme_python_block_runs(folder):
    (block,) = [b for b in _blocks("python") if "import vkenv" in b]
    script = folder / "readme_example.py"
    script.write_text(block.replace("r.turntable(36)", "r.turntable(2)"))
    run = subprocess.run(
        [sys.executable, str(script)], cwd=folder, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
