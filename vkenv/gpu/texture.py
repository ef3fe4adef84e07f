"""Sampled textures made from host arrays: a 2D texture (a glTF material's, with its mip
chain blitted level by level, wrapping; or a table, clamped) and a small cube map without
mips (the irradiance), each with its sampler."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..formats import mip_levels
from .commands import upload_layers
from .context import Context
from .cube import record_mip_chain
from .resources import Composite, Image, Sampler


class Texture(Composite):
    """``texels`` (layers, H, W, 4) uploaded into an image of format ``fmt``: one layer a
    2D texture (``mips``: with its whole chain; ``wrap``: repeating in u and v), six a cube
    map (no mips, seamless, clamped)."""

    def __init__(
        self,
        ctx: Context,
        label: str,
        texels: np.ndarray,
        fmt: str,
        *,
        mips: bool = False,
        wrap: bool = False,
    ):
        super().__init__()
        layers, h, w = texels.shape[:3]
        cube = layers == 6
        levels = mip_levels(max(w, h)) if mips else 1
        try:
            usage = ("sampled", "transfer-src", "transfer-dst")
            self.image = self._own(
                Image(ctx, label, w, h, fmt, usage, layers=layers, levels=levels, cube=cube)
            )
            upload_layers(ctx, self.image, texels, "transfer-dst" if levels > 1 else "sampled")
            if levels > 1:
                ctx.submit(f"mip chain {label}", lambda cb: record_mip_chain(cb, self.image))
            self.sampler = self._own(
                Sampler(ctx, f"{label}-sampler", max_lod=levels, repeat=wrap and not cube)
            )
        except BaseException:
            self.destroy()
            raise
        self.label = label

    @property
    def view(self) -> Any:
        return self.image.view

    def __repr__(self) -> str:
        return f"<Texture {self.label!r} {self.image._describe()}>"
