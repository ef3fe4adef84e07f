"""The mirror's level of detail: how far the lecture's ``texture()`` (automatic level of
detail), a point-sampled mirror (``textureLod(env, r, 0)``) and a supersampled mirror
(``render.supersample``) are from a pixel-area average of the mirror reflection, the
picture a perfect anti-aliased mirror makes.

The reference renders the same scene at ``factor`` times the resolution with the
point-sampled mirror and averages each ``factor`` x ``factor`` block: every pixel becomes
the mean of the environment over the directions its area reflects (to the supersampling's
resolution). Pixels the object does not cover in all their sub-samples (the silhouette) are
left out: there the pixel mixes object and background, which no lookup is asked to do.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..materials import Material
from ..scene import Scene
from .measure import Reference, accuracy_scene, measure

# The mirrors a user can pick: a material, and the supersampling it is rendered with.
MIRRORS = {
    "mirror (texture, automatic lod)": (Material(model="mirror"), 1),
    "point-sampled (textureLod 0)": (Material(model="lod", lod=0.0), 1),
    "mirror, render.supersample = 4": (Material(model="mirror"), 4),
}


@dataclass(frozen=True)
class MirrorRow:
    """One mirror against the pixel-area average: relative RMSE, largest error, energy."""

    method: str
    rel_rmse: float
    max_error: float
    energy: float
    pixels: int


def _render(scene: Scene, material: Material, context: Any) -> np.ndarray:
    from ..renderer import Renderer

    objs = tuple(replace(o, material=material) for o in scene.objects)
    with Renderer(replace(scene, objects=objs), float_output=True, context=context) as r:
        return r.render()[..., :3].astype(np.float64)


def _coverage(scene: Scene, context: Any) -> np.ndarray:
    """Where the object covers a pixel: the direction material writes unit vectors."""
    img = _render(scene, Material(model="direction"), context)
    return np.linalg.norm(img, axis=-1) > 0.5


def mirror_study(
    scene: Scene, *, size: int = 128, factor: int = 8, context: Any = None
) -> list[MirrorRow]:
    """Each of `MIRRORS` against the pixel-area average of ``factor``² sub-samples."""
    base = accuracy_scene(scene, size)
    fine = replace(base, render=replace(base.render, width=size * factor, height=size * factor))
    point = _render(fine, Material(model="lod", lod=0.0), context)
    blocks = (size, factor, size, factor)
    average = point.reshape(*blocks[:2], size, factor, 3).mean(axis=(1, 3))
    covered = _coverage(fine, context).reshape(blocks).all(axis=(1, 3))
    ref = Reference(0.0, average, 0.0)
    rows = []
    for name, (material, k) in MIRRORS.items():
        sc = replace(base, render=replace(base.render, supersample=k))
        image = _render(sc, material, context)
        m = measure(image, ref, covered, hdr=True)
        rows.append(MirrorRow(name, m["rel_rmse"], m["max_error"], m["energy"], int(covered.sum())))
    return rows


def mirror_table(rows: list[MirrorRow], factor: int) -> str:
    best = min(rows, key=lambda r: r.rel_rmse)
    lines = [
        f"Against the pixel-area average ({factor}x{factor} sub-samples a pixel, "
        f"{rows[0].pixels} fully covered pixels):",
        "",
        "| mirror | rel. RMSE | max error | energy |",
        "|---|---|---|---|",
    ]
    for r in rows:
        mark = "**" if r is best else ""
        lines.append(
            f"| {mark}{r.method}{mark} | {r.rel_rmse:.4f} | {r.max_error:.4g} | {r.energy:.3f} |"
        )
    lines += [
        "",
        f"A user who wants a reference mirror should pick **{best.method}**: of these it "
        "is the closest to what an anti-aliased mirror shows. The lecture's `mirror` keeps "
        "`texture()`, whose automatic level of detail blurs by the pixel's footprint along "
        "its longer axis (isotropic filtering), too much where the reflection is stretched "
        "and too little where a small bright source falls between levels.",
    ]
    return "\n".join(lines) + "\n"
