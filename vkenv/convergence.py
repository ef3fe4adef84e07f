"""How far a traced still is from what its passes converge to, estimated while they
accumulate, and when to stop: render.target_error (the estimate at most that) and
render.time_limit (seconds), render.accumulate the most passes either way.

The passes are dealt into two halves, two passes at a time (passes 0, 1 to the first,
2, 3 to the second, 4, 5 to the first, ...: each half's pixel points and jitters spread
over the whole pixel, where odd against even passes would split Halton's first axis
into the pixel's two halves). The halves are independent estimates of the same picture,
so their difference is noise alone: for halves of n_a and n_b passes, |mean_a - mean_b|
times sqrt(n_a n_b) / (n_a + n_b) has the expected size of the whole mean's own error,
pixel by pixel. The estimate of a class of pixels is that summed over its pixels and
channels over the mean picture's sum there: the measure `vkenv accuracy` reports against
a path-traced truth (mean absolute error over the mean), of the noise alone; a bias (the
bounces cut off, an approximation's) it cannot see. The classes are the pixels of each
traced object the raster saw (the surfaces, one sample a pixel, of at least
`MIN_PIXELS`) and all of them together; the worst decides. It is checked every
`vkenv.settings.CHECK_PASSES` passes, where the halves are equal.

Host memory: two half sums in float32 (RGB) and the estimate's temporaries,
`vkenv.budget.convergence_bytes`, counted before the first pass. Not thread-safe: one
renderer's still at a time (the renderer holds its lock around it).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .settings import CHECK_PASSES

# a traced object's pixels are a class of their own from this many (fewer: too few for
# the spread to say much; they still count in "all")
MIN_PIXELS = 16
ALL = "all traced pixels"


def watched(render: Any) -> bool:
    """The still of these render settings stops by an estimate or a clock (and reads its
    surfaces back for the estimate's classes)."""
    return render.target_error > 0 or render.time_limit > 0


def half_of(jitter_pass: int) -> int:
    """The half (0 or 1) accumulated pass ``jitter_pass`` goes to: two passes at a time."""
    return (jitter_pass >> 1) & 1


def object_names(objects: Iterable[Any]) -> dict[int, str]:
    """The classes' names of a scene's ``objects``: "object 1 (knot)"."""
    return {i: f"object {i} ({o.shape})" for i, o in enumerate(objects)}


def classes_of(objects: np.ndarray, traced: Iterable[int], names: dict[int, str]) -> dict:
    """The classes of pixels the estimate is made over: (H, W) boolean masks of each
    traced object's pixels (``objects``: each pixel's object, -1 none) with at least
    `MIN_PIXELS`, by ``names``, and of all traced objects' pixels (`ALL`)."""
    ids = np.rint(objects).astype(np.int64)
    every = np.isin(ids, np.asarray(sorted(traced), np.int64))
    out = {ALL: every}
    for i in sorted(traced):
        mask = ids == i
        if int(mask.sum()) >= MIN_PIXELS:
            out[names.get(i, f"object {i}")] = mask
    return out


@dataclass
class Converged:
    """Where an accumulated still stopped: ``passes`` accumulated passes (each of every
    chunk of paths), in ``seconds``; ``estimate`` the last estimate by class (empty where
    none was made); ``reason``: "target", "time" or "most passes"."""

    passes: int
    seconds: float
    estimate: dict[str, float] = field(default_factory=dict)
    reason: str = "most passes"

    @property
    def worst(self) -> tuple[str, float] | None:
        """The class with the largest estimate, and it."""
        if not self.estimate:
            return None
        name = max(self.estimate, key=lambda k: self.estimate[k])
        return name, self.estimate[name]

    def describe(self) -> str:
        """One line for a user: the passes, the time, the estimate, why it stopped."""
        why = {
            "target": "reached the target error",
            "time": "reached the time limit",
            "most passes": "ran render.accumulate's passes",
        }[self.reason]
        line = f"{self.passes} passes in {self.seconds:.1f} s ({why})"
        w = self.worst
        if w is not None:
            line += f"; estimated error {w[1]:.2%} ({w[0]}"
            if len(self.estimate) > 1:
                rest = ", ".join(f"{k} {v:.2%}" for k, v in self.estimate.items() if k != w[0])
                line += f"; {rest}"
            line += ")"
        return line


class Watch:
    """The halves of a still being accumulated, and the stopping rule."""

    def __init__(self, target_error: float, time_limit: float, classes: dict) -> None:
        self.target = target_error
        self.limit = time_limit
        self.classes = classes
        self.sums: np.ndarray | None = None
        self.counts = [0, 0]
        self.start = time.perf_counter()
        self.estimate: dict[str, float] = {}

    def add(self, picture: np.ndarray, jitter_pass: int) -> None:
        """One pass's picture ((H, W, >=3) float linear) into its half."""
        rgb = np.asarray(picture)[..., :3]
        if self.sums is None:
            self.sums = np.zeros((2, *rgb.shape), np.float32)
        h = half_of(jitter_pass)
        self.sums[h] += rgb
        self.counts[h] += 1

    def spread(self) -> dict[str, float]:
        """The estimate by class (see the module docstring); empty while a half is."""
        na, nb = self.counts
        if self.sums is None or na == 0 or nb == 0:
            return {}
        scale = math.sqrt(na * nb) / (na + nb)
        diff = np.abs(self.sums[0] / na - self.sums[1] / nb).sum(-1) * scale
        level = (self.sums[0] + self.sums[1]).sum(-1) / (na + nb)
        out = {}
        for name, mask in self.classes.items():
            if mask.any():
                out[name] = float(diff[mask].sum() / max(float(level[mask].sum()), 1e-30))
        return out

    def stop(self, done: int) -> str | None:
        """Why to stop after ``done`` whole accumulated passes, or None to go on."""
        if self.limit > 0 and time.perf_counter() - self.start >= self.limit:
            self.estimate = self.spread()
            return "time"
        if self.target > 0 and done % CHECK_PASSES == 0:
            self.estimate = self.spread()
            if self.estimate and max(self.estimate.values()) <= self.target:
                return "target"
        return None

    def result(self, passes: int, reason: str) -> Converged:
        if reason == "most passes":  # a stop made its estimate as it stopped
            self.estimate = self.spread()
        return Converged(passes, time.perf_counter() - self.start, self.estimate, reason)
