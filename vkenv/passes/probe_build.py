"""The dynamic maps' device side: their cubes, face target, blocks and records (the
renderer's layer: imported by `ProbePass` only when a frame is built)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import lights
from ..formats import PROBE_FORMAT
from ..gpu.frame import FullScreenDraw, MeshDraw, ProbeUpdateRecord, RenderPassRecord
from ..gpu.prefilter import PrefilteredCube
from ..gpu.probe import ProbeCube
from ..gpu.resources import Buffer
from ..gpu.target import RenderTarget
from ..transforms import bounding_sphere, faces_seen, world_corners
from ..uniforms import CAPTURE_BYTES, FRAME_BYTES
from ..variants import Variant
from .surfaces import surface_inputs


@dataclass
class ProbeMaps:
    """What the dynamic maps hold on the device: ``cubes[set][slot]`` (two sets take
    turns when rounds read the round before), their prefiltered levels (same shape, None
    where the material reads the map itself; empty when none has them), the six-layer
    face target, each probe's face blocks (reading the environment, and reading the
    world-space maps), its capture block, and the frame's block for reading the maps."""

    target: Any
    cubes: list[list[Any]]
    prefiltered: list[list[Any]]
    no_lights: Any
    uniforms: dict[tuple[int, bool], Any]
    captures: dict[int, Any]
    world_frame: Any
    turn: np.ndarray | None = field(default=None)

    @property
    def images(self) -> list[Any]:
        """Every map's cube image (what the plan describes: `vkenv.passes.resources`)."""
        return [cube.image for maps in self.cubes for cube in maps]


# How the six faces of a map are drawn in one render pass, in order of preference, each
# where the device can: into six layers, each draw instanced once a face it can be seen in
# (VK_EXT_shader_viewport_index_layer), or as the six views of a multiview pass (every
# draw into every view). Layered first: lavapipe 22.3.6 clears every view of a multiview
# pass but draws only the lowest one (tests/test_probes.py records it; docs/conventions.md).
FACE_DRAWING = ("layered", "multiview")


def face_drawing(info: Any) -> str | None:
    """The first of `FACE_DRAWING` the device ``info`` (`vkenv.gpu.devices.DeviceInfo`)
    can do, or None."""
    can = {"multiview": info.multiview >= 6, "layered": info.layer_output}
    return next((way for way in FACE_DRAWING if can[way]), None)


def _prefiltered_maps(frame: Any, cubes: list[list[Any]]) -> tuple[list[list[Any]], Any]:
    """Each map's prefiltered levels where its material reads them, and the empty light
    list the sets reading them bind."""
    ctx, prepared = frame.ctx, frame.prepared
    plan, scene = prepared.plan, prepared.scene
    # a prefiltered material's map gets its prefiltered levels, remade from it every
    # round by the records of a recorded PrefilteredCube; the light list of what reads
    # them is empty (the map holds the sun already)
    pre: list[list[Any]] = []
    no_lights = None
    if any(plan.probe_layouts):
        samples, seamless = scene.render.probe_samples, scene.environment.seamless
        pre = [
            [
                None
                if layout is None
                else frame.own(
                    PrefilteredCube(
                        ctx,
                        cube,
                        samples=samples,
                        layout=layout,
                        label=f"{cube.label}-prefiltered",
                        seamless=seamless,
                        recorded=True,
                    )
                )
                for cube, layout in zip(maps, plan.probe_layouts, strict=True)
            ]
            for maps in cubes
        ]
        empty = lights.buffer_bytes(0)
        no_lights = frame.own(Buffer(ctx, "no-lights", empty, ("storage",), host=True))
        no_lights.write(lights.pack(np.zeros((0, 8), np.float32)))
    return pre, no_lights


