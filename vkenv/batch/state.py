"""A folder's state: which sweep its frames belong to (``.vkenv-batch.json``), which frames
are missing, and the chunks they are handed out in.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Sequence
from pathlib import Path

from ..errors import SceneError
from .sweep import Frame, Sweep

STATE = ".vkenv-batch.json"  # which sweep a folder's frames belong to


def pending(sweep: Sweep, folder: Path) -> list[Frame]:
    """The frames whose files are not all in ``folder`` (and its variants' folders)."""
    have = set()
    for sub in set(sweep.folders()):
        where = folder / sub
        if where.is_dir():
            have.update(f"{sub}/{n}" if sub else n for n in os.listdir(where))
    return [f for f in sweep.frames if not all(n in have for n in sweep.files(f))]


def _frame_folders(folder: Path) -> list[Path]:
    """``folder`` and the variant folders in it: where frames may be."""
    subs = [p for p in folder.iterdir() if p.name.startswith("variant_") and p.is_dir()]
    return [folder, *sorted(subs)]


def claim(sweep: Sweep, folder: Path) -> None:
    """Make ``folder`` this sweep's (made if missing): refuse one holding another sweep's
    frames; remove what a killed run left half-written (temporary files)."""
    from ..images import atomic_write

    folder.mkdir(parents=True, exist_ok=True)
    state = folder / STATE
    where = _frame_folders(folder)
    frames_there = any(n.startswith("frame_") for d in where for n in os.listdir(d))
    if state.is_file() and not frames_there:
        state.unlink()  # a run that failed before its first frame: the folder is free
    if state.is_file():
        try:
            theirs = json.loads(state.read_text()).get("sweep")
        except (OSError, ValueError):
            theirs = None
        if theirs != sweep.digest:
            raise SceneError(
                f"{folder}: holds the frames of another sweep ({STATE}), or of this one "
                "before a file it reads changed; write this one into a new folder"
            )
    elif frames_there:
        raise SceneError(f"{folder}: holds frames of no known sweep; use an empty folder")
    for d in where:
        for n in os.listdir(d):
            if n.startswith(".frame_") and ".part" in n:
                (d / n).unlink(missing_ok=True)
    ours = set(sweep.folders())
    for d in where[1:]:  # an earlier sweep's empty variant folders (it failed before a frame)
        if d.name not in ours and not any(d.iterdir()):
            d.rmdir()
    for sub in ours:
        (folder / sub).mkdir(exist_ok=True)
    if not state.is_file():
        info = {"sweep": sweep.digest, "origin": sweep.origin, "frames": len(sweep.frames)}
        atomic_write(state, lambda p: p.write_text(json.dumps(info, indent=2) + "\n"))


def chunks(sweep: Sweep, frames: Sequence[Frame], size: int) -> list[list[Frame]]:
    """``frames`` in runs of at most ``size`` of one variant (a worker keeps one renderer
    a variant)."""
    out: list[list[Frame]] = []
    for _, group in itertools.groupby(sorted(frames, key=lambda f: f.index), lambda f: f.variant):
        group = list(group)
        out += [group[i : i + size] for i in range(0, len(group), size)]
    return out
