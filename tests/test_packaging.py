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


def test_import_does_no_vulkan_work():
    code = "import sys, vkenv; print('vulkan' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "False"
