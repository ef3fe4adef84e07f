"""Traced reflections, the host side: which objects trace their reflected rays through the
scene (`render.reflections = "traced"`), what those rays can hit, and the scene as the
shaders read it (shaders/glsl/trace.glsl): every hittable triangle in world space with its
vertex normals, and each object's material and transforms.

An object traces where a cube map is wrong for it: where it can see another object, or
itself. A lone object that is convex and seen from outside cannot (a sphere, a cube): it
reads the environment as today, and a scene of such objects builds no ray structure at
all. What can be hit:
every other object of a traced one, and a traced object itself where it is not convex.
What a model's record says it can (`MaterialModel.traceable`, ``hittable``): the diagnostics
neither trace nor are hit.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .bvh import LEAF_TRIANGLES, NODE_VEC4, node_count
from .geometry import Mesh
from .scene import Scene
from .tracemaps import ENERGY_SIZE, NO_MAP, energy_table, surface_maps
from .transforms import world_winding

# A mesh is convex when no neighbouring corner lies in front of a face's plane by more than
# this share of the mesh's size (flat tessellations wobble by rounding); vertices closer
# than WELD of it are one.
CONVEXITY_SLACK = 1e-5
WELD = 1e-6

# The shaders' records (std430 vec4s): a triangle is 6 (three corners, w of the first
# the object's number; three vertex normals), an object 17 (Kr and the GGX alpha; flags;
# world_from_object rows; object_from_world rows; the glTF BRDF's base colour and
# metallic, its multiple scattering, energy table and roughness, and where its texture
# coordinates, tangents and textures lie in the maps' buffer, with the normal map's
# scale; its clear coat's strength and roughness, where its textures lie, its normal
# map's scale); a BVH node's is `vkenv.bvh`'s. After
# the objects' records the buffer holds the energy table where a model's BRDF reads it
# (`vkenv.tracemaps.energy_table`).
TRIANGLE_VEC4 = 6
OBJECT_VEC4 = 17
# What lavapipe 25.0's acceleration structures take (measured: VkAccelerationStructureBuildSizes
# of the shipped meshes): per triangle of a bottom level, per instance of the top level
# (with a bottom level's own header).
ACCEL_BYTES_PER_TRIANGLE = 122
ACCEL_BYTES_PER_INSTANCE = 256
# flags of an object record (x of its second vec4)
FLAG_SPHERE = 1  # ray-cast as the unit sphere in object space (render.spheres = analytic)
FLAG_CONVEX = 2  # cannot be hit by its own rays
FLAG_TRACED = 4  # its pixels are traced (shaders/glsl/trace_surfaces.comp traces them)
FLAG_PATHS = 8  # ... by render.trace_samples paths a pixel (`trace_samples`), else one
# the BRDF a hit on it is shaded with (`MaterialModel.brdf`), bits 4-7 of the flags
BRDF_CODES = {"conductor": 0, "metal-rough": 1}
BRDF_SHIFT = 4


# Convexity by mesh, kept while the mesh lives: new materials prepare the scene again with
# the same meshes (`Renderer.set_materials`), and a big mesh's test takes a second.
_CONVEX: weakref.WeakKeyDictionary[Mesh, bool] = weakref.WeakKeyDictionary()
_CLOSED: weakref.WeakKeyDictionary[Mesh, bool] = weakref.WeakKeyDictionary()


def convex(mesh: Mesh) -> bool:
    """`mesh_convex`, once a mesh."""
    if mesh not in _CONVEX:
        _CONVEX[mesh] = mesh_convex(mesh)
    return _CONVEX[mesh]


def closed(mesh: Mesh) -> bool:
    """`mesh_closed`, once a mesh."""
    if mesh not in _CLOSED:
        _CLOSED[mesh] = mesh_closed(mesh)
    return _CLOSED[mesh]


def welded(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, float]:
    """The mesh welded on a grid of `WELD` of its size (a seam's two copies of a vertex
    meet): its distinct positions, its triangles over them less those that collapse, and
    its size."""
    raw = mesh.positions.astype(np.float64)
    size = max(float(np.ptp(raw, axis=0).max()), 1e-30) if len(raw) else 1.0
    _, first, inverse = np.unique(
        np.round(raw / (size * WELD)), axis=0, return_index=True, return_inverse=True
    )
    tri = inverse.reshape(-1)[mesh.indices.astype(np.int64)]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    return raw[first], tri, size


def mesh_closed(mesh: Mesh) -> bool:
    """The mesh is a closed surface wound outward, whose back faces no eye outside it can
    see: welded, every edge is met by two triangles that cross it in opposite directions
    (closed and consistently wound), and the volume it encloses is positive (its triangles
    counter-clockwise seen from outside). Open, inconsistent or inside-out meshes are not."""
    pos, tri, _ = welded(mesh)
    if len(tri) == 0:
        return False
    n = len(pos)
    a = tri.reshape(-1)
    b = np.roll(tri, -1, axis=1).reshape(-1)
    directed = np.sort(a * n + b)
    if (np.diff(directed) == 0).any():  # an edge crossed twice the same way
        return False
    back = b * n + a  # each edge crossed the other way too (by one face: no duplicate)
    found = directed[np.minimum(np.searchsorted(directed, back), len(directed) - 1)]
    if not (found == back).all():  # an edge with one face
        return False
    p = pos[tri]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0
    return bool(volume > 0.0)


def mesh_convex(mesh: Mesh) -> bool:
    """The mesh bounds one convex solid: welded at equal positions it is closed (each edge
    shared by two faces), one piece with the topology of a sphere (V - E + F = 2), and
    convex at every edge (each face's neighbour bends away from it, within
    `CONVEXITY_SLACK` of the mesh's size): a closed, connected surface convex at every
    edge bounds a convex solid. Anything else counts as able to see itself."""
    pos, tri, size = welded(mesh)
    if len(tri) == 0:
        return False
    # each directed edge (a -> b) of a face, with the face and the corner opposite it
    a = tri.reshape(-1)
    b = np.roll(tri, -1, axis=1).reshape(-1)
    opposite = np.roll(tri, -2, axis=1).reshape(-1)
    face = np.repeat(np.arange(len(tri)), 3)
    key = np.minimum(a, b) * len(pos) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    key, face, opposite = key[order], face[order], opposite[order]
    edges, counts = np.unique(key, return_counts=True)
    if (counts != 2).any() or len(pos) - len(edges) + len(tri) != 2:
        return False
    p = pos[tri]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    # face A of each edge against the corner of face B opposite the edge, and back
    fa, fb = face[0::2], face[1::2]
    oa, ob = opposite[0::2], opposite[1::2]
    slack = CONVEXITY_SLACK * size
    length = np.maximum(np.linalg.norm(n, axis=1), 1e-300)
    ahead_b = np.einsum("ek,ek->e", pos[ob] - p[fa, 0], n[fa]) / length[fa]
    ahead_a = np.einsum("ek,ek->e", pos[oa] - p[fb, 0], n[fb]) / length[fb]
    return bool((ahead_b <= slack).all() and (ahead_a <= slack).all())


@dataclass(frozen=True)
class TracedObjects:
    """traced : the objects whose reflections are traced.
    hittable : the objects their rays can hit.
    convex : per scene object, whether its rays cannot meet itself (convex, and seen
        only from outside).
    why : the plan's reason, in words."""

    traced: tuple[int, ...]
    hittable: tuple[int, ...]
    convex: tuple[bool, ...]
    why: str


def world_bounds(mesh: Mesh, model: np.ndarray, analytic: bool) -> np.ndarray:
    """(2, 3) lowest and highest corner of the object in the world (an analytic sphere:
    the box around its unit sphere, placed)."""
    p = (
        np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
        if analytic
        else mesh.positions.astype(np.float64)
    )
    w = p @ model[:3, :3].T + model[:3, 3]
    return np.stack([w.min(axis=0), w.max(axis=0)])


def seen_from_outside(scene: Scene, bounds: Sequence[np.ndarray], i: int) -> bool:
    """Nothing can see object ``i`` from inside: the eye lies outside its box and no
    other object's box meets it (inside a convex mirror, its rays meet it again)."""
    lo, hi = bounds[i]
    eye = np.asarray(scene.camera.eye, np.float64)
    if (eye >= lo).all() and (eye <= hi).all():
        return False
    return not any(
        (b[0] <= hi).all() and (b[1] >= lo).all() for j, b in enumerate(bounds) if j != i
    )


def traced_objects(
    scene: Scene,
    meshes: Sequence[Mesh],
    analytic: Sequence[bool],
    models: Sequence[np.ndarray],
) -> TracedObjects:
    """Which objects trace and what can be hit (module docstring); ``meshes``,
    ``analytic`` and ``models``: each object's mesh, whether it is ray-cast as a sphere,
    its model matrix. A convex object cannot see itself only while it is seen from
    outside (`seen_from_outside`)."""
    r = scene.render
    if r.reflections != "traced":
        return TracedObjects((), (), (), "render.reflections = maps: no ray is traced")
    if r.color == "lecture":
        why = "render.color = lecture: its UNORM mode reads the environment only"
        return TracedObjects((), (), (), why)
    objs = scene.objects
    real = [i for i, o in enumerate(objs) if o.material.spec.hittable]
    tracing = [i for i in real if objs[i].material.spec.traceable]
    # an analytic sphere (an ellipsoid under uneven scale) is convex
    bounds = [world_bounds(m, models[i], analytic[i]) for i, m in enumerate(meshes)]
    flags = [
        (analytic[i] or convex(m)) and seen_from_outside(scene, bounds, i)
        for i, m in enumerate(meshes)
    ]
    # a lone convex object's traced reflection is its lookup, except the metal-rough
    # BRDF's: its raster is the split-sum's lobe (15-25% off), the traced one its own
    sampled = [i for i in tracing if objs[i].material.spec.brdf == "metal-rough"]
    traced = tuple(i for i in tracing if len(real) > 1 or not flags[i] or i in sampled)
    if not traced:
        why = (
            "no object can see another or itself (one convex object)"
            if real
            else "no object's material has a truth to trace (diagnostics)"
        )
        return TracedObjects((), (), tuple(flags), why)
    hit = {j for i in traced for j in real if j != i}
    hit |= {i for i in traced if not flags[i]}
    selfish = [i for i in traced if not flags[i]]
    why = (
        f"{len(traced)} object(s) see another or themselves"
        if hit
        else "the glTF material is sampled by its BRDF (its raster is the split-sum's)"
    )
    hit = hit or set(traced)  # a lone convex one: a structure to trace, its rays leave it out
    if selfish:
        names = ", ".join(map(str, selfish))
        why += (
            f" (object {names} can see itself)"
            if len(selfish) == 1
            else (f" (objects {names} can see themselves)")
        )
    return TracedObjects(traced, tuple(sorted(hit)), tuple(flags), why)


def ray_masks(objects: TracedObjects) -> list[int]:
    """Each object's instance mask (bits 0-7) and its rays' cull mask (bits 8-15), for ray
    queries: the first eight convex objects that can be hit get a bit of their own, which
    their own rays leave out (they cannot meet themselves); every other object has all
    eight bits, so no ray leaves it out."""
    own = [i for i in objects.hittable if objects.convex[i]][:8]
    out = []
    for i in range(len(objects.convex)):
        instance = 1 << own.index(i) if i in own else 0xFF
        rays = 0xFF & ~instance if i in own else 0xFF
        out.append(instance | rays << 8)
    return out


@dataclass(frozen=True)
class TraceScene:
    """The scene as the traced shaders read it (shaders/glsl/trace.glsl).

    triangles : (T, 6, 4) float32, world space: corners (w of the first: the object's
        number, as float bits), then vertex normals.
    objects : (O, OBJECT_VEC4, 4) float32: (Kr, alpha); (flags, first triangle,
        triangles, masks: `ray_masks`) as uint bits; world_from_object's three rows,
        object_from_world's; the metal-rough BRDF's values and maps (the constants'
        comment above).
    spheres : the objects ray-cast as spheres among the hittable ones.
    first, count : each object's first triangle in ``triangles`` and how many (0 for a
        sphere and for an object nothing hits).
    energy : (E, 4) float32, the vec4s after the objects' records: the GGX lobe's
        split-sum table (`vkenv.tracemaps.energy_table`) where an object's BRDF is
        metal-rough, else none.
    maps : (M, 4) uint32, the maps' buffer (`vkenv.tracemaps.surface_maps`): the texture
        coordinates of textured objects' triangles and their textures' texels (none: no
        row).
    """

    triangles: np.ndarray
    objects: np.ndarray
    spheres: tuple[int, ...]
    first: tuple[int, ...]
    count: tuple[int, ...]
    energy: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float32))
    maps: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.uint32))

    def records(self) -> bytes:
        """The object buffer's bytes: the objects' records, then the energy table."""
        return np.ascontiguousarray(self.objects).tobytes() + self.energy.tobytes()

    @property
    def triangle_count(self) -> int:
        return len(self.triangles)


