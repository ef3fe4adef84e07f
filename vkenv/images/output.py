"""Atomic output: data goes to a temporary file beside the target, which replaces the target
only once complete, so a failure never leaves a partial file or clobbers an old one. A
target with other hard links is overwritten in place once the new data is complete, so its
other names see the new file too (only a failure during that last copy could leave it
partial). `OutputSet` makes several files appear together.
"""

from __future__ import annotations

import contextlib
import functools
import os
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ..errors import ImageError, not_a_file


def check_writable(path: str | Path) -> Path:
    """Fail now, before any rendering, if ``path`` cannot be written as a file."""
    path = Path(path)
    if path.is_dir():
        raise ImageError(f"{path}: output path is a directory")
    if path.exists() and (kind := not_a_file(path)):
        raise ImageError(f"{path}: output exists and is {kind}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ImageError(f"{path}: output folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ImageError(f"{path}: output folder {parent} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise ImageError(f"{path}: existing output file is not writable")
    return path


@contextlib.contextmanager
def missing_folders_made(path: str | Path) -> Iterator[list[Path]]:
    """The folders ``path`` needs that are missing, made (as a turntable's frames have
    theirs), and removed again, deepest first, if what runs inside fails and leaves them
    empty: a failed command leaves no trace. Yields the folders made."""
    parent = Path(path).parent
    made: list[Path] = []
    while str(parent) not in ("", ".") and not parent.exists():
        made.append(parent)
        parent = parent.parent
    for folder in reversed(made):
        try:
            folder.mkdir()
        except OSError as exc:
            raise ImageError(f"{path}: cannot make the output folder {folder} ({exc})") from None
    try:
        yield made
    except BaseException:
        for folder in made:
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty: what another process put there stays
        raise


DURABILITY = ("set", "file", "none")


class OutputSet:
    """Output files written together: each to a temporary file beside its target, and all
    moved into place by `commit`, with signals held off while the names change, so a
    failure, Ctrl-C or SIGTERM leaves either every file or none, and never a temporary
    file. As a context manager it commits on success and discards on any exception.
    ``durability``: "set" (the default) flushes the files to disk once, when the set
    commits (one syncfs a file system, before the renames); "file" flushes each file as it
    is written; "none" leaves it to the operating system (a crash may lose the newest
    files, never leave half of one under its name). `write` may be called from several
    threads at once (frames encoded in workers); `commit` and `discard` from one."""

    def __init__(self, durability: str = "set") -> None:
        if durability not in DURABILITY:
            raise ValueError(f"durability must be one of {DURABILITY}, got {durability!r}")
        self.durability = durability
        self._pending: list[tuple[Path, Path]] = []
        self._lock = threading.Lock()

    def write(self, path: str | Path, write: Callable[[Path], None]) -> Path:
        """Call ``write(tmp_path)`` on a temporary file beside ``path`` (moved there by
        `commit`)."""
        from ..signals import deferred

        path = check_writable(path)
        try:
            # the file made and its name listed with signals held off: a Ctrl-C between
            # the two would leave a temporary file that no discard knows of
            with deferred():
                fd, tmp = tempfile.mkstemp(
                    prefix=f".{path.name[:64]}.", suffix=".part" + path.suffix[:16], dir=path.parent
                )
                os.close(fd)
                tmp_path = Path(tmp)
                with self._lock:
                    self._pending.append((tmp_path, path))
        except OSError as exc:  # a folder that takes no new files (/proc, a full disk, ...)
            raise ImageError(f"{path}: cannot write ({exc.strerror or exc})") from None
        except BaseException:  # the held signal, delivered as the block ends
            self.discard()
            raise
        try:
            # mkstemp makes the file private; give it the mode of the file it replaces, or
            # the one a plain open() would have
            if path.is_file():
                os.chmod(tmp_path, path.stat().st_mode & 0o7777)
            else:
                os.chmod(tmp_path, 0o666 & ~_umask())
            write(tmp_path)
            if self.durability == "file":
                _fsync_path(tmp_path)
        except OSError as exc:
            self.discard()
            raise ImageError(f"{path}: cannot write ({exc.strerror or exc})") from None
        except BaseException:
            self.discard()
            raise
        return path

    def _flush(self) -> None:
        """Durability "set": every pending file on disk before any takes its name."""
        if self.durability != "set" or not self._pending:
            return
        folders = {tmp.parent for tmp, _ in self._pending}
        for folder in folders:
            if not _syncfs(folder):  # no syncfs here: each file of that folder
                for tmp, _ in self._pending:
                    if tmp.parent == folder:
                        _fsync_path(tmp)

    def commit(self) -> list[Path]:
        """Move every written file into place; returns the targets."""
        from ..signals import deferred

        done = []
        try:
            self._flush()
            with deferred():
                for tmp, path in self._pending:
                    if path.is_file() and path.stat().st_nlink > 1:
                        _copy_into(tmp, path)  # keep the inode its other names share
                    else:
                        os.replace(tmp, path)
                    done.append(path)
        except OSError as exc:
            self.discard()
            raise ImageError(f"{exc.filename}: cannot write ({exc.strerror or exc})") from None
        except BaseException:  # a signal while the set is flushed: none of it lands
            self.discard()
            raise
        self._pending.clear()
        return done

    def discard(self) -> None:
        """Remove every temporary file not yet moved into place."""
        with self._lock:
            pending, self._pending = self._pending, []
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, kind: object, *exc: object) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()


_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    """The process's umask (read by setting it: under a lock, as threads may write)."""
    with _UMASK_LOCK:
        mask = os.umask(0)
        os.umask(mask)
    return mask


def _fsync_path(path: Path) -> None:
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


@functools.cache
def _syncfs_call() -> Any:
    """libc's syncfs, looked up once (find_library runs ldconfig), or None."""
    import ctypes
    import ctypes.util

    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True).syncfs
    except (OSError, AttributeError):
        return None


def _syncfs(folder: Path) -> bool:
    """Flush the file system holding ``folder`` to disk (Linux's syncfs: one call for
    every file written there); False where there is no syncfs."""
    import ctypes

    syncfs = _syncfs_call()
    if syncfs is None:
        return False
    fd = os.open(folder, os.O_RDONLY)
    try:
        if syncfs(fd) != 0:
            err = ctypes.get_errno()
            raise OSError(err, os.strerror(err), str(folder))
    finally:
        os.close(fd)
    return True


def _copy_into(tmp: Path, path: Path) -> None:
    """Write the finished ``tmp`` over ``path`` in place, then remove it: a file with
    other hard links keeps them (a rename would leave them on the old contents)."""
    import shutil

    with open(tmp, "rb") as src, open(path, "r+b") as dst:
        dst.truncate(0)
        shutil.copyfileobj(src, dst, 1 << 20)
        dst.flush()
        os.fsync(dst.fileno())
    tmp.unlink()


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then move it into place."""
    with OutputSet() as out:
        return out.write(path, write)


def write_file(
    path: str | Path, write: Callable[[Path], None], into: OutputSet | None = None
) -> Path:
    """``write(tmp_path)`` as one atomic file, or as a member of ``into``."""
    return atomic_write(path, write) if into is None else into.write(path, write)
