"""The dynamic cube maps' policy, on the host: which objects get a map of the scene seen
from their centre, the box the maps are read in, the prefiltered levels each needs, and
the geometry the probes pass culls its draws by (a placed mesh's box and bounding sphere,
the cube faces a sphere can reach). The planner and the techniques read it; the pass
(`vkenv.passes.probes`) builds what it decides."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .formats import mip_levels
from .ggx import PrefilterLayout, prefilter_layout
from .scene import Scene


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
