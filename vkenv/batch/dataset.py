"""What a dataset holds beside each frame for a trainer (a sweep's ``[dataset]`` table):
a depth image and a mask a frame, and the box instant-ngp trains in.

Depth is the view-space depth (the distance along the camera's axis, what an RGB-D sensor
gives and what nerfstudio and instant-ngp take by default), stored as whole numbers of
``depth_unit`` scene units: a 16-bit PNG (``png``), or float32 in ``.npy`` (``npy``);
0 where no object covers the pixel. A mask is the coverage (alpha) of the objects, 8 bits,
0 outside them.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SceneError
from ..schema import Spec, Where, build, spec_field

DEPTH_FORMATS = ("png", "npy")
PNG16_MAX = 65535
AABB_SCALES = (1, 2, 4, 8, 16, 32, 64, 128)  # instant-ngp's: powers of two up to 128


@dataclass(frozen=True)
class DatasetOptions:
    """A sweep's ``[dataset]`` table (docs/batch.md)."""

    depth: str | None = spec_field(
        None, Spec("choice", "a depth image a frame", choices=DEPTH_FORMATS, none_ok=True)
    )
    depth_unit: float = spec_field(
        0.001,
        Spec("number", "scene units a stored depth step is", lo=0, lo_open=True, hi=1e9),
    )
    mask: bool = spec_field(False, Spec("bool", "a mask a frame (the objects' coverage)"))
    aabb_scale: int | None = spec_field(
        None, Spec("choice", "instant-ngp's aabb_scale", choices=AABB_SCALES, none_ok=True)
    )

    @classmethod
    def cross_check(cls, values: dict, at: Where) -> None:
        pass

    def files(self, name: str) -> tuple[str, ...]:
        """The files a frame called ``name`` has beside its picture, by this table."""
        depth = (f"{name}.depth.{self.depth}",) if self.depth else ()
        return depth + ((f"{name}.mask.png",) if self.mask else ())

    def aovs(self) -> tuple[str, ...]:
        """The AOVs these files are made of."""
        return (("depth",) if self.depth else ()) + (("alpha",) if self.mask else ())

    def encode(self, name: str, aovs: dict[str, np.ndarray], level: int) -> dict[str, bytes]:
        """The depth and mask files of frame ``name`` from its AOVs (PNGs at zlib
        ``level``, the frames' own)."""
        from ..images import encode_png

        out = {}
        if self.depth:
            stored = _stored_depth(aovs["depth"], self.depth_unit, self.depth, name)
            if self.depth == "png":
                out[f"{name}.depth.png"] = encode_png(stored[..., None], level)
            else:
                buf = io.BytesIO()
                np.save(buf, stored, allow_pickle=False)
                out[f"{name}.depth.npy"] = buf.getvalue()
        if self.mask:
            alpha = np.clip(np.rint(aovs["alpha"] * 255), 0, 255).astype(np.uint8)
            out[f"{name}.mask.png"] = encode_png(alpha[..., None], level)
        return out


def _stored_depth(depth: np.ndarray, unit: float, kind: str, name: str) -> np.ndarray:
    """``depth`` (inf where nothing is) in steps of ``unit``, 0 for nothing: uint16 for a
    PNG (a surface nearer than half a step is 1, not 0), float32 for .npy."""
    covered = np.isfinite(depth)
    steps = np.where(covered, depth / unit, 0.0)
    if kind == "npy":
        return steps.astype(np.float32)
    if covered.any() and steps[covered].max() > PNG16_MAX + 0.5:
        raise SceneError(
            f"{name}: depth {float(depth[covered].max()):g} is past what a 16-bit PNG holds "
            f"at dataset.depth_unit {unit:g} ({PNG16_MAX * unit:g})"
        )
    return np.where(covered, np.maximum(np.rint(steps), 1), 0).astype(np.uint16)


def dataset_options(data: Any, origin: str) -> DatasetOptions:
    """The ``[dataset]`` table checked; errors name the sweep file and the field."""
    return build(DatasetOptions, data, Where(origin, "dataset"))


Box = tuple[np.ndarray, np.ndarray]


def variant_boxes(sweep: Any) -> list[Box | None]:
    """Each variant's objects' box, lowest and highest corner as placed (None without
    objects); variants that differ only in environment or material share one (a mesh is
    read once a shape, not once a variant)."""
    from ..scenefile import objects_box

    known: dict[tuple, Box | None] = {}
    out = []
    for s in sweep.scenes:
        key = (s.base_dir, *((o.shape, o.mesh, o.part, o.segments, o.position, o.rotation,
                              o.scale) for o in s.objects))  # fmt: skip
        if key not in known:
            known[key] = objects_box(s.objects, s.base_dir) if s.objects else None
        out.append(known[key])
    return out


def check_depth_range(sweep: Any, boxes: list[Box | None]) -> None:
    """Refuse, before anything renders, a 16-bit depth unit too small for what the frames
    can see: a view depth is at most the distance to the objects' farthest box corner, or
    the far plane. ``boxes``: `variant_boxes`."""
    opts = sweep.dataset
    if opts.depth != "png":
        return
    seen = [f for f in sweep.frames if boxes[f.variant] is not None]
    if not seen:
        return
    eyes = np.array([f.camera.eye for f in seen], np.float64)
    lo = np.array([boxes[f.variant][0] for f in seen])
    hi = np.array([boxes[f.variant][1] for f in seen])
    far = np.linalg.norm(np.maximum(abs(eyes - lo), abs(eyes - hi)), axis=1)  # the corner
    depth = np.minimum(far, [f.camera.far for f in seen])
    k = int(np.argmax(depth))
    deepest, where = float(depth[k]), seen[k].name
    limit = PNG16_MAX * opts.depth_unit
    if deepest > limit:
        raise SceneError(
            f"{sweep.origin}: dataset.depth_unit: {where} can see depths up to {deepest:.4g}, "
            f"a 16-bit PNG of depth_unit {opts.depth_unit:g} holds at most {limit:.4g}; "
            f'make depth_unit at least {deepest / PNG16_MAX:.3g} or write depth = "npy"'
        )


def ngp_box(scene: Any, box: Box | None, opts: DatasetOptions) -> dict:
    """instant-ngp's ``scale``, ``offset`` and ``aabb_scale`` for ``scene``, whose objects
    fill ``box``: the box scaled to 0.8 of the unit cube and centred in it (so
    ``aabb_scale`` 1 holds them); 128, the largest, when the environment is drawn behind
    them (a sky at infinity). Without objects, instant-ngp's defaults."""
    aabb = opts.aabb_scale or (128 if scene.environment.background or box is None else 1)
    if box is None:
        return {"aabb_scale": aabb}
    lo, hi = box
    scale = 0.8 / max(float((hi - lo).max()), 1e-9)
    offset = 0.5 - scale * (lo + hi) / 2
    return {"aabb_scale": aabb, "scale": scale, "offset": offset.tolist()}
