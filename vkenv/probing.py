"""The dynamic cube maps' policy, on the host: which objects get a map of the scene seen
from their centre, the box the maps are read in and the prefiltered levels each needs.
The planner and the techniques read it (into the `Plan`); the pass (`vkenv.passes.probes`)
builds what it decided."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .formats import mip_levels
from .ggx import PrefilterLayout, prefilter_layout
from .scene import Scene
from .transforms import world_corners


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


def probe_prefilter(scene: Scene, i: int) -> PrefilterLayout | None:
    """The prefiltered levels object ``i``'s dynamic map needs: the levels its material
    reads of a cube of probe_size (None: its material reads the map itself)."""
    o = scene.objects[i]
    if not o.material.spec.prefiltered:
        return None
    return prefilter_layout(o.read_roughness(), chain=mip_levels(scene.render.probe_size))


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
