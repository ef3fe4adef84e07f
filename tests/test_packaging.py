"""The wheel carries the SPIR-V and assets, and `import vkenv` needs no Vulkan."""

import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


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
