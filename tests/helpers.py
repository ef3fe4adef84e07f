"""Helpers the tests import: the command line as a subprocess, and failure images."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUTPUT = ROOT / "test-output"


def run_vkenv(*args, cwd=None, env=None):
    """Run the ``vkenv`` command line as a user would: a subprocess of this interpreter.
    ``env``, when given, is the child's whole environment."""
    return subprocess.run(
        [sys.executable, "-m", "vkenv.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=300,
        check=False,
    )


def save_failure(name: str, **images: np.ndarray) -> Path:
    """Write the images of a failing comparison to test-output/<name>/ and say where."""
    from vkenv.colour import to_srgb8
    from vkenv.images import write_png

    folder = OUTPUT / name
    folder.mkdir(parents=True, exist_ok=True)
    for key, img in images.items():
        a = np.asarray(img)
        if a.dtype != np.uint8:
            a = to_srgb8(a[..., :3])
        write_png(folder / f"{key}.png", np.ascontiguousarray(a[..., :3]))
    return folder
