"""Signals for the command line: SIGTERM and SIGHUP interrupt the work the way Ctrl-C
does, as an exception, so that every ``finally`` and ``except BaseException`` on the way
out runs: temporary files are removed and Vulkan objects destroyed. The work answers
within one bounded GPU submission (`vkenv.budget.SUBMIT_WORK`) or one band of CPU
work. A second signal while the first is being handled is ignored, so cleanup is not cut
short; the CLI exits 128 + the first signal's number (130 for Ctrl-C, 143 for SIGTERM).

Only the CLI installs these handlers (`handled`); importing vkenv changes nothing.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from .errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextmanager
def _handlers(handler: Any) -> Iterator[None]:
    """``handler`` for every one of `SIGNALS` within the block; the old ones back after it,
    every one of them, even when a signal's handler raises while they are swapped (a
    handler runs at some bytecode after its signal came, which may be mid-swap)."""
    old = {s: signal.getsignal(s) for s in SIGNALS}  # read before any is changed
    try:
        for s in SIGNALS:
            signal.signal(s, handler)
        yield
    finally:
        _put_back(list(old.items()))


def _put_back(handlers: list[tuple[int, Any]]) -> None:
    if handlers:
        s, h = handlers[0]
        try:  # None: a handler set outside Python, which Python cannot put back
            signal.signal(s, signal.SIG_DFL if h is None else h)
        finally:  # the rest too, whatever the old handler of this one does meanwhile
            _put_back(handlers[1:])


@contextmanager
def handled() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise `Interrupted` (once)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    seen: list[int] = []

    def on_signal(signum: int, frame: Any) -> None:
        if seen:
            return  # already on the way out
        seen.append(signum)
        raise Interrupted(signum)

    # A handler runs at whatever bytecode comes next, which may be inside a finaliser or a
    # weakref callback (a WeakSet's removal), where Python prints "Exception ignored" and
    # goes on: the signal would be lost and the command exit 0. Such an exception comes to
    # sys.unraisablehook: the signal is then sent again, from a thread, so that it lands
    # once the finaliser (and the hook, where it would be swallowed too) has returned; one
    # that lands in another finaliser comes back here and is sent once more.
    previous = sys.unraisablehook

    def on_unraisable(unraisable: Any) -> None:
        exc = unraisable.exc_value
        if isinstance(exc, Interrupted) and seen:
            seen.clear()
            # a few ms later: Thread.start waits for the thread, and a signal landing
            # before start returns would land in this hook
            again = threading.Timer(0.005, os.kill, (os.getpid(), exc.signum))
            again.daemon = True
            again.start()
            return
        previous(unraisable)

    sys.unraisablehook = on_unraisable
    try:
        with _handlers(on_signal):
            yield
    finally:
        sys.unraisablehook = previous


@contextmanager
def deferred() -> Iterator[None]:
    """Within the block, the handled signals wait (a group of renames that must happen
    all or not at all); one that came meanwhile goes to the handler that was there when
    the block ends. The handlers are swapped for one that only notes the signal, rather
    than the signals blocked: Python runs a handler at some bytecode after the signal
    came, so a signal that arrived just before a block would still interrupt it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if any(signal.getsignal(s) is None for s in SIGNALS):  # a handler set outside Python
        signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)  # cannot be put back: block
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
        return
    came: list[int] = []

    def note(signum: int, frame: Any) -> None:
        came.append(signum)

    try:
        with _handlers(note):
            yield
    finally:
        for s in dict.fromkeys(came):  # each once, in the order they came
            signal.raise_signal(s)  # the restored handler runs it (raises, or ends us)
