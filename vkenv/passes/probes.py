"""The dynamic cube maps' pass: each object that can see another gets a cube map of the
scene rendered from its centre, `render.bounces` rounds, each round's objects reading the
maps of the round before (and the environment in the first). Which objects, the box the
maps are read in and their prefiltered levels are the planner's (`vkenv.probing`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .. import lights
from ..formats import (
    DEPTH_FORMAT,
    PREFILTERED_FORMAT,
    PROBE_FORMAT,
    cube_bytes,
    image_bytes,
)
from ..uniforms import CAPTURE_BYTES, FRAME_BYTES, capture_uniforms, face_blocks
from .base import Access, Item, Pass, uses

if TYPE_CHECKING:
    from ..records import Prepared


class ProbePass(Pass):
    """Every round of every dynamic map: one render pass drawing its six faces at once
    into a six-layer target (the other objects, each only into the faces it can be seen
    in, and the skybox), copied into the cube, then the cube's mip chain and, for a
    prefiltered material, its prefiltered levels."""

    name = "dynamic cube maps"

    def kept(self, prepared: Prepared) -> bool:
        return bool(prepared.plan.probes)

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        """The first round reads the environment's set (its maps, light list and capture
        block); every round draws into its face target, copies it into the maps and
        filters their chains; a round after the first samples the maps of the one before."""
        pbr = ("surface-maps",) if any(p.surface for p in prepared.objects) else ()
        return (
            *uses("sampled", "environment", "prefiltered", *pbr),
            *uses("storage-read", "light-list", "material-records"),
            *uses("uniform", "capture"),
            Access("probe-maps", "transfer-dst"),
            Access("probe-maps", "sampled"),
        )

    def items(self, prepared: Prepared) -> list[Item]:
        scene, plan = prepared.scene, prepared.plan
        probes = plan.probes
        if not probes:
            return [Item("dynamic cube maps", False, plan.why_probes)]
        n = scene.render.probe_size
        sets = plan.probe_sets
        twice = " x2" if sets > 1 else ""
        items = []
        for i, layout in zip(probes, plan.probe_layouts, strict=True):
            items.append(
                Item(
                    f"dynamic cube map {n}² {PROBE_FORMAT} of object {i} "
                    f"({scene.objects[i].shape})" + twice,
                    True,
                    plan.why_probes + (": two maps take turns" if sets > 1 else ""),
                    sets * cube_bytes(n, PROBE_FORMAT),
                )
            )
            if layout is not None:
                face = max(1, n >> layout.first)
                items.append(
                    Item(
                        f"its GGX-prefiltered levels {face}² {PREFILTERED_FORMAT}, "
                        f"{layout.stored} levels{twice}",
                        True,
                        f"a prefiltered material: remade from the map every round "
                        f"({scene.render.probe_samples} samples a texel, compute)",
                        sets * cube_bytes(face, PREFILTERED_FORMAT, layout.stored),
                    )
                )
        if any(layout is not None for layout in plan.probe_layouts):
            items.append(
                Item(
                    "empty light list",
                    True,
                    "a dynamic map's prefiltered levels hold the sun already",
                    lights.buffer_bytes(0),
                )
            )
        items.append(
            Item(
                f"probe face target {n}x{n}x6 ({PROBE_FORMAT}, depth)",
                True,
                "the six faces are drawn here in one pass, then copied into the cube",
                6 * (image_bytes(n, n, PROBE_FORMAT) + image_bytes(n, n, DEPTH_FORMAT)),
            )
        )
        items.append(
            Item(
                "probe face uniforms and capture blocks",
                True,
                "a camera for each face of each dynamic cube map (twice: reading the "
                "environment, and the world-space maps of the round before), the box it is "
                f"read as ({plan.probe_box_rule}), and the frame's block for reading the maps",
                len(probes) * (2 * 6 * FRAME_BYTES + CAPTURE_BYTES) + FRAME_BYTES,
            )
        )
        return items

    def build(self, frame: Any) -> None:
        from .probe_build import build_probes

        frame.res["probe-maps"] = build_probes(frame)
        self.write_captures(frame)
        self.write_faces(frame, None)

    def check(self, frame: Any) -> None:
        from ..errors import GpuError
        from .probe_build import face_drawing

        if face_drawing(frame.ctx.info) is None:
            raise GpuError(
                f"render.bounces: device {frame.ctx.info.name} can neither draw a multiview "
                "pass of six views nor route a draw to a layer (no "
                "VK_EXT_shader_viewport_index_layer), one of which dynamic cube maps need"
            )

    def update(self, frame: Any) -> None:
        self.write_captures(frame)

    def write_captures(self, frame: Any) -> None:
        """Each map's Capture block: the box it is read in, from its object's centre, and
        its prefiltered levels (the objects never move)."""
        maps, plan = frame.res["probe-maps"], frame.prepared.plan
        for slot, i in enumerate(plan.probes):
            centre = np.asarray(frame.prepared.objects[i].model)[:3, 3]
            box = plan.probe_box
            at = (*box, tuple(centre.tolist())) if box is not None else None
            pre = maps.prefiltered[0][slot] if maps.prefiltered else None
            maps.captures[i].write(capture_uniforms(at, pre.layout if pre else None))

    def write_faces(self, frame: Any, turn: np.ndarray | None) -> None:
        """Each face's camera: at the object's centre, 90°, along the face's axis; the
        environment turned by ``turn`` as the frame's is (a spinning turntable)."""
        maps, prepared = frame.res["probe-maps"], frame.prepared
        maps.turn = turn
        n = prepared.scene.render.probe_size
        for i in prepared.plan.probes:
            centre = np.asarray(prepared.objects[i].model)[:3, 3]
            for world in (False, True):
                blocks = face_blocks(prepared.scene, centre, n, turn, world)
                maps.uniforms[i, world].write(blocks)

    def per_frame(self, frame: Any, camera: Any, turn: np.ndarray | None) -> None:
        from ..uniforms import frame_uniforms

        maps = frame.res["probe-maps"]
        # the maps are by world direction: the frame's block for them has no turn
        maps.world_frame.write(frame_uniforms(frame.prepared.scene, camera, world_maps=True))
        last = maps.turn
        if (turn is None) != (last is None) or (
            turn is not None and not np.array_equal(turn, last)
        ):
            self.write_faces(frame, turn)

    def records(self, frame: Any) -> list[Any]:
        from .probe_build import probe_records

        return probe_records(frame)
