"""The host stage: Scene -> `Prepared`, everything a backend needs, decided once.

`prepare` loads and sanitises the environment, chooses its formats, loads the meshes,
packs each object's push block, material record (its model's: `vkenv.models`), constants
and shader variant (`vkenv.variants`), resolves the tone map, makes the `Plan`
and gathers the notes. It is pure Python and numpy: the Vulkan renderer, the OpenGL
comparison backend and `vkenv plan` all consume its record, so they differ only in the API
they drive, and nothing below this stage loads a file or makes a choice of its own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from . import geometry
from .convergence import watched
from .envdata import HostEnvironment, host_environment
from .environment import load_environment
from .formats import mip_levels
from .materials import Material
from .passes import PASSES, Pass
from .plan import make_plan, plan_passes
from .probing import probed_objects
from .records import Prepared, PreparedObject
from .scene import Scene, SceneObject
from .techniques import TECHNIQUES, box_projected, technique_of
from .trace import (
    TracedObjects,
    light_sampled,
    trace_chunks,
    trace_samples,
    trace_scene,
    traced_objects,
)
from .trace import closed as closed_mesh
from .tracemaps import trace_brdfs
from .transforms import mirrors, model_matrix
from .uniforms import TONEMAP_CODES, ShaderConstants, object_push, record_stride
from .variants import Variant

# The diagnostic models `vkenv.Renderer.aovs` draws in place of the shading.
AOV_MODELS = ("depth", "normal", "direction")
# A dynamic map's faces hold linear, unclamped light, as the environment's data does: the
# picture that reads the map tone-maps once.
FACE_TONEMAP = "linear"


def analytic(scene: Scene, obj: SceneObject) -> bool:
    """The object is ray-cast, not tessellated: a sphere with ``render.spheres = analytic``."""
    return obj.shape == "sphere" and scene.render.spheres == "analytic"


def mesh_key(scene: Scene, obj: SceneObject) -> tuple:
    if obj.shape == "mesh":
        path = Path(obj.mesh) if scene.base_dir is None else scene.base_dir / obj.mesh
        return ("mesh", str(path), obj.part)
    if analytic(scene, obj):
        return ("sphere-proxy", None)  # its hull: geometry.sphere_proxy
    return (obj.shape, obj.segments)


def load_mesh(key: tuple) -> geometry.Mesh:
    if key[0] == "sphere-proxy":
        return geometry.sphere_proxy()
    return geometry.load_mesh(key[1], key[2]) if key[0] == "mesh" else geometry.builtin(*key)


def shader_constants(
    scene: Scene, material: Material | None, tonemap: str, boxed: bool
) -> ShaderConstants:
    """The specialisation constants of a pipeline drawing ``material`` (None: the
    skybox) tone-mapped by ``tonemap``: the light list only where environment.prefilter
    = "sun" can split bright sources off, box_project only where a lookup is boxed."""
    base = ShaderConstants(tonemap=TONEMAP_CODES[tonemap], boxed=int(boxed))
    if material is None:
        return base
    spec = material.spec
    lights = int(spec.prefiltered and scene.environment.prefilter == "sun")
    return base._replace(material=spec.shader_id, lights=lights, **spec.constants(material))


def check_principled(scene: Scene) -> None:
    """Refuse what an object's model cannot be drawn with, naming the first such object:
    traced reflections where its model is not traceable (`MaterialModel.traceable`), the
    lecture's undecoded colour where its model needs linear light (the principled ones)."""
    from .errors import SceneError

    for i, o in enumerate(scene.objects):
        spec, at = o.material.spec, f"objects[{i}].material.model = {o.material.model!r}"
        if scene.render.reflections == "traced" and spec.gathers and not spec.traceable:
            raise SceneError(f"{at}: not traced yet; use render.reflections = maps")
        if scene.render.color == "lecture" and spec.principled:
            raise SceneError(
                f"{at}: needs linear light; render.color = lecture reads the environment undecoded"
            )


def prepare_objects(
    scene: Scene,
    tonemap: str,
    techniques: tuple[str, ...],
    boxed: bool,
    traced: TracedObjects,
    models: list[np.ndarray],
    casts: list[bool],
    shapes: list[geometry.Mesh],
) -> tuple[PreparedObject, ...]:
    """Each object with its mesh (``shapes``), placement (``models``), push block,
    constants and ``techniques`` entry; ``boxed``: the scene's lookups may be
    box-projected; ``traced``: which trace; ``casts``: which are ray-cast spheres."""
    out = []
    records = [o.material.spec.record(o.material, shapes[i]) for i, o in enumerate(scene.objects)]
    stride = record_stride(records)
    chunks, sampled = trace_chunks(scene, traced), light_sampled(scene, traced)
    brdfs = trace_brdfs(scene, shapes)
    for index, o in enumerate(scene.objects):
        m = o.material
        model = models[index]
        constants = shader_constants(scene, m, tonemap, boxed)
        # how its light is computed: its technique's way where it has one (traced rays),
        # else its model's (the maps' switch, the glTF material)
        shading = TECHNIQUES[techniques[index]].shading or m.spec.shading
        variant = Variant(geometry="analytic" if casts[index] else "mesh", shading=shading)
        if index in traced.traced:
            paths = trace_samples(scene, traced, index)
            samples = paths // chunks if paths > 1 else paths
            constants = constants._replace(
                bounces=scene.render.bounces,
                trace_samples=samples,
                light_sampling=int(sampled),
                trace_brdfs=brdfs,
            )
        out.append(
            PreparedObject(
                o,
                mesh_key(scene, o),
                model,
                # a built-in shape is closed; a mesh from a file where it measures so
                closed=o.shape != "mesh" or closed_mesh(shapes[index]),
                push=object_push(model, index, index * stride),
                record=records[index],
                constants=constants,
                face_constants=shader_constants(scene, m, FACE_TONEMAP, boxed),
                technique=techniques[index],
                variant=variant,
                mirrored=mirrors(model),
            )
        )
    return tuple(out)


