"""Shared fixtures: one validated Vulkan context for the whole session.

Every GPU test runs under the Khronos validation layer (with synchronization validation),
and so does every command line a test runs (``VKENV_VALIDATION=1``);
a test fails if the layer reported anything during it, and the session fails if any object
is left alive or the teardown itself produced a message.
"""

from __future__ import annotations

import functools
import os

import pytest

# Count every repeat of a message, not only the first ten.
os.environ.setdefault("VK_LAYER_DUPLICATE_MESSAGE_LIMIT", "100000")
# Every Vulkan device made in a test, or in a command line a test runs, is validated: the
# command line then prints each message and exits 4 (tests/helpers.run_vkenv fails on any).
os.environ["VKENV_VALIDATION"] = "1"

# Tests using these fixtures need a Vulkan device: they are marked `vulkan` here.
VULKAN_FIXTURES = {"ctx", "gpu_session", "render"}


@functools.cache
def no_vulkan() -> str | None:
    """Why no Vulkan device can run the tests, or None when one can."""
    try:
        from vkenv.gpu import list_devices

        devices = list_devices()
    except Exception as exc:  # the loader itself may be missing
        return f"no Vulkan loader or device: {exc}"
    if not any(d.suitable for d in devices):
        return "no suitable Vulkan device (install mesa-vulkan-drivers for lavapipe)"
    return None


@functools.cache
def no_opengl() -> str | None:
    """Why no OpenGL 4.5 context can be made (EGL, moderngl), or None."""
    try:
        from vkenv.gl.renderer import open_gl

        open_gl().release()
    except Exception as exc:
        return f"no OpenGL 4.5 context through EGL: {exc}"
    return None


def pytest_collection_modifyitems(config, items):
    for item in items:
        if VULKAN_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.vulkan)
        if item.get_closest_marker("vulkan") and no_vulkan():
            item.add_marker(pytest.mark.skip(reason=no_vulkan()))
        if item.get_closest_marker("opengl") and no_opengl():
            item.add_marker(pytest.mark.skip(reason=no_opengl()))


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


@pytest.fixture(scope="module")
def white(tmp_path_factory):
    """A uniform white environment of light 1 (six float faces): the white furnace."""
    import numpy as np

    from vkenv.images import write_float

    d = tmp_path_factory.mktemp("white")
    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_float(d / f"{name}.exr", np.full((8, 8, 3), 1.0, np.float32))
    return str(d / "{face}.exr")
