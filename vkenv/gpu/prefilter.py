"""The GGX-prefiltered cube map: one mip level per roughness, made by a compute shader once
per environment (shaders/glsl/prefilter_ggx.comp).

Level k of L holds roughness (k / (L - 1))^p (vkenv.ggx.PrefilterLayout): level 0 is the
source itself (roughness 0), the last level roughness 1, and the levels crowd towards
small roughness, where a lobe changes fastest (with L = 6, p = 1.5: 0, 0.09, 0.25, 0.46,
0.72, 1). Materials read the level (L - 1) roughness^(1/p), and trilinear filtering between
levels interpolates roughness. Only the levels a layout names are made: the image's level
i is the mapping's level first + i, its face the source's halved first + i times.
"""

from __future__ import annotations

import math
import struct
import time
from typing import Any

import numpy as np

from ..envdata import CubeFaces, HostEnvironment, Sanitized
from ..formats import PREFILTERED_FORMAT, cube_format
from ..ggx import PrefilterLayout, prefilter_layout, split_sun
from . import sync
from .compute import ComputeProgram
from .context import Context
from .frame import DispatchRecord, UseRecord
from .resources import Composite, Image, Sampler
from .vk import vk

# Mirrors prefilter_ggx.comp: binding 0 the source samplerCube, 1 one level as storage,
# 2 the source's texels as a 2D array (level 0 copies them exactly).
PREFILTER_BINDINGS = (
    (0, "sampler", ("comp",)),
    (1, "storage-image", ("comp",)),
    (2, "sampler", ("comp",)),
)
PREFILTER_PUSH = "<iiff"  # size, samples, roughness, source size
GROUP = 8


