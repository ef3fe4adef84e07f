"""The one error tree of vkenv: every failure a user can cause is a `VkenvError`."""

from __future__ import annotations


class VkenvError(Exception):
    """Base class: the CLI prints its message on one line and exits non-zero."""


class SceneError(VkenvError):
    """A scene file or scene dictionary is invalid; the message names the field."""


class ImageError(VkenvError):
    """An image file (environment face, equirect, output) cannot be read or written."""


class MeshError(VkenvError):
    """A mesh file cannot be loaded or holds no usable triangles."""


class GpuError(VkenvError):
    """Vulkan is missing, no device fits, or a Vulkan call failed."""


def not_a_file(path, kind: str = "file") -> str | None:
    """What ``path`` is when it is not a regular file one can read ("a folder", "a FIFO",
    "a device", "a socket", "no such {kind}"), or None when it is one: the words of every
    reader's refusal."""
    import os
    import stat

    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return f"no such {kind}"
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder, not a file"
    if stat.S_ISFIFO(mode):
        return "a FIFO, not a regular file"
    if stat.S_ISSOCK(mode):
        return "a socket, not a regular file"
    return "a device, not a regular file"


def _missing(module: str, extra: str, what: str) -> VkenvError:
    return VkenvError(
        f"{what} needs the Python package {module.split('.')[0]!r} (the {extra!r} extra): "
        f"bash tools/install.sh --all in the clone, or pip install 'vkenv[{extra}]'"
    )


def optional(module: str, extra: str, what: str):
    """Import ``module``, an optional dependency; when it is missing, a `VkenvError` saying
    which extra installs it (``what`` is the feature that needs it)."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise _missing(module, extra, what) from exc


# pyproject.toml's extras, by the modules each installs (tests/test_packaging.py holds the
# two together)
EXTRAS = {
    "report": ("matplotlib", "flip_evaluator"),
    "gl": ("moderngl", "flip_evaluator"),
    "video": ("imageio_ffmpeg",),
    "truth": ("mitsuba",),
    "cluster": ("ray",),
    "denoise": ("pyoidn",),
}


def require(extra: str, what: str) -> None:
    """Before any work: the `optional` error for the first module of ``extra`` that is
    not installed; nothing is imported."""
    import importlib.util

    for module in EXTRAS[extra]:
        if importlib.util.find_spec(module) is None:
            raise _missing(module, extra, what)


class MemoryBudgetError(VkenvError):
    """An input would need more memory than the budget allows (`vkenv.budget`)."""


class ValidationError(VkenvError):
    """The validation layer reported messages (``messages``) during work asked to run
    under it; the work's result is in ``result`` where there is one."""

    def __init__(self, messages: list[str], result: object = None):
        self.messages, self.result = list(messages), result
        first = messages[0] if messages else ""
        super().__init__(
            f"the validation layer reported {len(messages)} message(s); the first: {first}"
        )


class Interrupted(KeyboardInterrupt):
    """A signal (SIGINT, SIGTERM, SIGHUP) asked the work to stop; ``signum`` says which.
    The CLI exits 128 + signum, after every temporary file is removed."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"signal {signum}")