# vec4s 10-16 of a record before the maps are placed (`vkenv.tracemaps.surface_maps`): no
# texture coordinates, tangents or textures, no coat
NO_MAPS = np.array([[NO_MAP, NO_MAP, 0, 0], [NO_MAP, 0, 0, NO_MAP], [NO_MAP, 0, 0, 0],
                    [0, 0, 0, 0], [NO_MAP, 0, 0, 0], [NO_MAP, 0, 0, 0],
                    [NO_MAP, 0, 0, 0]], np.uint32).view(np.float32)  # fmt: skip


def _rows(m: np.ndarray) -> np.ndarray:
    return m[:3, :4].astype(np.float32)


def trace_scene(
    scene: Scene,
    models: Sequence[np.ndarray],
    meshes: Sequence[Mesh],
    analytic: Sequence[bool],
    objects: TracedObjects,
) -> TraceScene:
    """The hittable objects' triangles in world space and every object's record."""
    tris, first, count, spheres = [], [], [], []
    total = 0
    records = np.zeros((len(scene.objects), OBJECT_VEC4, 4), np.float32)
    masks = ray_masks(objects)
    energy = energy_table(scene)
    for i, o in enumerate(scene.objects):
        m = o.material
        truth = m.spec.truth
        rough = float(truth(m)) if truth is not None else 0.0
        model = np.asarray(models[i], np.float64)
        records[i, 0] = (*m.kr, rough * rough)
        flags = (FLAG_SPHERE if analytic[i] else 0) | (FLAG_CONVEX if objects.convex[i] else 0)
        flags |= BRDF_CODES[m.spec.brdf] << BRDF_SHIFT
        records[i, 10:17] = NO_MAPS
        if m.spec.brdf_values is not None:
            r, g, b, metallic, multiscatter, roughness, *coat = m.spec.brdf_values(m)
            records[i, 8] = (r, g, b, metallic)
            head = np.array([len(scene.objects) * OBJECT_VEC4], np.uint32).view(np.float32)
            records[i, 9] = (multiscatter, head[0], ENERGY_SIZE, roughness)
            if coat:  # strength, roughness, the normal map's scale
                records[i, 13, :2] = coat[:2]
                records[i, 16, 3] = coat[2]
        if i in objects.traced:
            flags |= FLAG_TRACED | (FLAG_PATHS if trace_samples(scene, objects, i) > 1 else 0)
        records[i, 2:5] = _rows(model)
        records[i, 5:8] = _rows(np.linalg.inv(model))
        first.append(total)
        n_tri = 0 if i not in objects.hittable or analytic[i] else len(meshes[i].indices)
        head = np.array([flags, total, n_tri, masks[i]], np.uint32)
        records[i, 1] = head.view(np.float32)
        if n_tri == 0:
            count.append(0)
            if i in objects.hittable:
                spheres.append(i)
            continue
        mesh = meshes[i]
        idx = world_winding(mesh.indices, model).astype(np.int64)
        p = mesh.positions.astype(np.float64) @ model[:3, :3].T + model[:3, 3]
        normal_matrix = np.linalg.inv(model[:3, :3]).T
        n = mesh.normals.astype(np.float64) @ normal_matrix.T
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        t = np.zeros((len(idx), TRIANGLE_VEC4, 4), np.float32)
        t[:, 0:3, :3] = p[idx]
        t[:, 3:6, :3] = n[idx]
        t[:, 0, 3] = np.array([i], np.uint32).view(np.float32)[0]
        tris.append(t)
        count.append(len(idx))
        total += len(idx)
    triangles = np.concatenate(tris) if tris else np.zeros((0, TRIANGLE_VEC4, 4), np.float32)
    maps = surface_maps(scene, meshes, analytic, models, objects, records)
    return TraceScene(triangles, records, tuple(spheres), tuple(first), tuple(count), energy,
                      maps)  # fmt: skip


