"""The GGX-prefiltered cube map: one mip level per roughness, made by a compute shader once
per environment (shaders/glsl/prefilter_ggx.comp).

Level k of L holds roughness k / (L - 1): level 0 is the source itself (roughness 0), the
last level roughness 1, and trilinear filtering between levels interpolates roughness.
"""

from __future__ import annotations

import math
import struct
import time
from typing import Any

from .commands import GENERAL, SHADER_READ, UNDEFINED, transition
from .compute import ComputeProgram
from .context import Context
from .resources import Composite, Image, Sampler
from .vk import vk

# Mirrors prefilter_ggx.comp: binding 0 the source samplerCube, 1 one level as storage,
# 2 the source's texels as a 2D array (level 0 copies them exactly).
PREFILTER_BINDINGS = (
    (0, "sampler", ("comp",)),
    (1, "storage-image", ("comp",)),
    (2, "sampler", ("comp",)),
)
PREFILTER_LEVELS = 6
GROUP = 8


def level_roughness(level: int, levels: int) -> float:
    """The documented mapping: level k of ``levels`` holds roughness k / (levels - 1)."""
    return level / (levels - 1) if levels > 1 else 0.0


class PrefilteredCube(Composite):
    """``source`` must be a cube map in SHADER_READ layout with its full mip chain (the
    filtered importance sampling reads its blurred levels)."""

    def __init__(
        self,
        ctx: Context,
        source: Any,
        *,
        samples: int = 512,
        levels: int = PREFILTER_LEVELS,
        label: str = "prefiltered",
    ):
        self.ctx, self.label, self.samples = ctx, label, samples
        self.size = source.size
        self.levels = max(1, min(levels, source.levels))
        super().__init__()
        try:
            self._build(source)
        except BaseException:
            self.destroy()
            raise

    def _build(self, source: Any) -> None:
        ctx, n = self.ctx, self.size
        self.image = self._own(
            Image(
                ctx,
                self.label,
                n,
                n,
                "rgba16f",
                ("sampled", "storage", "transfer-src"),
                layers=6,
                levels=self.levels,
                cube=True,
            )
        )
        self.sampler = self._own(Sampler(ctx, f"{self.label}-sampler", max_lod=self.levels - 1))
        program = ComputeProgram(ctx, "prefilter_ggx.comp", PREFILTER_BINDINGS, 16)
        try:
            jobs = []
            texels = source.image.make_view(vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY, 0, 1)
            for level in range(self.levels):
                view = self.image.make_view(vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY, level, 1)
                dset = program.descriptor_set(f"{self.label}-level{level}")
                dset.write_image(0, source.view, source.sampler)
                dset.write_image(1, view, None, GENERAL)
                dset.write_image(2, texels, source.sampler)
                size = max(1, n >> level)
                push = struct.pack(
                    "<iiff", size, self.samples, level_roughness(level, self.levels), float(n)
                )
                groups = math.ceil(size / GROUP)
                jobs.append((dset, push, (groups, groups, 6)))

            def record(cb: Any) -> None:
                transition(cb, self.image, UNDEFINED, GENERAL)
                for dset, push, groups in jobs:
                    program.record(cb, dset, push, groups)
                transition(cb, self.image, GENERAL, SHADER_READ)

            t0 = time.perf_counter()
            ctx.submit(f"prefilter {self.label}", record)
            self.build_ms = (time.perf_counter() - t0) * 1e3
        finally:
            program.destroy()

    @property
    def view(self) -> Any:
        return self.image.view

    def read_level(self, level: int) -> Any:
        import numpy as np

        from .commands import read_level

        return read_level(self.ctx, self.image, level, SHADER_READ, np.float16)

    def __repr__(self) -> str:
        return (
            f"<PrefilteredCube {self.label!r} {self.size}x{self.size}x6 rgba16f "
            f"levels={self.levels} samples={self.samples}>"
        )