class PrefilteredCube(Composite):
    """``source`` must be a sampled cube map with its full mip chain (the
    filtered importance sampling reads its blurred levels). ``seamless`` is the
    environment's: a non-seamless scene reads this map per face too. Made at once, or
    with ``recorded`` kept as pass records (`records`) that remake it from whatever the
    source holds when they run: a dynamic cube map's, in every frame that redraws it.
    ``into``: the map's image, made by the caller (the frame graph, from the plan's
    description: usage sampled, storage and transfer-src), which keeps owning it; None:
    the map makes its own."""

    def __init__(
        self,
        ctx: Context,
        source: Any,
        *,
        samples: int = 512,
        layout: PrefilterLayout | None = None,
        label: str = "prefiltered",
        split_sun: bool = False,
        seamless: bool = True,
        recorded: bool = False,
        into: Image | None = None,
    ):
        if recorded and split_sun:
            raise ValueError("a recorded prefiltered map cannot split the sun off (read back)")
        self.ctx, self.label, self.samples = ctx, label, samples
        self.recorded = recorded
        self.records: list[Any] = []
        self.build_ms = 0.0
        self.split_sun, self.seamless = split_sun, seamless
        self.sun_rows = np.zeros((0, 8), np.float32)
        self.sun_split: Any = None  # vkenv.ggx.SunSplit, when split_sun made one
        layout = layout or prefilter_layout([], chain=source.levels)
        if layout.levels > source.levels:
            raise ValueError(
                f"{layout.levels} prefiltered levels from a {source.levels}-level cube"
            )
        self.layout = layout
        self.source_size = source.size
        self.size = max(1, source.size >> layout.first)
        self.levels = layout.stored
        if into is not None:  # made by the caller (the frame graph), which keeps owning it
            want = (self.size, self.levels, 6, PREFILTERED_FORMAT)
            got = (into.width, into.levels, into.layers, into.format)
            if got != want:
                raise ValueError(f"{label}: the image given is {got}; the map is {want}")
        self._into = into
        super().__init__()
        try:
            self._build(source)
        except BaseException:
            self.destroy()
            raise

    def _build(self, source: Any) -> None:
        ctx, n = self.ctx, self.source_size
        self.image = self._into or self._own(
            Image(
                ctx,
                self.label,
                self.size,
                self.size,
                PREFILTERED_FORMAT,
                ("sampled", "storage", "transfer-src"),
                layers=6,
                levels=self.levels,
                cube=True,
            )
        )
        self.sampler = self._own(
            Sampler(ctx, f"{self.label}-sampler", max_lod=self.levels - 1, seamless=self.seamless)
        )
        program = ComputeProgram(
            ctx, "prefilter_ggx.comp", PREFILTER_BINDINGS, struct.calcsize(PREFILTER_PUSH)
        )
        temporary: list[Any] = []
        if self.recorded:  # its descriptor sets live as long as the records
            self._own(program)
        else:
            temporary.append(program)
        try:
            smooth = self._smooth(source, temporary)
            jobs = []
            texels = smooth.image.make_view(vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY, 0, 1)
            for level in range(self.levels):
                view = self.image.make_view(vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY, level, 1)
                dset = program.descriptor_set(f"{self.label}-level{level}")
                dset.write_image(0, smooth.view, smooth.sampler)
                dset.write_image(1, view, None, sync.layout("storage-write"))
                dset.write_image(2, texels, smooth.sampler)
                k = self.layout.first + level
                size = max(1, n >> k)
                rough = self.layout.roughness(k)
                push = struct.pack(PREFILTER_PUSH, size, self.samples, rough, float(n))
                groups = math.ceil(size / GROUP)
                jobs.append((dset, push, (groups, groups, 6)))
            if self.recorded:
                # sampled between frames: every recorded frame finds it so and leaves it so
                ctx.submit(f"{self.label} ready", lambda cb: sync.use(cb, self.image, "sampled"))
                self.records = [
                    UseRecord(self.image, "storage-write", discard=True),
                    *(DispatchRecord(program, d, push, g) for d, push, g in jobs),
                    UseRecord(self.image, "sampled"),
                ]
                return
            self._run(program, jobs)
        finally:
            for t in reversed(temporary):
                t.destroy()

    def _run(self, program: Any, jobs: list) -> None:
        """Filter every level now, each dispatch of ``jobs`` (set, push, groups) in bounded
        submissions, timed into ``build_ms``."""
        ctx = self.ctx
        # Bounded submissions (ComputeProgram.run): a progress bar can follow, and
        # Ctrl-C or SIGTERM is answered within one of them, not after the whole map.
        from ..progress import progress

        per_group = GROUP * GROUP * max(1, self.samples)
        work = sum(g[0] * g[1] * g[2] for _, _, g in jobs) * GROUP * GROUP
        t0 = time.perf_counter()
        with progress(work, f"prefilter {self.size}² x{self.samples}", "texel") as bar:
            ctx.submit(
                f"prefilter {self.label} start",
                lambda cb: sync.use(cb, self.image, "storage-write", discard=True),
            )
            for level, (dset, push, groups) in enumerate(jobs):
                program.run(
                    f"prefilter {self.label} level {level}",
                    dset,
                    push,
                    groups,
                    per_group,
                    lambda g: bar.update(g * GROUP * GROUP),
                )
            ctx.submit(
                f"prefilter {self.label} end",
                lambda cb: sync.use(cb, self.image, "sampled"),
            )
        self.build_ms = (time.perf_counter() - t0) * 1e3

    def _smooth(self, source: Any, temporary: list) -> Any:
        """The cube the levels are filtered from: with ``split_sun``, the source without
        the texels far brighter than the sky (kept in ``sun_rows`` for the per-pixel
        light list); else the source itself."""
        if not (self.split_sun and source.format in ("rgba16f", "rgba32f")):
            return source
        faces = source.read_level(0).astype(np.float32)
        rest, self.sun_split = split_sun(faces)
        rows = self.sun_rows = self.sun_split.rows
        if not len(rows):
            return source
        from .cube import CubeMap

        peak = float(rest[..., :3].max())
        env = HostEnvironment(
            CubeFaces(rest, "smooth"),
            cube_format(hdr=True, lecture=False, peak=peak, equirect=False),
            None,
            rest.shape[1],
            Sanitized(0, 0, peak),
        )
        smooth = CubeMap(self.ctx, env, label="smooth-env")
        temporary.append(smooth)
        return smooth

    @property
    def sun_texels(self) -> int:
        """Texels split off as bright sources (0 without ``split_sun``)."""
        return len(self.sun_rows)

    @property
    def view(self) -> Any:
        return self.image.view

    def read_level(self, level: int) -> Any:
        from .commands import read_level

        return read_level(self.ctx, self.image, level, np.float16)

    def __repr__(self) -> str:
        return (
            f"<PrefilteredCube {self.label!r} {self.size}x{self.size}x6 rgba16f "
            f"levels={self.levels} samples={self.samples}>"
        )
