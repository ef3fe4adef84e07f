"""The GPU ground truth: brute-force Monte Carlo of the GGX lobe around given directions
(shaders/glsl/reference_ggx.comp), read from level 0 of the environment."""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np

from .compute import ComputeProgram
from .context import Context
from .resources import Buffer

# Mirrors reference_ggx.comp: 0 directions, 1 the environment, 2 the radiance out.
REFERENCE_BINDINGS = (
    (0, "storage-buffer", ("comp",)),
    (1, "sampler", ("comp",)),
    (2, "storage-buffer", ("comp",)),
)
REFERENCE_PUSH = "<IIfI"  # count, samples, roughness, seed
GROUP = 64


class ReferenceIntegrator:
    """Integrates the lobe for many directions at once; ``cube`` is a `CubeMap`."""

    def __init__(self, ctx: Context, cube: Any):
        self.ctx, self.cube = ctx, cube
        self.program = ComputeProgram(
            ctx, "reference_ggx.comp", REFERENCE_BINDINGS, struct.calcsize(REFERENCE_PUSH)
        )

    def integrate(
        self, directions: np.ndarray, roughness: float, samples: int, seed: int = 0
    ) -> np.ndarray:
        """Lobe-weighted radiance of each direction.

        Parameters
        ----------
        directions : (P, 3) float, the lobe axes; rows of zeros are skipped (output 0).
        roughness : GGX roughness, alpha = roughness^2; 0 reads the mirror direction.
        samples : random samples per direction.
        seed : selects an independent sample sequence.

        Returns
        -------
        (P, 3) float32 linear radiance.
        """
        d = np.asarray(directions, np.float32).reshape(-1, 3)
        p = len(d)
        valid = np.linalg.norm(d, axis=1) > 0
        packed = np.concatenate([d, valid[:, None].astype(np.float32)], axis=1)
        dirs = Buffer(
            self.ctx, "reference-directions", max(16, packed.nbytes), ("storage",), host=True
        )
        out = Buffer(
            self.ctx, "reference-radiance", max(16, packed.nbytes), ("storage",), host=True
        )
        dset = None
        try:
            dirs.write(packed)
            dset = self.program.descriptor_set("reference-descriptors", owned=False)
            dset.write_uniform(0, dirs, dirs.size, "storage-buffer")
            dset.write_image(1, self.cube.view, self.cube.sampler)
            dset.write_uniform(2, out, out.size, "storage-buffer")
            push = struct.pack(REFERENCE_PUSH, p, samples, float(roughness), seed)
            self.ctx.submit(
                "reference integration",
                lambda cb: self.program.record(cb, dset, push, (math.ceil(p / GROUP), 1, 1)),
            )
            return out.read(np.float32, p * 4).reshape(p, 4)[:, :3]
        finally:
            if dset is not None:
                dset.destroy()
            out.destroy()
            dirs.destroy()

    def destroy(self) -> None:
        self.program.destroy()
