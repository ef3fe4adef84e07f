"""The scene as traced rays see it (`vkenv.trace`): the triangle and object records in
storage buffers, and what rays find their hits in — a BVH walked in the shader
(shaders/glsl/trace_bvh.glsl), or acceleration structures for ray queries
(trace_rq.glsl, `vkenv.gpu.accel`) — bound as set 1 of the graphics passes.

Which traversal: ``render.traversal``; ``auto`` takes ray queries where the device has
them (`traversal`), the one choice made with the device in hand, as the dynamic maps'
way of drawing six faces is (`vkenv.passes.probe_build.face_drawing`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..bvh import LEAF_TRIANGLES, NODE_VEC4
from ..trace import TRIANGLE_VEC4, trace_bytes, world_winding
from .base import Access, Item, Pass
from .trace_surfaces import READ_BINDINGS

if TYPE_CHECKING:
    from ..records import Prepared

# set 1 of a traced pipeline (and of the compute pass tracing from the surfaces), by
# traversal: binding, descriptor kind, stages
TRACE_BINDINGS = {
    "bvh": (
        (0, "storage-buffer", ("frag", "comp")),  # triangles
        (1, "storage-buffer", ("frag", "comp")),  # objects
        (2, "storage-buffer", ("frag", "comp")),  # BVH nodes
        (3, "storage-buffer", ("frag", "comp")),  # the leaves' triangle numbers
        (4, "storage-buffer", ("frag", "comp")),  # the parts: one an object that can be hit
        (5, "storage-buffer", ("frag", "comp")),  # the environment light's table
        (8, "storage-buffer", ("frag", "comp")),  # the maps: texture coordinates, texels
    ),
    "ray-query": (
        (0, "storage-buffer", ("frag", "comp")),
        (1, "storage-buffer", ("frag", "comp")),
        (2, "acceleration-structure", ("frag", "comp")),  # the TLAS
        (5, "storage-buffer", ("frag", "comp")),
        (8, "storage-buffer", ("frag", "comp")),
    ),
}
# set 1's binding of the maps' buffer (`vkenv.tracemaps.surface_maps`; trace.glsl)
MAPS_BINDING = 8
# set 1's binding of the environment light's table (shaders/glsl/env_sampling.glsl), and
# the bytes of the empty one bound where traced paths do not draw by the light
LIGHT_TABLE_BINDING = 5
NO_TABLE_BYTES = 16
# the fragment stage's suffix by traversal (tools/compile_shaders.py VARIANTS)


# Where `traversal` "auto" leaves a CPU device's ray queries for vkenv's BVH: from this
# many triangles rays can hit. Measured on lavapipe 25.0.7 with the surface-area BVH
# (vkenv/bvh.py; a mirror torus that sees itself, one bounce, 320x240, frames of both in
# one process, ray queries over the BVH): 0.77 at 4 k triangles, 0.88-0.90 at 9-16 k,
# 1.01 at 26 k, 1.16 at 40 k, 1.20 at 66 k; the BVH's build is longer (40 against 9 ms at
# 40 k, 1.1 s at 1 M), paid back within a few frames. (Halving the Morton order, the
# crossing was at 21-64 k: the default scene with its knot a mesh, 1.01-1.02 there, 1.51 at
# 80 k.) A GPU's ray queries (its hardware) are kept at any size.
CPU_RAY_QUERY_TRIANGLES = 32768


def traversal(asked: str, ray_query: bool, triangles: int = 0, cpu: bool = False) -> str:
    """The traversal for ``asked`` (render.traversal) on a device that has ray queries
    or not (``cpu``: a CPU device, lavapipe), for ``triangles`` rays can hit; refuses
    ray-query where the device has none."""
    from ..errors import GpuError

    if asked == "ray-query" and not ray_query:
        raise GpuError(
            "render.traversal = ray-query: the device has no VK_KHR_ray_query "
            "(Mesa 25's lavapipe has; bvh works on any device)"
        )
    if asked == "auto":
        big = cpu and triangles >= CPU_RAY_QUERY_TRIANGLES
        return "ray-query" if ray_query and not big else "bvh"
    return asked


@dataclass
class SceneRays:
    """What the traced pipelines bind at set 1, and how they were made."""

    traversal: str
    set_layout: Any
    descriptors: Any
    triangles: int
    build_ms: float  # the BVH's or the acceleration structures' build
    objects: Any = None  # the object records' buffer (new materials write new ones)
    maps: Any = None  # the maps' buffer (so do they: which textures rays read)


class TracePass(Pass):
    """Upload the traced scene and build what its rays find hits in."""

    name = "trace"
    stage = "build"

    def kept(self, prepared: Prepared) -> bool:
        return prepared.trace is not None

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        table = (Access("light-table", "storage-read"),) if prepared.plan.light_table else ()
        return (Access("scene-rays", "build"), *table)

    def items(self, prepared: Prepared) -> list[Item]:
        t, r = prepared.traced, prepared.scene.render
        if prepared.trace is None:
            why = t.why or "render.reflections = maps: no ray is traced"
            return [Item("traced reflections", False, why)]
        n = prepared.trace.triangle_count
        spheres = len(prepared.trace.spheres)
        kinds = ("bvh", "ray-query") if r.traversal == "auto" else (r.traversal,)
        need = max(trace_bytes(prepared.trace, t.hittable, k) for k in kinds)
        if not prepared.plan.light_table:
            need += NO_TABLE_BYTES  # the empty table bound in its place
        how = {
            "auto": "ray queries where the device has them (VK_KHR_ray_query) and, on a CPU "
            f"device, rays can hit fewer than {CPU_RAY_QUERY_TRIANGLES} triangles; else a "
            "BVH walked in the shader",
            "bvh": "a BVH walked in the shader (render.traversal = bvh)",
            "ray-query": "ray queries (render.traversal = ray-query)",
        }[r.traversal]
        return [
            Item(
                f"traced reflections: objects {', '.join(map(str, t.traced))}",
                True,
                f"{t.why}; {r.bounces} bounce(s), up to {r.trace_samples} ray(s) a pixel"
                + (f", {r.accumulate} passes averaged" if r.accumulate > 1 else "")
                + (
                    f", each drawn in {prepared.trace_chunks} chunks of "
                    f"{r.trace_samples // prepared.trace_chunks} paths (one submission each)"
                    if prepared.trace_chunks > 1
                    else ""
                ),
            ),
            Item(
                f"scene for rays: {n} triangles, {spheres} analytic sphere(s)",
                True,
                f"what the rays can hit: objects {', '.join(map(str, t.hittable))}; {how}",
                need,
            ),
        ]

    def build(self, frame: Any) -> None:
        import time

        from ..gpu.pipelines import DescriptorSet, DescriptorSetLayout

        prepared, ctx = frame.prepared, frame.ctx
        trace = prepared.trace
        cpu = ctx.info.type == "CPU"
        kind = traversal(
            prepared.scene.render.traversal, ctx.info.ray_query, trace.triangle_count, cpu
        )
        # the fragment stage reads what the compute pass traced (bound by that pass)
        bindings = TRACE_BINDINGS[kind] + (READ_BINDINGS if prepared.from_surfaces else ())
        layout = frame.own(DescriptorSetLayout(ctx, "trace-set", bindings))
        d = frame.own(DescriptorSet(ctx, "trace-descriptors", layout))

        def storage(binding: int, label: str, data: np.ndarray) -> Any:
            return bind_storage(frame, d, binding, label, data)

        tris = trace.triangles if len(trace.triangles) else np.zeros((1, TRIANGLE_VEC4, 4))
        storage(0, "trace-triangles", tris.astype(np.float32))
        records = storage(1, "trace-objects", np.frombuffer(trace.records(), np.float32))
        maps = storage(MAPS_BINDING, "trace-maps", trace.maps)
        t0 = time.perf_counter()
        if kind == "bvh":
            from ..bvh import scene_bvh

            bvh = scene_bvh(trace, prepared.traced.hittable, LEAF_TRIANGLES)
            storage(2, "trace-bvh-nodes", bvh.nodes.reshape(-1, NODE_VEC4, 4))
            storage(3, "trace-bvh-leaves", bvh.leaves)
            storage(4, "trace-parts", bvh.parts)
        else:
            from ..gpu.accel import SceneStructure

            structure = frame.own(SceneStructure(ctx, instances(prepared)))
            d.write_acceleration_structure(2, structure.tlas)
        build_ms = (time.perf_counter() - t0) * 1e3
        frame.res["scene-rays"] = SceneRays(
            kind, layout, d, trace.triangle_count, build_ms, records, maps
        )
        if prepared.plan.light_table:
            bind_light_table(d, frame.res["light-table"])
        else:  # a table of no texels, which a shader with light sampling off never reads
            storage(
                LIGHT_TABLE_BINDING,
                "trace-no-light-table",
                np.zeros(NO_TABLE_BYTES // 4, np.uint32),
            )

    def update(self, frame: Any) -> None:
        """New materials: the object records hold Kr and roughness, so they are written
        again (the geometry is the same: `Renderer.set_materials` keeps the shapes)."""
        rays = frame.res["scene-rays"]
        trace = frame.prepared.trace
        records = np.frombuffer(trace.records(), np.float32)
        buf = bind_storage(frame, rays.descriptors, 1, "trace-objects", records)
        maps = bind_storage(frame, rays.descriptors, MAPS_BINDING, "trace-maps", trace.maps)
        frame.ctx.wait_idle()  # no recorded frame reads the old records any more
        frame.drop(rays.objects)
        frame.drop(rays.maps)
        rays.objects, rays.maps = buf, maps
        if frame.prepared.plan.light_table:  # rough lobes now: the table joined the frame
            bind_light_table(rays.descriptors, frame.res["light-table"])


def bind_storage(frame: Any, d: Any, binding: int, label: str, data: np.ndarray) -> Any:
    """``data`` uploaded to a storage buffer the frame owns (at least 16 bytes: none is
    empty) and bound at ``binding`` of set ``d``."""
    from ..gpu.commands import upload_buffer

    raw = np.ascontiguousarray(data).tobytes().ljust(16, b"\0")
    buf = frame.own(upload_buffer(frame.ctx, label, raw, ("storage",)))
    d.write_uniform(binding, buf, len(raw), "storage-buffer")
    return buf


def bind_light_table(d: Any, table: Any) -> None:
    """Bind the environment light's table at `LIGHT_TABLE_BINDING` of set 1."""
    d.write_uniform(LIGHT_TABLE_BINDING, table, table.size, "storage-buffer")


