"""The wheel carries the SPIR-V and assets, and `import vkenv` needs no Vulkan."""

import re
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_wheel_contains_shaders_and_assets(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    (wheel,) = tmp_path.glob("vkenv-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for spv in (ROOT / "shaders" / "spv").glob("*.spv"):
        assert f"vkenv/_spv/{spv.name}" in names
    assert "vkenv/_assets/scenes/default.toml" in names
    assert "vkenv/_assets/env/sky/px.png" in names
    assert "vkenv/py.typed" in names  # type checkers read the package's hints
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(wheel).read(meta).decode()
    assert "License-Expression: Apache-2.0" in text or "License: Apache-2.0" in text
    for extra in ("report", "gl"):
        assert f"Provides-Extra: {extra}" in text


def test_import_does_no_vulkan_work():
    code = "import sys, vkenv; print('vulkan' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "False"


def test_a_missing_extra_is_named_in_one_line():
    """matplotlib, flip-evaluator and moderngl are extras: without them the command that
    needs one says which extra installs it (a subprocess where they cannot be imported)."""
    code = (
        "import sys\n"
        "sys.modules['matplotlib'] = None\n"
        "sys.modules['moderngl'] = None\n"
        "from vkenv.errors import VkenvError\n"
        "from vkenv.accuracy.report import _pyplot\n"
        "from vkenv.gl.renderer import open_gl\n"
        "for f in (_pyplot, open_gl):\n"
        "    try:\n"
        "        f()\n"
        "    except VkenvError as e:\n"
        "        print(e)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = res.stdout.strip().splitlines()
    assert "pip install 'vkenv[report]'" in lines[0] and "matplotlib" in lines[0]
    assert "pip install 'vkenv[gl]'" in lines[1] and "moderngl" in lines[1]


@pytest.mark.parametrize(
    "argv, package, extra",
    [
        (["accuracy", "--size", "16"], "matplotlib", "report"),
        (["accuracy", "--size", "16"], "flip_evaluator", "report"),
        (["accuracy", "--pbr", "--size", "16"], "mitsuba", "truth"),
        (["compare-gl", "--size", "16x12"], "moderngl", "gl"),
        (["render", "--turntable", "2", "--size", "16x12"], "imageio_ffmpeg", "video"),
        (["batch", "SWEEP", "-o", "OUT", "--ray", "local"], "ray", "cluster"),
    ],
)
def test_a_command_without_its_extra_stops_at_once_naming_the_install(
    tmp_path, argv, package, extra
):
    """The lean install (tools/install.sh without --all) has none of the extras: each
    command that needs one stops before any work, in one line naming the package, the
    extra and the install command, exit 1, nothing written."""
    sweep = tmp_path / "sweep.toml"
    sweep.write_text("[cameras]\norbit = 1\n")
    out = tmp_path / "out"
    argv = [str(sweep) if a == "SWEEP" else str(out) if a == "OUT" else a for a in argv]
    if argv[0] in ("render", "compare-gl", "accuracy"):
        argv += ["-o", str(out / ("x.mp4" if argv[0] == "render" else "x"))]
    code = (
        f"import sys\nsys.modules[{package!r}] = None\n"
        f"from vkenv.cli import main\nsys.exit(main({argv!r}))\n"
    )
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 1 and len(lines) == 1, res.stderr
    assert f"'{package}' (the '{extra}' extra)" in lines[0], lines
    assert "bash tools/install.sh --all" in lines[0] and f"vkenv[{extra}]" in lines[0]
    assert time.monotonic() - t0 < 20 and not out.exists()


def test_the_command_lines_start_imports_only_what_the_command_needs():
    """`vkenv --help` and a mistyped command import neither numpy nor any command's module
    (benchmarks/bench_startup.py times it); `import vkenv` imports the renderer only when
    it is named; a named command builds its own flags only."""
    code = (
        "import sys, contextlib, io\n"
        "from vkenv.cli import main\n"
        "quiet = contextlib.redirect_stdout, contextlib.redirect_stderr\n"
        "for argv in (['--help'], ['rendr']):\n"
        "    with quiet[0](io.StringIO()), quiet[1](io.StringIO()):\n"
        "        try:\n"
        "            main(argv)\n"
        "        except SystemExit:\n"
        "            pass\n"
        "heavy = [m for m in ('numpy', 'vkenv.renderer', 'vkenv.cli.render', 'vkenv.scene')\n"
        "         if m in sys.modules]\n"
        "import vkenv\n"
        "print(heavy, 'vkenv.renderer' in sys.modules, vkenv.Renderer.__module__)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.split("\n")[0] == "[] False vkenv.renderer", res.stdout


def test_the_install_script_refuses_an_unknown_option_at_once():
    root = Path(__file__).resolve().parent.parent
    res = subprocess.run(
        ["bash", str(root / "tools" / "install.sh"), "--al"], capture_output=True, text=True
    )
    assert res.returncode == 1 and res.stdout == ""
    assert res.stderr.strip() == "vkenv install: unknown option --al; use none, --all or --test"


def test_the_extras_table_names_what_pyproject_installs():
    """`vkenv.errors.EXTRAS` (what a command checks before its work) and pyproject.toml's
    extras are one list: each extra's modules are its distributions' import names."""
    import tomllib

    from vkenv.errors import EXTRAS

    root = Path(__file__).resolve().parent.parent
    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    names = {
        extra: tuple(re.split(r"[<>=!~ ]", r, maxsplit=1)[0].replace("-", "_") for r in reqs)
        for extra, reqs in extras.items()
        if extra != "test"
    }
    assert names == EXTRAS