def load_meshes(
    keys: tuple[tuple, ...], loaded: Mapping[tuple, geometry.Mesh]
) -> dict[tuple, geometry.Mesh]:
    """The meshes of ``keys`` (the objects' `mesh_key`), in order of first use, reusing
    ``loaded`` ones."""
    meshes: dict[tuple, geometry.Mesh] = {}
    for key in keys:
        if key not in meshes:
            meshes[key] = loaded.get(key) or load_mesh(key)
    return meshes


def resolve_tonemap(scene: Scene, env_hdr: bool, float_output: bool) -> str:
    """``linear`` for float output; else the scene's, where ``auto`` is aces for HDR."""
    if float_output:
        return "linear"
    if scene.render.tonemap != "auto":
        return scene.render.tonemap
    return "aces" if env_hdr else "none"


def lod_notes(scene: Scene, levels: int) -> list[str]:
    """A note for each material whose blurred level lies past the cube's last level."""
    notes = []
    for i, o in enumerate(scene.objects):
        m = o.material
        if "lod" in m.spec.fields and m.lod > levels - 1:
            notes.append(
                f"objects[{i}].material.lod = {m.lod:g} is past the cube's last "
                f"level {levels - 1}; the sampler clamps it there"
            )
    return notes


def choose_techniques(
    scene: Scene,
    meshes: list[geometry.Mesh],
    casts: list[bool],
    models: list[np.ndarray],
    probes: tuple[int, ...],
) -> tuple[TracedObjects, tuple[str, ...]]:
    """Which objects trace (`vkenv.trace.traced_objects`) and each object's technique,
    given its mesh, whether it is ray-cast, its model matrix and the objects with dynamic
    maps."""
    traced = traced_objects(scene, meshes, casts, models)
    chosen = {"dynamic": probes, "traced": traced.traced}
    return traced, tuple(technique_of(scene, i, chosen) for i in range(len(scene.objects)))


def prepare_environment(scene: Scene, source: Any = None) -> HostEnvironment:
    """The scene's environment loaded at the size `vkenv.plan.environment_size` chooses
    (``source``: data in place of the scene's source, such as an array)."""
    from .environment import equirect_header
    from .plan import environment_size

    env = scene.environment
    source = env.source if source is None else source
    size, notes = environment_size(scene, equirect_header(source, scene.base_dir))
    data = load_environment(source, scene.base_dir, size)
    lecture = scene.render.color == "lecture"
    return host_environment(data, size=size, lecture=lecture, size_notes=notes)


def check_traced_budget(scene: Scene, shapes: Sequence[Any], casts: Sequence[bool]) -> None:
    """Refuse traced reflections whose rays' structures (and the convexity test that
    chooses which objects trace: 330 bytes a triangle) the budget cannot hold, counted
    over every meshed object's triangles before any of it is made."""
    if scene.render.reflections != "traced":
        return
    from . import budget

    n = sum(len(shapes[i].indices) for i in range(len(shapes)) if not casts[i])
    what = f"rays through {n / 1e6:.2f}M triangles"
    budget.check("render.reflections = traced", budget.traced_bytes(n), what)


def _notes(scene: Scene, env: HostEnvironment, meshes: Mapping, plan: Any) -> dict:
    """What the environment, the meshes and the levels read say, each once, in order."""
    mesh_notes = (n for m in meshes.values() for n in m.notes)
    levels = lod_notes(scene, mip_levels(plan.cube_size))
    return dict.fromkeys([*env.notes(), *mesh_notes, *levels])


