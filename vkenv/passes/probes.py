"""The dynamic cube maps: each object that can see another gets a cube map of the scene
rendered from its centre, `render.bounces` rounds, each round's objects reading the maps
of the round before (and the environment in the first). Its decisions (which objects,
the box the maps are read in, their prefiltered levels) and its pass."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import lights
from ..formats import (
    DEPTH_FORMAT,
    PREFILTERED_FORMAT,
    PROBE_FORMAT,
    cube_bytes,
    image_bytes,
    mip_levels,
)
from ..ggx import PrefilterLayout, prefilter_layout
from ..uniforms import CAPTURE_BYTES, FRAME_BYTES, capture_uniforms, face_blocks
from .base import Item, Pass

if TYPE_CHECKING:
    from ..prepare import Prepared
    from ..scene import Scene


def probed_objects(scene: Scene) -> tuple[tuple[int, ...], str]:
    """The objects that get a dynamic cube map, and why (or why none)."""
    objs = scene.objects
    if scene.render.reflections == "traced":
        return (), "render.reflections = traced: rays instead of dynamic maps"
    if scene.render.bounces == 0:
        return (), "render.bounces = 0: every object reads the environment (the lecture's)"
    if len(objs) < 2:
        return (), "no object can see another (one object)"
    if scene.render.color == "lecture":
        return (), "render.color = lecture: its UNORM mode reads the environment only"
    picked = tuple(i for i, o in enumerate(objs) if o.material.spec.gathers)
    if not picked:
        return (), "no object's material reads a cube map"
    return picked, f"{len(objs)} objects see each other; {scene.render.bounces} round(s)"


def probe_box_kind(scene: Scene) -> str | None:
    """The box the dynamic cube maps are read in: "given" (render.probe_box_min/max),
    "bounds" (the box holding every object), "environment" (auto, where the environment
    has one), or None: read as distant."""
    r = scene.render
    if r.probe_box_min is not None:
        return "given"
    if r.probe_box == "bounds":
        return "bounds"
    if r.probe_box == "auto" and scene.environment.box is not None:
        return "environment"
    return None


def probe_box_rule(scene: Scene) -> str:
    """How the dynamic cube maps are read, in words (the plan's item)."""
    kind, r = probe_box_kind(scene), scene.render
    if kind == "given":
        return f"box projected in the given box {list(r.probe_box_min)} .. {list(r.probe_box_max)}"
    if kind == "bounds":
        return "box projected in the box holding every object"
    if kind == "environment":
        return "box projected in the environment's box"
    return "read as distant"


def probe_sets(rounds: int) -> int:
    """Cube maps a probe needs: one, or two taking turns (each round reads the last)."""
    return 1 if rounds <= 1 else 2


def probe_prefilter(scene: Scene, i: int) -> PrefilterLayout | None:
    """The prefiltered levels object ``i``'s dynamic map needs: the levels its material
    reads of a cube of probe_size (None: its material reads the map itself)."""
    o = scene.objects[i]
    if not o.material.spec.prefiltered:
        return None
    return prefilter_layout(o.read_roughness(), chain=mip_levels(scene.render.probe_size))


def world_corners(positions: np.ndarray, model: np.ndarray) -> np.ndarray:
    """(8, 3) float64: the corners of the mesh ``positions``' bounding box placed by
    ``model`` (the world-space box they span holds the placed mesh)."""
    lo, hi = positions.min(axis=0).astype(np.float64), positions.max(axis=0).astype(np.float64)
    corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
    m = np.asarray(model, np.float64)
    return corners @ m[:3, :3].T + m[:3, 3]


def probe_box(scene: Scene, objects: Sequence[Any], meshes: Mapping) -> tuple | None:
    """(lowest, highest corner) of the box the dynamic cube maps are read as
    (`probe_box_kind` says which), or None (distant)."""
    kind = probe_box_kind(scene)
    if kind is None:
        return None
    if kind == "given":
        return tuple(scene.render.probe_box_min), tuple(scene.render.probe_box_max)
    if kind == "environment":
        lo, hi, _ = scene.environment.box
        return tuple(lo), tuple(hi)
    pts = np.concatenate([world_corners(meshes[o.mesh_key].positions, o.model) for o in objects])
    return tuple(pts.min(axis=0).tolist()), tuple(pts.max(axis=0).tolist())


def bounding_sphere(corners: np.ndarray) -> tuple[np.ndarray, float]:
    """A sphere (centre, radius) around a placed mesh's box ``corners``
    (`world_corners`): it holds the mesh."""
    centre = corners.mean(axis=0)
    return centre, float(np.linalg.norm(corners - centre, axis=1).max())


def faces_seen(centre: np.ndarray, radius: float) -> tuple[int, ...]:
    """The cube faces whose 90° pyramid (from the origin, the probe's centre) a sphere
    may reach: each face's four side planes, the sphere kept unless wholly outside one
    (conservative, as frustum culling is). A sphere holding the centre reaches all six."""
    c = np.asarray(centre, np.float64)
    if np.linalg.norm(c) <= radius:
        return tuple(range(6))
    seen = []
    for f in range(6):
        axis, sign = divmod(f, 2)
        a = np.zeros(3)
        a[axis] = -1.0 if sign else 1.0
        others = [k for k in range(3) if k != axis]
        # the side planes d·a = ±d·e, normals (a ∓ e)/√2 pointing into the pyramid
        inside = all(
            (c @ a + s * c[k]) / np.sqrt(2.0) >= -radius for k in others for s in (1.0, -1.0)
        )
        if inside:
            seen.append(f)
    return tuple(seen)


class ProbePass(Pass):
    """Every round of every dynamic map: one render pass drawing its six faces at once
    into a six-layer target (the other objects, each only into the faces it can be seen
    in, and the skybox), copied into the cube, then the cube's mip chain and, for a
    prefiltered material, its prefiltered levels."""

    name = "dynamic cube maps"

    def kept(self, prepared: Prepared) -> bool:
        return bool(prepared.plan.probes)

    def reads(self, prepared: Prepared) -> tuple[str, ...]:
        pbr = ("surface-maps",) if any(p.surface for p in prepared.objects) else ()
        return ("environment", "prefiltered", "light-list", *pbr)

    def writes(self, prepared: Prepared) -> tuple[str, ...]:
        return ("probe-maps",)

    def items(self, prepared: Prepared) -> list[Item]:
        scene, plan = prepared.scene, prepared.plan
        probes = plan.probes
        if not probes:
            return [Item("dynamic cube maps", False, plan.why_probes)]
        n, rounds = scene.render.probe_size, scene.render.bounces
        sets = probe_sets(rounds)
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
                f"read as ({probe_box_rule(scene)}), and the frame's block for reading the maps",
                len(probes) * (2 * 6 * FRAME_BYTES + CAPTURE_BYTES) + FRAME_BYTES,
            )
        )
        return items

    def build(self, frame: Any) -> None:
        from .probe_build import build_probes

        frame.res["probes"] = build_probes(frame)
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
        maps, plan = frame.res["probes"], frame.prepared.plan
        for slot, i in enumerate(plan.probes):
            centre = np.asarray(frame.prepared.objects[i].model)[:3, 3]
            box = plan.probe_box
            at = (*box, tuple(centre.tolist())) if box is not None else None
            pre = maps.prefiltered[0][slot] if maps.prefiltered else None
            maps.captures[i].write(capture_uniforms(at, pre.layout if pre else None))

    def write_faces(self, frame: Any, turn: np.ndarray | None) -> None:
        """Each face's camera: at the object's centre, 90°, along the face's axis; the
        environment turned by ``turn`` as the frame's is (a spinning turntable)."""
        maps, prepared = frame.res["probes"], frame.prepared
        maps.turn = turn
        n = prepared.scene.render.probe_size
        for i in prepared.plan.probes:
            centre = np.asarray(prepared.objects[i].model)[:3, 3]
            for world in (False, True):
                blocks = face_blocks(prepared.scene, centre, n, turn, world)
                maps.uniforms[i, world].write(blocks)

    def per_frame(self, frame: Any, camera: Any, turn: np.ndarray | None) -> None:
        from ..uniforms import frame_uniforms

        maps = frame.res["probes"]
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
