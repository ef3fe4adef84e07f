"""Shared fixtures: one validated Vulkan context for the whole session.

Every GPU test runs under the Khronos validation layer (with synchronization validation);
a test fails if the layer reported anything during it, and the session fails if any object
is left alive or the teardown itself produced a message.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

# Count every repeat of a message, not only the first ten.
os.environ.setdefault("VK_LAYER_DUPLICATE_MESSAGE_LIMIT", "100000")

ROOT = Path(__file__).resolve().parent.parent
OUTPUT = ROOT / "test-output"


def run_vkenv(*args, cwd=None, env=None):
    """Run the ``vkenv`` command line as a user would: a subprocess of this interpreter.
    ``env``, when given, is the child's whole environment."""
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "vkenv.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=300,
        check=False,
    )


@pytest.fixture(scope="session")
def gpu_session():
    from vkenv.gpu import Context

    ctx = Context(validation=True)
    yield ctx
    leftover = ctx.live_objects()
    ctx.close()
    assert not leftover, f"objects left alive at the end of the session: {leftover}"
    assert not ctx.messages, "validation messages at teardown:\n" + "\n".join(ctx.messages)


@pytest.fixture
def ctx(gpu_session):
    """The session context; fails the test on any validation message or leaked object."""
    before = set(gpu_session.live_objects())
    start = len(gpu_session.messages)
    yield gpu_session
    new = gpu_session.messages[start:]
    del gpu_session.messages[start:]
    assert not new, "validation layer reported:\n" + "\n".join(new)
    leaked = set(gpu_session.live_objects()) - before
    assert not leaked, f"objects left alive by the test: {sorted(leaked)}"


@pytest.fixture
def render(ctx):
    """render(scene, **options) -> pixels, on the shared context; cleans up after itself."""
    from vkenv import Renderer

    def _render(scene, **options):
        with Renderer(scene, context=ctx, **options) as r:
            return r.render()

    return _render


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