def prepare(
    scene: Scene,
    *,
    float_output: bool = False,
    everything: bool = False,
    environment: HostEnvironment | None = None,
    meshes: Mapping[tuple, geometry.Mesh] | None = None,
    passes: tuple[Pass, ...] = PASSES,
    source: Any = None,
    surfaces: bool = False,
) -> Prepared:
    """Everything a backend needs to render ``scene`` (see `Prepared`).

    ``environment`` and ``meshes`` reuse what an earlier `Prepared` loaded (new materials,
    same sky and shapes); meshes it lacks are loaded. ``passes``: the passes to plan the
    frame with (a tool may add one, or replace one). ``source``: data in place of the
    scene's environment source (an array). ``surfaces``: the raster's surfaces are
    read back each frame too (`vkenv.Renderer.surfaces`)."""
    env = environment if environment is not None else prepare_environment(scene, source)
    tonemap = resolve_tonemap(scene, env.hdr, float_output)
    keys = tuple(mesh_key(scene, o) for o in scene.objects)
    meshes = load_meshes(keys, meshes or {})
    shapes = [meshes[k] for k in keys]
    casts = [analytic(scene, o) for o in scene.objects]
    models = [model_matrix(o.position, o.rotation, o.scale) for o in scene.objects]
    probes = probed_objects(scene)
    check_traced_budget(scene, shapes, casts)
    traced, techniques = choose_techniques(scene, shapes, casts, models, probes[0])
    boxed = box_projected(scene, techniques)
    check_principled(scene)
    objects = prepare_objects(scene, tonemap, techniques, boxed, traced, models, casts, shapes)
    trace = trace_scene(scene, models, shapes, casts, traced) if traced.traced else None
    chunks = trace_chunks(scene, traced)
    averaged = scene.render.accumulate * chunks
    plan = make_plan(scene, env, objects, meshes, probes, float_output=float_output,
                     everything=everything, averaged=averaged,
                     light_sampled=light_sampled(scene, traced))  # fmt: skip
    aov = {n: shader_constants(scene, Material(model=n), tonemap, boxed) for n in AOV_MODELS}
    prepared = Prepared(
        scene=scene,
        float_output=float_output,
        everything=everything,
        environment=env,
        meshes=MappingProxyType(meshes),
        objects=objects,
        tonemap=tonemap,
        plan=plan,
        notes=tuple(_notes(scene, env, meshes, plan)),
        skybox_constants=shader_constants(scene, None, tonemap, boxed),
        face_skybox_constants=shader_constants(scene, None, FACE_TONEMAP, boxed),
        aov_constants=MappingProxyType(aov),
        traced=traced,
        trace=trace,
        trace_chunks=chunks,
        passes=tuple(passes),
        surfaces=surfaces or watched(scene.render),
        display_tonemap=resolve_tonemap(scene, env.hdr, float_output=False),
    )
    return replace(prepared, plan=plan_passes(prepared))


def with_materials(
    old: Prepared,
    materials: Sequence[Material] | Material,
    prefilter_samples: int | None = None,
    prefilter: str | None = None,
    built_levels: int | None = None,
) -> Prepared:
    """``old`` prepared again with new materials (one for all, or one each) and, where
    given, new prefilter settings; the environment, meshes, passes and options kept.
    ``built_levels``: the frame built for ``old`` draws them, with a cube of this many
    levels (`check_same_frame` refuses what needs more)."""
    scene = old.scene
    objs = scene.objects
    mats = [materials] * len(objs) if isinstance(materials, Material) else list(materials)
    if len(mats) != len(objs):
        raise ValueError(f"{len(mats)} materials for {len(objs)} objects")
    objects = tuple(replace(o, material=m) for o, m in zip(objs, mats, strict=True))
    scene = replace(scene, objects=objects)
    if prefilter_samples is not None or prefilter is not None:
        env = scene.environment
        env = replace(
            env,
            prefilter_samples=prefilter_samples or env.prefilter_samples,
            prefilter=prefilter or env.prefilter,
        )
        scene = replace(scene, environment=env)
    new = prepare(scene, float_output=old.float_output, everything=old.everything,
                  environment=old.environment, meshes=old.meshes, passes=old.passes,
                  surfaces=old.surfaces)  # fmt: skip
    if built_levels is not None:
        check_same_frame(old, new, built_levels)
    return new


def check_same_frame(old: Prepared, new: Prepared, built_levels: int) -> None:
    """New materials are drawn by the frame built for ``old`` (its cube of
    ``built_levels``): refuse those that need more of it (more mip levels, other traced
    objects, other passes) with a GpuError saying what to do instead."""
    from .errors import GpuError

    if new.plan.cube_levels > built_levels:
        why = next(i.why for i in new.plan.items if i.name.startswith("cube "))
        raise GpuError(
            f"the new materials need {new.plan.cube_levels} mip levels ({why}); "
            f"this renderer planned {built_levels}: make it with everything=True"
        )
    if (old.traced.traced, old.traced.hittable) != (new.traced.traced, new.traced.hittable):
        raise GpuError(
            f"the new materials trace objects {list(new.traced.traced)} and can hit "
            f"{list(new.traced.hittable)}; this renderer traces {list(old.traced.traced)} "
            f"and hits {list(old.traced.hittable)}: make a new renderer for them"
        )
    # passes that can join or leave a built frame (what exists stays valid)
    joining = ("prefilter", "light table")
    was = [p.name for p in old.plan.passes if p.name not in joining]
    now = [p.name for p in new.plan.passes if p.name not in joining]
    if was != now:
        raise GpuError(
            f"the new materials need the passes {now}; this renderer built {was}: "
            "make a new renderer for them"
        )