def trace_samples(scene: Scene, traced: TracedObjects, i: int) -> int:
    """Paths a pixel of traced object ``i``: one where every surface its rays can meet
    (itself, and what it can hit) is a mirror (every path the same), else
    render.trace_samples."""
    objs = scene.objects
    rough = any(scatters(objs[j].material) for j in (i, *traced.hittable))
    return scene.render.trace_samples if rough else 1


def scatters(m: Any) -> bool:
    """A traced surface of material ``m`` scatters light into more than its mirror
    direction: a rough lobe, or a BRDF with a diffuse one (metal-rough's)."""
    return m.spec.truth(m) > 0 or m.spec.brdf != "conductor"


def light_sampled(scene: Scene, traced: TracedObjects) -> bool:
    """Whether traced paths also draw directions by the environment's light
    (render.light_sampling = mis): where some traced path meets a rough surface (a
    mirror's one direction has nothing to weigh against)."""
    return scene.render.light_sampling == "mis" and any(
        trace_samples(scene, traced, i) > 1 for i in traced.traced
    )


def trace_chunks(scene: Scene, traced: TracedObjects) -> int:
    """In how many passes a traced picture's paths are drawn: the fewest (a divisor of
    render.trace_samples) whose whole frame is one submission's work at most
    (`vkenv.budget.SUBMIT_WORK`, every path taking every bounce), so that Ctrl-C is
    answered between submissions without cutting the frame into bands of rows, which
    lavapipe draws slowly under heavy shading (its 64-pixel bins half filled and every
    triangle set up again a band: bands of 12 rows took 1.4x the time of one frame, of
    one row 2.5x). The passes draw the same samples as one would (the shader numbers
    them from its pass) and are averaged as render.accumulate's are; what one path
    still cannot fit is drawn in bands."""
    from .budget import RAY_WORK, SUBMIT_WORK

    r = scene.render
    if not any(trace_samples(scene, traced, i) > 1 for i in traced.traced):
        return 1  # mirrors alone: one path a pixel
    coverage = 2 if r.samples > 1 else 1
    shadows = 2 if light_sampled(scene, traced) else 1  # a shadow ray a bounce
    pixels = r.width * r.height * r.supersample**2
    for k in range(1, r.trace_samples + 1):
        if r.trace_samples % k == 0:
            rays = coverage * (r.trace_samples // k) * max(1, r.bounces) * shadows
            if pixels * RAY_WORK * rays <= SUBMIT_WORK:
                return k
    return r.trace_samples


def trace_bytes(trace: TraceScene, hittable: Sequence[int], traversal: str) -> int:
    """Device bytes the traced scene holds: the triangle and object records, and the BVH
    (``bvh``: exact) or the acceleration structures (``ray-query``: the driver's sizes,
    estimated at `ACCEL_BYTES_PER_TRIANGLE` and `ACCEL_BYTES_PER_INSTANCE`)."""
    records = 16 * (
        TRIANGLE_VEC4 * max(trace.triangle_count, 1)
        + OBJECT_VEC4 * len(trace.objects)
        + len(trace.energy)
        + max(len(trace.maps), 1)  # the maps' buffer, at least 16 bytes
    )
    meshes = [i for i in hittable if i not in trace.spheres]
    if traversal == "bvh":
        nodes = sum(node_count(trace.count[i], LEAF_TRIANGLES) for i in meshes)
        leaves = 4 * sum(trace.count[i] for i in meshes)
        # each buffer holds at least 16 bytes (none is empty)
        return (
            records + max(16, 16 * NODE_VEC4 * nodes) + max(16, leaves) + 16 * (len(hittable) + 1)
        )
    return (
        records
        + ACCEL_BYTES_PER_TRIANGLE * trace.triangle_count
        + ACCEL_BYTES_PER_INSTANCE * (len(hittable) + 1)
    )
