"""Progress bars on long work (tqdm), on stderr, only where someone can see them.

A bar appears after a second of work (shorter jobs print nothing; ``VKENV_PROGRESS_DELAY``
sets another wait, in seconds), only when stderr is a terminal, and never once `quiet` is
set (the CLI's ``--quiet``). It is a context manager:
``with progress(total, "prefilter", unit="texel") as bar: bar.update(n)``, or closed by
``bar.close()``.
"""

from __future__ import annotations

import sys
from typing import Any

# Set by the command line's --quiet; library callers may set it too.
QUIET = False


class _Silent:
    def update(self, n: float = 1) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> _Silent:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


DELAY_ENV = "VKENV_PROGRESS_DELAY"  # seconds before a bar shows (default 1; the tests' 0)


def _delay() -> float:
    import os

    try:
        return max(0.0, float(os.environ.get(DELAY_ENV, "1")))
    except ValueError:
        return 1.0


def progress(total: float, desc: str, unit: str = "it") -> Any:
    """A bar counting to ``total`` (or a silent stand-in where no one would see it, or
    where ``total`` is at most 1: one step has nothing to count)."""
    if QUIET or total <= 1 or not sys.stderr.isatty():
        return _Silent()
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=f"vkenv: {desc}",
        unit=unit,
        delay=_delay(),
        leave=False,
        file=sys.stderr,
        # k and M for big counts; a small one as it is ("30/200", not tqdm's "30.0/200")
        unit_scale=total >= 1000,
        dynamic_ncols=True,
    )