def build_probes(frame: Any) -> ProbeMaps:
    ctx, prepared = frame.ctx, frame.prepared
    plan, scene = prepared.plan, prepared.scene
    n = scene.render.probe_size
    multiview = face_drawing(ctx.info) == "multiview"
    target = frame.own(
        RenderTarget(ctx, n, n, PROBE_FORMAT, 1, depth=True, layers=6, multiview=multiview)
    )
    cubes = [
        [frame.own(ProbeCube(ctx, n, f"probe{i}-{s}")) for i in plan.probes]
        for s in range(plan.probe_sets)
    ]
    pre, no_lights = _prefiltered_maps(frame, cubes)
    uniforms = {
        (i, world): frame.own(
            Buffer(
                ctx,
                f"probe{i}-faces{'-world' if world else ''}",
                6 * FRAME_BYTES,
                ("uniform",),
                host=True,
            )
        )
        for i in plan.probes
        for world in (False, True)
    }
    world_frame = frame.own(
        Buffer(ctx, "frame-uniforms-world", FRAME_BYTES, ("uniform",), host=True)
    )
    captures = {
        i: frame.own(Buffer(ctx, f"probe{i}-capture", CAPTURE_BYTES, ("uniform",), host=True))
        for i in plan.probes
    }
    return ProbeMaps(target, cubes, pre, no_lights, uniforms, captures, world_frame)


def probe_set(frame: Any, uniforms: Any, k: int, slot: int) -> Any:
    """The set that reads probe ``slot``'s map of round ``k`` (and its prefiltered
    levels, if it has them) through ``uniforms``."""
    maps = frame.res["probe-maps"]
    s = k % len(maps.cubes)
    pre = maps.prefiltered[s][slot] if maps.prefiltered else None
    i = frame.prepared.plan.probes[slot]
    lights = maps.no_lights if pre is not None else None
    return frame.descriptor_set(uniforms, maps.cubes[s][slot], maps.captures[i], pre, lights)


def probe_records(frame: Any) -> list[Any]:
    """Every round of every probe: one pass drawing its six faces at once (all other
    objects, each reading its own map of the round before, or the environment in the
    first round, and the skybox), copied into the cube, then the map's mip chain."""
    prepared, maps = frame.prepared, frame.res["probe-maps"]
    target, probes = maps.target, prepared.plan.probes
    # the environment behind the other objects in every face, whether or not the picture
    # shows it behind them (environment.background): it is what the reflections show
    sky = frame.pipeline(Variant("skybox"), prepared.face_skybox_constants, False, target)
    # each object's pipeline for the face target: its model, untone-mapped
    pipes = [
        frame.pipeline(p.variant, p.face_constants, p.closed, target, clockwise=p.mirrored)
        for p in prepared.objects
    ]
    # each object is drawn only into the faces it can be seen in from each probe
    corners = [
        world_corners(prepared.meshes[p.mesh_key].positions, p.model) for p in prepared.objects
    ]
    spheres = [bounding_sphere(c) for c in corners]
    centres = [np.asarray(p.model)[:3, 3] for p in prepared.objects]
    meshes = [frame.mesh(p.mesh_key) for p in prepared.objects]
    env_set = frame.environment_set
    passes: list[Any] = []
    for k in range(prepared.plan.rounds):
        s = k % len(maps.cubes)
        for slot, i in enumerate(probes):
            ubo, ubo_world = maps.uniforms[i, False], maps.uniforms[i, True]
            draws: list[Any] = []
            for j, p in enumerate(prepared.objects):
                faces = faces_seen(spheres[j][0] - centres[i], spheres[j][1])
                if j == i or not faces:
                    continue
                vb, ib, count = meshes[j]
                if k and j in probes:  # its map of the round before
                    own = probe_set(frame, ubo_world, k - 1, probes.index(j))
                else:
                    own = env_set(ubo)
                extra = surface_inputs(frame, j)
                draws.append(MeshDraw(pipes[j], vb, ib, count, p.push, own, faces, **extra))
            draws.append(FullScreenDraw(sky))
            base = env_set(ubo)
            passes.append(
                RenderPassRecord(target, (0.0, 0.0, 0.0, 1.0), frame.layout, base, tuple(draws))
            )
            passes.append(ProbeUpdateRecord(maps.cubes[s][slot], target))
            if maps.prefiltered and maps.prefiltered[s][slot] is not None:
                passes += maps.prefiltered[s][slot].records
    return passes