class LightTablePass(Pass):
    """The table traced paths draw directions by the environment's light from
    (`vkenv.envlight`), made on the host from a level of the environment's cube as the
    device holds it, written to a storage buffer set 1 binds."""

    name = "light table"
    stage = "build"

    def kept(self, prepared: Prepared) -> bool:
        return bool(prepared.plan.light_table)

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (Access("environment", "host-read"), Access("light-table", "host-write"))

    def items(self, prepared: Prepared) -> list[Item]:
        from ..envlight import table_bytes

        face = prepared.plan.light_table
        if not face:
            r = prepared.scene.render
            why = (
                "render.light_sampling = lobe: rough lobes draw by themselves alone"
                if prepared.trace is not None and r.light_sampling != "mis"
                else "no traced path meets a rough surface"
            )
            return [Item("environment light table", False, why)]
        why = (
            f"rough traced lobes also draw directions by the environment's light, from "
            f"a table of its {face}² level (6 x {face}² texels; render.light_sampling = mis)"
        )
        return [Item("environment light table (storage buffer)", True, why, table_bytes(face))]

    def build(self, frame: Any) -> None:
        self._write(frame)

    def update(self, frame: Any) -> None:
        self._write(frame)

    def _write(self, frame: Any) -> None:
        from ..envlight import table_level, table_of_level

        buf = frame.res["light-table"]
        if frame.light_table_in is buf:
            return  # new materials, the same environment: the table is written
        # the plan keeps the level in the cube's chain (new materials that would need a
        # longer chain are refused: `vkenv.prepare.check_same_frame`)
        cube = frame.res["environment"]
        words = table_of_level(cube.read_level(table_level(cube.image.width)), cube.format)
        if buf.size < 4 * len(words):
            raise ValueError(
                f"a light table of {4 * len(words)} bytes; the plan counted {buf.size}"
            )
        buf.write(words.tobytes())
        frame.light_table_in = buf


