"""What a renderer hands back, on the host: a `Picture` (a frame, shown in Jupyter as its
PNG would be), the frame's output made from the target's pixels (`picture_of`), the
surfaces read back (`decode_surfaces`), and the records of what a frame took and what
the renderer built (`FrameTimes`, `RenderInfo`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .records import Prepared


class Picture(np.ndarray):
    """A rendered frame: a plain numpy array that also shows itself in Jupyter (IPython
    calls ``_repr_png_``). A float frame is shown as its PNG would be: through the tone map
    the scene gives 8-bit output (``tonemap``, set by `Renderer.render`), sRGB-encoded."""

    tonemap: str = "none"

    def __array_finalize__(self, obj: Any) -> None:
        self.tonemap = getattr(obj, "tonemap", "none")

    def _repr_png_(self) -> bytes:
        from .colour import to_srgb8, tonemap
        from .images import png_bytes

        a = np.asarray(self)
        if a.dtype != np.uint8:
            a = to_srgb8(tonemap(np.nan_to_num(a[..., :3]), self.tonemap))
        return png_bytes(a)


@dataclass
class FrameTimes:
    """Where one frame's wall time went, in milliseconds."""

    uniforms_ms: float = 0.0
    gpu_ms: float = 0.0
    readback_ms: float = 0.0
    total_ms: float = 0.0


@dataclass
class RenderInfo:
    """What the renderer built and decided, for reports and `vkenv plan`-style output."""

    device: str = ""
    cube: str = ""
    target: str = ""
    tonemap: str = ""
    prefilter_ms: float | None = None
    traversal: str = ""  # traced reflections: "ray-query" or "bvh" ("" where none)
    trace_build_ms: float | None = None  # the BVH's or acceleration structures' build
    notes: list[str] = field(default_factory=list)
    passes: list[str] = field(default_factory=list)


def describe_build(info: RenderInfo, prepared: Prepared, built: Any) -> None:
    """Fill ``info`` with what was built for ``prepared`` (``built``: a resource of the
    frame by name, `vkenv.passes.base.Resources.peek`): the cube, the target, the tone
    map, the traversal, and the notes (the prepared scene's, then what building found)."""
    r, cube = prepared.scene.render, built("environment")
    info.cube = repr(cube)
    info.target = (
        f"{r.width}x{r.height} {prepared.plan.target_format} samples={r.samples} "
        f"supersample={r.supersample}"
    )
    info.tonemap = prepared.tonemap
    info.notes = list(prepared.notes)
    rays = built("scene-rays")
    if rays is not None:
        info.traversal, info.trace_build_ms = rays.traversal, rays.build_ms
        info.notes.append(
            f"traced reflections: {rays.traversal}, {rays.triangles} triangles, "
            f"built in {rays.build_ms:.1f} ms"
        )
    split = getattr(built("prefiltered"), "sun_split", None)
    if split is not None and split.left:
        info.notes.append(f"environment.prefilter = sun: {split.describe()}")


def picture_of(prepared: Prepared, pixels: np.ndarray) -> np.ndarray:
    """The frame's output from the target's ``pixels``: a supersampled frame averaged
    down to the output size in linear light and encoded as the target would have (sRGB
    8-bit, or UNORM in the lecture's mode); an accumulated one (a float target,
    `vkenv.formats.target_format`) encoded too; float output as it is."""
    r = prepared.scene.render
    k = r.supersample
    if k == 1 and pixels.dtype == np.uint8:
        return pixels
    h, w = r.height, r.width
    mean = pixels.reshape(h, k, w, k, 4).mean(axis=(1, 3), dtype=np.float64)
    if prepared.float_output:
        return mean.astype(np.float32)
    if prepared.lecture:
        return np.round(np.clip(mean, 0, 1) * 255).astype(np.uint8)
    from .colour import to_srgb8

    return to_srgb8(mean)


def decode_surfaces(raw: np.ndarray, prepared: Prepared) -> dict[str, np.ndarray]:
    """The surfaces from the reader's buffer (shaders/glsl/gbuffer_read.comp: two vec4s a
    pixel), at the target's size (the picture's times render.supersample), row 0 at the
    top: ``alpha`` 1 where an object covers; ``normal`` (H, W, 3) its world-space normal
    facing the eye; ``depth`` the view-space depth, inf where none; ``object`` its
    number, -1 where none; ``model`` its material model's shader id
    (`vkenv.materials.MaterialModel.shader_id`), -1 where none; ``front`` 1 where the
    surface faces the eye; ``z`` the depth buffer's value (reversed: 1 near, 0 far)."""
    from .passes.resources import target_size

    w, h = target_size(prepared)
    px = raw.reshape(h, w, 8).astype(np.float32)
    inside = px[..., 5] > 0.5
    return {
        "alpha": inside.astype(np.float32),
        "normal": np.where(inside[..., None], px[..., :3], 0.0).astype(np.float32),
        "depth": np.where(inside, px[..., 4], np.inf).astype(np.float32),
        "object": (np.rint(px[..., 5]) - 1).astype(np.float32),
        "model": (np.rint(px[..., 6]) - 1).astype(np.float32),
        "front": px[..., 7],
        "z": px[..., 3],
    }
