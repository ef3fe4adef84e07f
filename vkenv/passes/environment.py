"""The passes run once when a renderer is made: the environment's cube map and its mip
chain, the GGX-prefiltered map (with the bright sources split off it), and the light list
those sources are written to."""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import lights
from ..formats import PREFILTERED_FORMAT, cube_bytes, image_bytes, mip_levels
from ..ggx import SOURCE_SR, SPLIT_SOURCES, SunSplit, split_sun
from .base import Access, Item, Pass

if TYPE_CHECKING:
    from ..records import Prepared


class EnvironmentPass(Pass):
    """Upload the environment (six faces, or an equirect image converted on the GPU) and
    filter its mip chain, dropping the top levels the screen cannot show."""

    name = "environment"
    stage = "build"

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        """The cube the graph makes: uploaded into (or, from an equirect, written by a
        compute pass) and its mip chain blitted level from level."""
        written = ("storage-write",) if prepared.environment.equirect else ()
        return tuple(Access("environment", u) for u in ("transfer-dst", "transfer-src", *written))

    def items(self, prepared: Prepared) -> list[Item]:
        plan, env = prepared.plan, prepared.environment
        size, levels, base = plan.cube_size, plan.cube_levels, plan.base_level
        fmt_name = env.format
        items = list(plan.size_items)
        items.append(
            Item(
                f"cube {size}² {fmt_name}, {levels} of {mip_levels(size)} levels",
                True,
                plan.why_levels,
                cube_bytes(size, fmt_name, levels),
            )
        )
        upload = "equirect image" if env.equirect else f"{env.size}² faces"
        if env.equirect:
            h, w = env.data.image.shape[:2]
            items.append(
                Item(
                    "equirect image (upload)",
                    True,
                    "converted to faces on the GPU",
                    image_bytes(w, h, env.input_format),
                    transient=True,
                )
            )
        items.append(
            Item(
                f"staging buffer ({upload})",
                True,
                "host data copied to the device",
                env.data.image.nbytes if env.equirect else env.data.faces.nbytes,
                transient=True,
            )
        )
        if base:
            items.append(
                Item(
                    f"full {env.size}² chain before levels 0..{base - 1} are dropped",
                    True,
                    "the mip chain is made from the source's own level 0",
                    cube_bytes(env.size, fmt_name, levels + base),
                    transient=True,
                )
            )
        items.append(
            Item(
                "equirect conversion (compute)",
                env.equirect,
                "the source is an equirect image" if env.equirect else "the source is six faces",
            )
        )
        return items

    def build(self, frame: Any) -> None:
        from ..gpu.cube import CubeMap

        plan = frame.prepared.plan
        frame.res["environment"] = frame.own(
            CubeMap(
                frame.ctx,
                frame.prepared.environment,
                seamless=frame.prepared.scene.environment.seamless,
                levels=plan.cube_levels,
                base_level=plan.base_level,
                into=frame.res["environment"],  # the graph's, from the plan's description
            )
        )


class PrefilterPass(Pass):
    """The GGX-prefiltered map of the environment (compute), only the levels the
    materials read; with environment.prefilter = sun the compact bright sources are
    split off first (into the light list). New materials remake it where they need
    levels, samples or a split it was not made with."""

    name = "prefilter"
    stage = "build"

    def kept(self, prepared: Prepared) -> bool:
        return prepared.plan.prefiltered

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (Access("environment", "sampled"), Access("prefiltered", "storage-write"))

    def items(self, prepared: Prepared) -> list[Item]:
        plan, scene = prepared.plan, prepared.scene
        layout, prefiltered = plan.prefilter, plan.prefiltered
        readers = [o for o in scene.objects if o.material.spec.prefiltered]
        why = (
            "a prefiltered material reads it"
            if readers
            else ("everything on" if prepared.everything else "no material reads it")
        )
        if prefiltered and layout.stored < layout.levels:
            why += (
                f"; the materials read levels {layout.first}..{layout.last} of "
                f"{layout.levels}, the rest are never made"
            )
        face = max(1, plan.cube_size >> layout.first)
        return [
            Item(
                f"GGX-prefiltered cube {face}² {PREFILTERED_FORMAT}, {layout.stored} levels "
                "(compute)",
                prefiltered,
                why,
                cube_bytes(face, PREFILTERED_FORMAT, layout.stored) if prefiltered else 0,
            )
        ]

    def build(self, frame: Any) -> None:
        into = frame.res.get("prefiltered")  # the graph's, from the plan's description
        frame.res["prefiltered"] = None
        if frame.prepared.plan.prefiltered:
            self._make(frame, frame.prepared.plan.prefilter, into)

    def update(self, frame: Any) -> None:
        """Remake the map for new prefilter settings or levels no one made yet (keeping
        the levels it had, or all of them where a material reads one never made); make
        it where a material now reads one."""
        plan, env = frame.prepared.plan, frame.prepared.scene.environment
        pre = frame.res.get("prefiltered")
        need = plan.prefilter if plan.prefiltered else (pre.layout if pre else None)
        if pre is not None and (
            pre.samples != env.prefilter_samples
            or pre.split_sun != (env.prefilter == "sun")
            or not pre.layout.holds(need)
        ):
            need = pre.layout if pre.layout.holds(need) else need.full()
            frame.drop(pre)
            frame.res["prefiltered"] = pre = None
        if pre is None and need is not None:
            self._make(frame, need)

    def _make(self, frame: Any, layout: Any, into: Any = None) -> None:
        """The map of ``layout`` levels, in ``into`` (the graph's image) where given."""
        from ..gpu.prefilter import PrefilteredCube

        env = frame.prepared.scene.environment
        pre = frame.own(
            PrefilteredCube(
                frame.ctx,
                frame.res["environment"],
                samples=env.prefilter_samples,
                layout=layout,
                split_sun=env.prefilter == "sun",
                seamless=env.seamless,
                into=into,
            )
        )
        frame.res["prefiltered"] = pre
        frame.info.prefilter_ms = pre.build_ms


