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
# Mirrors reference_brdf.comp: 0 normals, 1 the environment, 2 the radiance out, 3 views.
BRDF_BINDINGS = (*REFERENCE_BINDINGS, (3, "storage-buffer", ("comp",)))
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
            self.program.run(
                "reference integration",
                dset,
                push,
                (math.ceil(p / GROUP), 1, 1),
                GROUP * max(1, samples),
            )
            return out.read(np.float32, p * 4).reshape(p, 4)[:, :3]
        finally:
            if dset is not None:
                dset.destroy()
            out.destroy()
            dirs.destroy()

    def destroy(self) -> None:
        self.program.destroy()


class BrdfIntegrator:
    """The full GGX BRDF (Smith shadowing, F = 1) for given normals and view directions,
    by randomised quasi-Monte Carlo (shaders/glsl/reference_brdf.comp)."""

    def __init__(self, ctx: Context, cube: Any):
        self.ctx, self.cube = ctx, cube
        self.program = ComputeProgram(
            ctx, "reference_brdf.comp", BRDF_BINDINGS, struct.calcsize(REFERENCE_PUSH)
        )

    def integrate(
        self,
        normals: np.ndarray,
        views: np.ndarray,
        roughness: float,
        samples: int,
        seed: int = 0,
    ) -> np.ndarray:
        """Reflected radiance towards each view.

        Parameters
        ----------
        normals : (P, 3) unit surface normals; rows of zeros are skipped (output 0).
        views : (P, 3) unit directions from the surface to the eye.
        roughness : GGX roughness, alpha = roughness^2; 0 is the mirror lookup.

        Returns
        -------
        (P, 3) float32 linear radiance.
        """
        n = np.asarray(normals, np.float32).reshape(-1, 3)
        v = np.asarray(views, np.float32).reshape(-1, 3)
        p = len(n)
        valid = np.linalg.norm(n, axis=1) > 0
        packed_n = np.concatenate([n, valid[:, None].astype(np.float32)], axis=1)
        packed_v = np.concatenate([v, np.zeros((p, 1), np.float32)], axis=1)
        size = max(16, packed_n.nbytes)
        bufs = [
            Buffer(self.ctx, f"brdf-{k}", size, ("storage",), host=True)
            for k in ("normals", "radiance", "views")
        ]
        dset = None
        try:
            bufs[0].write(packed_n)
            bufs[2].write(packed_v)
            dset = self.program.descriptor_set("brdf-descriptors", owned=False)
            dset.write_uniform(0, bufs[0], size, "storage-buffer")
            dset.write_image(1, self.cube.view, self.cube.sampler)
            dset.write_uniform(2, bufs[1], size, "storage-buffer")
            dset.write_uniform(3, bufs[2], size, "storage-buffer")
            push = struct.pack(REFERENCE_PUSH, p, samples, float(roughness), seed)
            self.program.run(
                "full-BRDF reference",
                dset,
                push,
                (math.ceil(p / GROUP), 1, 1),
                GROUP * max(1, samples),
            )
            return bufs[1].read(np.float32, p * 4).reshape(p, 4)[:, :3]
        finally:
            if dset is not None:
                dset.destroy()
            for b in reversed(bufs):
                b.destroy()

    def destroy(self) -> None:
        self.program.destroy()