def instances(prepared: Prepared) -> list[Any]:
    """The hittable objects as the acceleration structures take them (`vkenv.gpu.accel.
    Instance`): a sphere ray-cast shares the unit sphere's bottom level, a mesh its own."""
    from ..gpu.accel import Instance

    trace, out = prepared.trace, []
    for i in prepared.traced.hittable:
        p = prepared.objects[i]
        mask = int(trace.objects[i, 1].view(np.uint32)[3]) & 0xFF  # vkenv.trace.ray_masks
        if i in trace.spheres:
            out.append(Instance(i, p.model, mask, "sphere", None))
            continue
        mesh = prepared.meshes[p.mesh_key]
        if p.mirrored:  # its own bottom level, wound as the triangles rays hit are
            wound = WoundMesh(mesh.name, mesh.positions, world_winding(mesh.indices, p.model))
            out.append(Instance(i, p.model, mask, (p.mesh_key, "mirrored"), wound))
        else:
            out.append(Instance(i, p.model, mask, p.mesh_key, mesh))
    return out


@dataclass(frozen=True, eq=False)
class WoundMesh:
    """A mesh's positions with its corners in another order (`vkenv.trace.world_winding`),
    as a bottom-level structure reads it."""

    name: str
    positions: np.ndarray
    indices: np.ndarray