class LightListPass(Pass):
    """The bright sources split off the prefiltered map, written to a storage buffer the
    prefiltered model sums per pixel (the header alone where there are none)."""

    name = "light list"
    stage = "build"

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        # the bright sources the prefilter split off, read on the host
        return (Access("prefiltered", "host-read"), Access("light-list", "host-write"))

    def items(self, prepared: Prepared) -> list[Item]:
        rows = prepared.plan.light_rows
        if not rows:
            why = "the header only: no bright source is split off"
        else:
            why = (
                "bright texels evaluated per pixel (environment.prefilter = sun): the compact "
                f"sources (at most {SPLIT_SOURCES}, each within {SOURCE_SR} sr), up to {rows} "
                "texels; larger bright areas stay in the prefiltered map"
            )
            counted = split_of(prepared)
            if counted is not None:
                about = "about " if prepared.environment.equirect else ""
                why += f"; here {about}{counted.describe()}"
        return [Item("light list (storage buffer)", True, why, lights.buffer_bytes(rows))]

    def build(self, frame: Any) -> None:
        self._write(frame)

    def update(self, frame: Any) -> None:
        self._write(frame)

    def _write(self, frame: Any) -> None:
        """Write the rows of the prefiltered map's sources into the buffer the graph made
        for the plan's rows (`vkenv.passes.resources`: host-written, grown by the graph
        where new materials plan more); packing clusters the texels, so only for a new
        map."""
        pre, buf = frame.res.get("prefiltered"), frame.res["light-list"]
        if frame.lights_from is not None and all(
            a is b for a, b in zip(frame.lights_from, (pre, buf), strict=True)
        ):
            return  # this map's sources are in this buffer
        rows = pre.sun_rows if pre is not None else np.zeros((0, 8), np.float32)
        if buf.size < lights.buffer_bytes(len(rows)):
            raise ValueError(
                f"{len(rows)} bright sources; the plan counted {frame.prepared.plan.light_rows}"
            )
        buf.write(lights.pack(rows))
        frame.lights_from = (pre, buf)


def split_of(prepared: Prepared) -> SunSplit | None:
    """What `vkenv.ggx.split_sun` makes of the environment, up to 512² faces (the split of
    a 1024² cube takes seconds, which the plan would add to every renderer's start): of
    its faces where they are on the host at the cube's size; of an equirect's conversion
    on the CPU (the GPU's differs in the last bits, so texels at the threshold may
    differ); else None."""
    from ..envdata import CubeFaces, Equirect, equirect_faces

    env, size = prepared.environment, prepared.plan.cube_size
    data = env.data
    if size > 512:
        return None
    for held, held_size, held_format, split in _SPLITS:  # set_materials plans again
        if held() is data and (held_size, held_format) == (size, env.format):
            return split
    if isinstance(data, Equirect):
        data = equirect_faces(data, size)
    if not isinstance(data, CubeFaces) or data.size != size:
        return None
    faces = np.asarray(data.faces, np.float32)
    if env.format == "rgba16f":  # the split is of what the GPU reads back
        faces = faces.astype(np.float16).astype(np.float32)
    split = split_sun(faces)[1]
    _SPLITS[:] = [(weakref.ref(env.data), size, env.format, split), *_SPLITS[:3]]
    return split


# The last few environments' splits (by the identity of their host data, held weakly), so
# that a plan made again for new materials does not split the same faces again.
_SPLITS: list[tuple[Any, int, str, SunSplit]] = []
