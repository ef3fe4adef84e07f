"""The renderer: the one place that knows both the scene and the GPU.

Scene -> `prepare` (host data, formats, plan) -> GPU resources as the plan lists them ->
the frame as pass records (`vkenv.gpu.frame`), recorded once -> per frame: uniforms,
submit, readback -> numpy array. No Vulkan call is made here: the GPU layer does them.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .errors import GpuError, SceneError
from .materials import Material
from .plan import CAPTURE_BYTES, FRAME_BYTES
from .prepare import (
    OBJECT_PUSH_BYTES,
    Prepared,
    box_uniforms,
    frame_uniforms,
    pipeline_constants,
    prepare,
    shader_constants,
)
from .scene import Camera, Scene
from .transforms import orbit


class Picture(np.ndarray):
    """A rendered frame: a plain numpy array that also shows itself in Jupyter (IPython
    calls ``_repr_png_``). Float frames are shown clipped to [0, 1] and sRGB-encoded."""

    def _repr_png_(self) -> bytes:
        from .colour import to_srgb8
        from .images import png_bytes

        a = np.asarray(self)
        if a.dtype != np.uint8:
            a = to_srgb8(np.clip(np.nan_to_num(a[..., :3]), 0.0, 1.0))
        return png_bytes(a)


# The per-pixel data `Renderer.aovs` gives (and `vkenv render --aov`).
AOVS = ("alpha", "depth", "normal", "object", "direction")

# Mirrors shaders/glsl/frame.glsl and reflect.frag: set 0 binding 0 the Frame block,
# binding 1 the environment cube, binding 2 the GGX-prefiltered cube (or the environment),
# binding 3 the light list (shaders/glsl/lights.glsl, vkenv/lights.py).
FRAME_BINDINGS = (
    (0, "uniform", ("vert", "frag")),
    (1, "sampler", ("vert", "frag")),
    (2, "sampler", ("frag",)),
    (3, "storage-buffer", ("frag",)),
    (4, "uniform", ("vert", "frag")),
)


@dataclass
class FrameTimes:
    """Where one frame's wall time went, in milliseconds."""

    uniforms_ms: float = 0.0
    gpu_ms: float = 0.0
    readback_ms: float = 0.0
    total_ms: float = 0.0


@dataclass
class RenderInfo:
    """What the renderer built and decided, for reports and `vkenv plan`-style output."""

    device: str = ""
    cube: str = ""
    target: str = ""
    tonemap: str = ""
    prefilter_ms: float | None = None
    notes: list[str] = field(default_factory=list)
    passes: list[str] = field(default_factory=list)


class Renderer:
    """Renders one scene, many times: pipelines, meshes and the cube map are built once.

    Parameters
    ----------
    scene : the validated scene.
    device : index or part of a device name (see `vkenv devices`); None picks lavapipe.
    validation : run under the Khronos validation layer (messages in `messages`); None:
        as ``$VKENV_VALIDATION`` says (1 is on).
    float_output : render linear, unclamped float32 (for EXR/.npy) instead of sRGB 8-bit.
    context : an existing `vkenv.gpu.Context` to share (it is then not closed here).
    everything : build everything the plan could leave out (`vkenv plan --everything`).
    prepared : a `Prepared` record of ``scene`` made earlier (the host stage is skipped).
    environment : the environment as a numpy array instead of the scene's source: six
        faces (6, N, N, 3|4) in layer order, or one image (equirect 2:1, cross 4:3 or 3:4,
        strip 6:1 or 1:6); uint8 is sRGB, float is linear radiance. The scene's size and
        transform (rotation, up, mirror, intensity) still apply.
    """

    def __init__(
        self,
        scene: Scene,
        *,
        device: int | str | None = None,
        validation: bool | None = None,
        float_output: bool = False,
        context: Any = None,
        everything: bool = False,
        prepared: Prepared | None = None,
        environment: np.ndarray | None = None,
    ):
        self.scene = scene
        self.float_output, self.everything = float_output, everything
        self._lock = threading.Lock()  # one frame at a time through this renderer
        if prepared is None:
            host = None
            if environment is not None:
                from .envdata import host_environment
                from .environment import load_environment

                host = host_environment(
                    load_environment(environment, None, scene.environment.size),
                    size=scene.environment.size,
                    lecture=scene.render.color == "lecture",
                )
            prepared = prepare(
                scene, float_output=float_output, everything=everything, environment=host
            )
        self.prepared = prepared
        self.plan = self.prepared.plan
        self.tonemap = self.prepared.tonemap
        self.env_hdr = self.prepared.environment.hdr
        self.env_name = self.prepared.environment.name
        from .gpu import Context

        self._own_context = context is None
        self.ctx = context if context is not None else Context(device, validation=validation)
        self._parts: list[Any] = []
        self._pipelines: dict[Any, Any] = {}
        self._meshes: dict[tuple, tuple[Any, Any, int]] = {}
        self.info = RenderInfo(device=self.ctx.info.name)
        self.times = FrameTimes()
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    # -- construction -------------------------------------------------------------------
    def _own(self, obj: Any) -> Any:
        self._parts.append(obj)
        return obj

    def _check_target(self) -> None:
        """Refuse, before any allocation, a target the device cannot hold."""
        r, ctx = self.scene.render, self.ctx
        limit = ctx.limits.maxImageDimension2D
        if max(r.width, r.height) > limit:
            raise GpuError(f"image size {r.width}x{r.height} exceeds the device's limit {limit}")
        from . import budget

        k = r.supersample
        budget.check(
            "render.width x render.height",
            budget.target_bytes(r.width * k, r.height * k, self.float_output),
            f"a {r.width * k}x{r.height * k} picture",
        )
        need, heap = self.plan.target_bytes, ctx.largest_heap()
        allowed, source = budget.device_budget(heap)
        if need > allowed:
            raise GpuError(
                f"a {r.width}x{r.height} target with {r.samples} samples needs "
                f"{need / 2**20:.0f} MiB; the device's largest memory heap is "
                f"{heap / 2**20:.0f} MiB (vkenv uses at most {source})"
            )
        lim = ctx.limits
        allowed = lim.framebufferColorSampleCounts & lim.framebufferDepthSampleCounts
        if not allowed & r.samples:
            ok = [s for s in (1, 2, 4, 8) if allowed & s]
            raise GpuError(
                f"render.samples = {r.samples} is not supported by {ctx.info.name}; "
                f"it supports {ok}"
            )

    def _build(self) -> None:
        from .gpu.cube import CubeMap
        from .gpu.pipelines import DescriptorSet, DescriptorSetLayout, PipelineLayout
        from .gpu.resources import Buffer
        from .gpu.target import RenderTarget

        sc, ctx, plan = self.scene, self.ctx, self.plan
        self._check_target()
        self.cube = self._own(
            CubeMap(
                ctx,
                self.prepared.environment,
                seamless=sc.environment.seamless,
                levels=plan.cube_levels,
                base_level=plan.base_level,
            )
        )
        r = sc.render
        k = r.supersample
        self.target = self._own(
            RenderTarget(
                ctx, r.width * k, r.height * k, plan.target_format, r.samples, depth=plan.depth
            )
        )
        self.frame_buffer = self._own(
            Buffer(ctx, "frame-uniforms", FRAME_BYTES, ("uniform",), host=True)
        )
        self.set_layout = self._own(DescriptorSetLayout(ctx, "frame-set", FRAME_BINDINGS))
        self.layout = self._own(
            PipelineLayout(
                ctx, "reflect-layout", self.set_layout, OBJECT_PUSH_BYTES, ("vert", "frag")
            )
        )
        self.descriptors = self._own(DescriptorSet(ctx, "frame-descriptors", self.set_layout))
        self.descriptors.write_uniform(0, self.frame_buffer, FRAME_BYTES)
        self.descriptors.write_image(1, self.cube.view, self.cube.sampler)
        self.prefiltered = None
        self.descriptors.write_image(2, self.cube.view, self.cube.sampler)
        self.env_capture = self._own(
            Buffer(ctx, "environment-capture", CAPTURE_BYTES, ("uniform",), host=True)
        )
        self.env_capture.write(box_uniforms(sc))
        self.descriptors.write_uniform(4, self.env_capture, CAPTURE_BYTES)
        self.lights = None
        self._aov = False  # set while aovs() records its passes (no skybox, clear alpha 0)
        self._lights_from: Any = None  # the prefiltered map whose bright texels are written
        self._set_lights(np.zeros((0, 8), np.float32), self._planned_light_rows())
        self._skybox = (
            self._pipeline("skybox", shader_constants(sc, None, self.prepared.tonemap_code), False)
            if sc.environment.background
            else None
        )
        self._frames: list[Any] = []
        self._probes: list[list[Any]] = []  # per set (rounds take turns), per probed object
        self._probe_frame: Any = None
        if plan.probes:
            self._build_probes()
        self._set_objects(self.prepared)
        self.info.cube = repr(self.cube)
        self.info.target = (
            f"{r.width}x{r.height} {plan.target_format} samples={r.samples} supersample={k}"
        )
        self.info.tonemap = self.tonemap

    def _build_probes(self) -> None:
        """The dynamic cube maps (`vkenv.gpu.probe`), their six-layer face target and one
        uniform buffer a probe holding its six faces' frames: the cameras sit at the
        objects' centres and never move."""
        if not self.ctx.info.layer_output:
            raise GpuError(
                f"render.bounces: device {self.ctx.info.name} cannot route a draw to a layer "
                "(no VK_EXT_shader_viewport_index_layer), which dynamic cube maps need"
            )
        from .formats import PROBE_FORMAT
        from .gpu.probe import ProbeCube
        from .gpu.resources import Buffer
        from .gpu.target import RenderTarget
        from .plan import probe_prefilter, probe_sets

        n = self.scene.render.probe_size
        self._probe_target = self._own(
            RenderTarget(self.ctx, n, n, PROBE_FORMAT, 1, depth=True, layers=6)
        )
        self._probes = [
            [self._own(ProbeCube(self.ctx, n, f"probe{i}-{s}")) for i in self.plan.probes]
            for s in range(probe_sets(self.plan.rounds))
        ]
        # a prefiltered material's map gets its prefiltered levels, remade from it every
        # round by the records of a recorded PrefilteredCube; the light list of what reads
        # them is empty (the map holds the sun already)
        self._probe_pre: list[list[Any]] = []
        self._no_lights = None
        layouts = [probe_prefilter(self.scene, i) for i in self.plan.probes]
        if any(layouts):
            from . import lights
            from .gpu.prefilter import PrefilteredCube

            samples, seamless = self.scene.render.probe_samples, self.scene.environment.seamless
            self._probe_pre = [
                [
                    None
                    if layout is None
                    else self._own(
                        PrefilteredCube(
                            self.ctx,
                            cube,
                            samples=samples,
                            layout=layout,
                            label=f"{cube.label}-prefiltered",
                            seamless=seamless,
                            recorded=True,
                        )
                    )
                    for cube, layout in zip(maps, layouts, strict=True)
                ]
                for maps in self._probes
            ]
            empty = lights.buffer_bytes(0)
            self._no_lights = self._own(
                Buffer(self.ctx, "no-lights", empty, ("storage",), host=True)
            )
            self._no_lights.write(lights.pack(np.zeros((0, 8), np.float32)))
        # each probe's six faces' frames, twice: to read the environment through, and (the
        # world_maps block) to read the dynamic maps of the round before through
        self._probe_uniforms = {
            (i, world): self._own(
                Buffer(
                    self.ctx,
                    f"probe{i}-faces{'-world' if world else ''}",
                    6 * FRAME_BYTES,
                    ("uniform",),
                    host=True,
                )
            )
            for i in self.plan.probes
            for world in (False, True)
        }
        # the frame's block for the objects that read their dynamic map
        self.world_frame_buffer = self._own(
            Buffer(self.ctx, "frame-uniforms-world", FRAME_BYTES, ("uniform",), host=True)
        )
        self._probe_captures = {
            i: self._own(
                Buffer(self.ctx, f"probe{i}-capture", CAPTURE_BYTES, ("uniform",), host=True)
            )
            for i in self.plan.probes
        }
        self._probe_sets: dict[tuple, Any] = {}

    def _write_probe_captures(self) -> None:
        """Each map's Capture block: the box it is read in, from its object's centre, and
        its prefiltered levels (the objects never move: written with the frame's record)."""
        from .prepare import capture_uniforms, probe_box

        box = probe_box(self.scene, self.prepared.objects, self.prepared.meshes)
        for slot, i in enumerate(self.plan.probes):
            centre = np.asarray(self.prepared.objects[i].model)[:3, 3]
            at = (*box, tuple(centre.tolist())) if box is not None else None
            pre = self._probe_pre[0][slot] if self._probe_pre else None
            self._probe_captures[i].write(capture_uniforms(at, pre.layout if pre else None))

    def _write_probe_uniforms(self, turn: np.ndarray | None = None) -> None:
        """Each face's camera: at the object's centre, 90°, along the face's axis; the
        environment turned by ``turn`` as the frame's is (a spinning turntable)."""
        self._probe_turn = turn
        from .gpu.probe import face_camera

        sc, n = self.scene, self.scene.render.probe_size
        face_scene = replace(sc, render=replace(sc.render, width=n, height=n, supersample=1))
        for i in self.plan.probes:
            centre = np.asarray(self.prepared.objects[i].model)[:3, 3]
            faces = []
            for f in range(6):
                forward, up = face_camera(f)
                cam = replace(
                    sc.camera,
                    eye=tuple(centre),
                    target=tuple(centre + forward),
                    up=tuple(up),
                    fov_y=90.0,
                    near=min(sc.camera.near, 1e-3),
                )
                faces.append(cam)
            for world in (False, True):
                blocks = [
                    frame_uniforms(face_scene, cam, turn, world_maps=world, face=True)
                    for cam in faces
                ]
                self._probe_uniforms[i, world].write(b"".join(blocks))

    def _set_for(self, uniforms: Any, cube: Any, capture: Any, pre: Any = None) -> Any:
        """The descriptor set reading ``uniforms`` and the cube ``cube`` (a probe, or the
        environment) captured as ``capture`` says, with ``pre`` its prefiltered levels
        (a probe's; None: the environment's and its light list), made once and kept."""
        from .gpu.pipelines import DescriptorSet

        key = (id(uniforms), id(cube), id(capture), id(pre))
        if key not in self._probe_sets:
            d = self._own(DescriptorSet(self.ctx, "probe-descriptors", self.set_layout))
            d.write_uniform(0, uniforms, uniforms.size)
            d.write_image(1, cube.view, cube.sampler)
            filtered = pre or self.prefiltered or self.cube
            d.write_image(2, filtered.view, filtered.sampler)
            light_list = self._no_lights if pre is not None else self.lights
            d.write_uniform(3, light_list, light_list.size, "storage-buffer")
            d.write_uniform(4, capture, CAPTURE_BYTES)
            self._probe_sets[key] = d
        return self._probe_sets[key]

    def _probe_set(self, uniforms: Any, k: int, slot: int) -> Any:
        """The set that reads probe ``slot``'s map of round ``k`` (and its prefiltered
        levels, if it has them) through ``uniforms``."""
        s = k % len(self._probes)
        pre = self._probe_pre[s][slot] if self._probe_pre else None
        i = self.plan.probes[slot]
        return self._set_for(uniforms, self._probes[s][slot], self._probe_captures[i], pre)

    def _probe_passes(self, prepared: Prepared, meshes: list[tuple]) -> list[Any]:
        """Every round of every probe: one pass drawing its six faces at once (all other
        objects, each reading its own map of the round before, or the environment in the
        first round, and the skybox), copied into the cube, then the map's mip chain."""
        from .gpu.frame import FullScreenDraw, MeshDraw, ProbeUpdateRecord, RenderPassRecord
        from .gpu.probe import bounding_sphere, faces_seen
        from .prepare import TONEMAP_CODES, world_corners

        target, probes = self._probe_target, self.plan.probes
        # the faces hold linear, unclamped light (as the environment's data does)
        linear = TONEMAP_CODES["linear"]
        sc = prepared.scene
        sky = self._pipeline("skybox", shader_constants(sc, None, linear), False, target)
        # each object's pipeline for the face target: its model, untone-mapped
        pipes = [
            self._pipeline(
                p.program, shader_constants(sc, p.obj.material, linear), p.closed, target
            )
            for p in prepared.objects
        ]
        # each object is drawn only into the faces it can be seen in from each probe
        spheres = [bounding_sphere(world_corners(prepared.meshes[p.mesh_key].positions, p.model))
                   for p in prepared.objects]  # fmt: skip
        centres = [np.asarray(p.model)[:3, 3] for p in prepared.objects]
        passes: list[Any] = []
        for k in range(self.plan.rounds):
            s = k % len(self._probes)
            for slot, i in enumerate(probes):
                ubo, ubo_world = self._probe_uniforms[i, False], self._probe_uniforms[i, True]
                draws: list[Any] = []
                for j, p in enumerate(prepared.objects):
                    faces = faces_seen(spheres[j][0] - centres[i], spheres[j][1])
                    if j == i or not faces:
                        continue
                    vb, ib, count = meshes[j]
                    if k and j in probes:  # its map of the round before
                        own = self._probe_set(ubo_world, k - 1, probes.index(j))
                    else:
                        own = self._set_for(ubo, self.cube, self.env_capture)
                    draws.append(MeshDraw(pipes[j], vb, ib, count, p.push, own, faces))
                if self._skybox is not None:
                    draws.append(FullScreenDraw(sky))
                base = self._set_for(ubo, self.cube, self.env_capture)
                passes.append(
                    RenderPassRecord(target, (0.0, 0.0, 0.0, 1.0), self.layout, base, tuple(draws))
                )
                passes.append(ProbeUpdateRecord(self._probes[s][slot], target))
                if self._probe_pre and self._probe_pre[s][slot] is not None:
                    passes += self._probe_pre[s][slot].records
        return passes

    def _planned_light_rows(self) -> int:
        from .plan import lights_rows

        return lights_rows(
            self.scene, self.prepared.environment, self.plan.cube_size, self.plan.prefiltered
        )

    def _set_lights(self, rows: np.ndarray, capacity: int) -> None:
        """Write the light list (binding 3), reallocating it only when it must grow."""
        from . import lights
        from .gpu.resources import Buffer

        need = lights.buffer_bytes(max(capacity, len(rows)))
        if self.lights is None or self.lights.size < lights.buffer_bytes(len(rows)):
            if self.lights is not None:
                self._parts.remove(self.lights)
                self.lights.destroy()
            self.lights = self._own(Buffer(self.ctx, "lights", need, ("storage",), host=True))
            self.descriptors.write_uniform(3, self.lights, need, "storage-buffer")
        self.lights.write(lights.pack(rows))

    def _set_prefiltered(self, prepared: Prepared) -> None:
        """Make (or remake, for new prefilter settings or levels no one made yet) the
        prefiltered map when the plan has one or a material reads it."""
        env = prepared.scene.environment
        want, split = env.prefilter_samples, env.prefilter == "sun"
        need = prepared.plan.prefilter if prepared.plan.prefiltered else self.plan.prefilter
        pre = self.prefiltered
        layout = need
        if pre is not None and (
            pre.samples != want or pre.split_sun != split or not pre.layout.holds(need)
        ):
            # keep the levels it had, or (a material reads one never made) make them all
            layout = pre.layout if pre.layout.holds(need) else need.full()
            self._parts.remove(pre)
            pre.destroy()
            self.prefiltered = None
            self.descriptors.write_image(2, self.cube.view, self.cube.sampler)
        if self.prefiltered is None and (self.plan.prefiltered or prepared.plan.prefiltered):
            from .gpu.prefilter import PrefilteredCube

            self.prefiltered = self._own(
                PrefilteredCube(
                    self.ctx,
                    self.cube,
                    samples=want,
                    layout=layout,
                    split_sun=split,
                    seamless=env.seamless,
                )
            )
            self.info.prefilter_ms = self.prefiltered.build_ms
            self.descriptors.write_image(2, self.prefiltered.view, self.prefiltered.sampler)
        pre = self.prefiltered
        self.env_capture.write(box_uniforms(self.scene, pre.layout if pre is not None else None))
        if self.prefiltered is not self._lights_from:
            # Packing clusters the texels: only when the map (and so its sun) is new.
            pre = self.prefiltered
            self._set_lights(pre.sun_rows if pre is not None else np.zeros((0, 8)), 0)
            self._lights_from = pre

    def _set_objects(self, prepared: Prepared) -> None:
        """Build the objects' draws (and the prefiltered map once some material needs it),
        then record the frame."""
        from .gpu.commands import RecordedCommands
        from .gpu.frame import (
            FullScreenDraw,
            MeshDraw,
            ReadbackRecord,
            RenderPassRecord,
            describe,
            record_passes,
        )

        self._set_prefiltered(prepared)
        if self._probes:
            for d in self._probe_sets.values():  # they name the prefiltered map and lights
                self._parts.remove(d)
                d.destroy()
            self._probe_sets.clear()
            self._write_probe_captures()
            self._write_probe_uniforms()
        objects, meshes = [], []
        for i, p in enumerate(prepared.objects):
            vb, ib, count = self._mesh(prepared, p.mesh_key)
            meshes.append((vb, ib, count))
            pipeline = self._pipeline(p.program, p.constants, p.closed)
            own = None
            if i in self.plan.probes and not self._aov:  # reads its own dynamic cube map
                slot = self.plan.probes.index(i)
                own = self._probe_set(self.world_frame_buffer, self.plan.rounds - 1, slot)
            objects.append(MeshDraw(pipeline, vb, ib, count, p.push, own))
        draws: dict[str, tuple] = {"objects": tuple(objects), "skybox": ()}
        if self._skybox is not None and not self._aov:
            draws["skybox"] = (FullScreenDraw(self._skybox),)
        # no background: where no object covers, alpha 0 (a transparent PNG)
        clear = (
            (0.0, 0.0, 0.0, 0.0)
            if self._aov
            else (*self.scene.render.clear, 1.0 if self.scene.environment.background else 0.0)
        )
        ordered = tuple(d for name in self.plan.draw_order for d in draws[name])
        # a frame of heavy shading (mc with many samples) is drawn in bands of rows, one
        # submission each, so that no submission outlasts SUBMIT_WORK
        from .budget import frame_bands
        from .materials import MATERIAL_MODELS

        objs = self.scene.objects
        # a prefiltered pixel also sums the bright sources split off (at most one term a
        # light): a frame of many is banded too, so a signal is answered within a band
        lights = len(self.prefiltered.sun_rows) if self.prefiltered is not None else 0
        work = max(
            (
                MATERIAL_MODELS[o.material.model].work(o.material)
                + (lights if MATERIAL_MODELS[o.material.model].prefiltered else 0)
                for o in objs
            ),
            default=1,
        )
        bands = frame_bands(self.target.height, self.target.width * work)
        rows = [None] if len(bands) == 1 else bands
        frames = [
            [RenderPassRecord(self.target, clear, self.layout, self.descriptors, ordered, band)]
            for band in rows
        ]
        frames[-1].append(ReadbackRecord(self.target))
        self.info.notes = list(prepared.notes)
        split = getattr(self.prefiltered, "sun_split", None)
        if split is not None and split.left:
            self.info.notes.append(f"environment.prefilter = sun: {split.describe()}")
        self.info.passes = describe([p for f in frames for p in f])
        for old in self._frames + ([self._probe_frame] if self._probe_frame else []):
            self._parts.remove(old)
            old.destroy()
        self._probe_frame = None
        if self.plan.probes and not self._aov:
            probe_passes = self._probe_passes(prepared, meshes)
            self.info.passes = describe(probe_passes) + self.info.passes
            self._probe_frame = self._own(
                RecordedCommands(
                    self.ctx, "dynamic cube maps", lambda cb: record_passes(cb, probe_passes)
                )
            )
        self._frames = [
            self._own(
                RecordedCommands(self.ctx, f"frame band {i}", lambda cb, f=f: record_passes(cb, f))
            )
            for i, f in enumerate(frames)
        ]

    def set_materials(
        self,
        materials: list[Material] | Material,
        prefilter_samples: int | None = None,
        prefilter: str | None = None,
    ) -> None:
        """Give the objects new materials (one for all, or one each) without rebuilding
        the cube, meshes or target; pipelines of new models are built and cached. A new
        ``prefilter_samples`` rebuilds the prefiltered map."""
        objs = self.scene.objects
        mats = [materials] * len(objs) if isinstance(materials, Material) else list(materials)
        if len(mats) != len(objs):
            raise ValueError(f"{len(mats)} materials for {len(objs)} objects")
        self.scene = replace(
            self.scene,
            objects=tuple(replace(o, material=m) for o, m in zip(objs, mats, strict=True)),
        )
        if prefilter_samples is not None or prefilter is not None:
            env = self.scene.environment
            env = replace(
                env,
                prefilter_samples=prefilter_samples or env.prefilter_samples,
                prefilter=prefilter or env.prefilter,
            )
            self.scene = replace(self.scene, environment=env)
        prepared = prepare(
            self.scene,
            float_output=self.float_output,
            everything=self.everything,
            environment=self.prepared.environment,
            meshes=self.prepared.meshes,
        )
        if prepared.plan.cube_levels > self.cube.levels:
            why = next(i.why for i in prepared.plan.items if i.name.startswith("cube "))
            raise GpuError(
                f"the new materials need {prepared.plan.cube_levels} mip levels ({why}); "
                f"this renderer planned {self.cube.levels}: make it with everything=True"
            )
        self.prepared = prepared
        self._set_objects(prepared)

    def _mesh(self, prepared: Prepared, key: tuple) -> tuple[Any, Any, int]:
        """The mesh's vertex and index buffers, uploaded once."""
        from .gpu.commands import upload_buffer

        if key not in self._meshes:
            mesh = prepared.meshes[key]
            vb = self._own(
                upload_buffer(self.ctx, f"{mesh.name}-vertices", mesh.interleaved(), ("vertex",))
            )
            indices = np.ascontiguousarray(mesh.indices).tobytes()
            ib = self._own(upload_buffer(self.ctx, f"{mesh.name}-indices", indices, ("index",)))
            self._meshes[key] = (vb, ib, mesh.indices.size)
        return self._meshes[key]

    def _pipeline(
        self,
        program: str,
        constants: tuple[int, ...],
        cull_back: bool,
        target: Any = None,
        fragment: str | None = None,
    ) -> Any:
        """A pipeline for the main target, or for ``target`` (a probe's face target,
        always with depth); ``fragment`` another fragment stage than the program's own
        (bench_render's floor)."""
        from .gpu.pipelines import GraphicsKey, GraphicsPipeline, ShaderModule

        target = target or self.target
        depth = self.plan.depth if target is self.target else True
        mesh = program.startswith("reflect")
        # a layered target is drawn with the variants that route each instance to a layer
        program = f"{program}.layered" if target.layers > 1 else program
        key = GraphicsKey(
            vertex=f"{program}.vert",
            fragment=f"{fragment or program}.frag",
            constants=pipeline_constants(constants, target.samples),
            color_format=target.color_format,
            samples=target.samples,
            vertex_input=mesh,
            cull_back=cull_back,
            depth_test=depth,
            depth_write=depth and mesh,
        )
        if key not in self._pipelines:
            modules = {}
            for name in (key.vertex, key.fragment):
                mkey = ("module", name)
                if mkey not in self._pipelines:
                    self._pipelines[mkey] = self._own(ShaderModule(self.ctx, name))
                modules[name] = self._pipelines[mkey]
            self._pipelines[key] = self._own(
                GraphicsPipeline(self.ctx, key, self.layout, target.render_pass.handle, modules)
            )
        return self._pipelines[key]

    # -- per-pixel data -----------------------------------------------------------------
    def aovs(
        self, names: tuple[str, ...] = AOVS, camera: Camera | None = None
    ) -> dict[str, np.ndarray]:
        """Per-pixel data of the picture from ``camera``, as float32 arrays: ``alpha``
        (H, W) coverage, 1 inside an object, 0 where none covers; ``depth`` (H, W) view-
        space depth, inf where no object; ``normal`` (H, W, 3) world-space unit normal
        facing the eye, 0 where no object; ``object`` (H, W) the object's number in the
        scene, -1 where none (a mask per object: ``object == i``); ``direction`` (H, W, 3)
        the world-space reflected direction, 0 where no object. With multisampling the
        silhouettes' values are the resolved means divided by the coverage. Needs a renderer
        made with ``float_output=True``; the objects' materials are restored after."""
        bad = [n for n in names if n not in AOVS]
        if bad:
            raise SceneError(f"unknown AOV {', '.join(bad)}; known: {', '.join(AOVS)}")
        if not self.float_output:
            raise GpuError("AOVs need a renderer made with float_output=True")
        saved = [o.material for o in self.scene.objects]
        passes = {"depth": "depth", "alpha": "depth", "object": "depth"}
        passes.update(normal="normal", direction="direction")
        raw = {}
        self._aov = True
        try:
            for model in dict.fromkeys(passes[n] for n in names):
                self.set_materials(Material(model=model))
                raw[model] = self.render(camera).astype(np.float64)
        finally:
            self._aov = False
            self.set_materials(saved)
        cover = next(iter(raw.values()))[..., 3]  # every pass writes alpha 1: coverage
        inside = cover >= 0.5
        safe = np.where(cover > 0, cover, 1.0)
        out: dict[str, np.ndarray] = {}
        for n in names:
            if n == "alpha":
                out[n] = cover
            elif n == "depth":
                out[n] = np.where(inside, raw["depth"][..., 0] / safe, np.inf)
            elif n == "object":
                out[n] = np.where(inside, np.rint(raw["depth"][..., 1] / safe) - 1, -1)
            else:
                v = raw[n][..., :3]
                length = np.linalg.norm(v, axis=-1, keepdims=True)
                out[n] = np.where(inside[..., None], v / np.where(length > 0, length, 1), 0.0)
        return {k: v.astype(np.float32) for k, v in out.items()}

    # -- frames -------------------------------------------------------------------------
    def frame_uniforms(self, camera: Camera, turn: np.ndarray | None = None) -> bytes:
        """The Frame block for ``camera``: view, proj, inverse view, inverse proj, exposure
        and the environment's lookup (``turn``: a rotation of the world applied before it)."""
        return frame_uniforms(self.scene, camera, turn)

    def render(self, camera: Camera | None = None, turn: np.ndarray | None = None) -> np.ndarray:
        """Render one frame.

        Returns
        -------
        (height, width, 4) uint8 sRGB-encoded (the lecture's mode: unencoded), or float32
        linear and unclamped when ``float_output``. Row 0 is the top of the picture.
        """
        with self._lock:
            t0 = time.perf_counter()
            cam = camera or self.scene.camera
            self.frame_buffer.write(self.frame_uniforms(cam, turn))
            if self._probe_frame is not None:  # the maps are by world direction: no turn
                self.world_frame_buffer.write(frame_uniforms(self.scene, cam, world_maps=True))
            t1 = time.perf_counter()
            if self._probe_frame is not None:
                last = self._probe_turn
                if (turn is None) != (last is None) or (
                    turn is not None and not np.array_equal(turn, last)
                ):
                    self._write_probe_uniforms(turn)
                self._probe_frame.submit()
            for band in self._frames:
                band.submit()
            t2 = time.perf_counter()
            pixels = self.target.pixels()
        out = self._resolve(pixels)
        t3 = time.perf_counter()
        self.times = FrameTimes(
            uniforms_ms=(t1 - t0) * 1e3,
            gpu_ms=(t2 - t1) * 1e3,
            readback_ms=(t3 - t2) * 1e3,
            total_ms=(t3 - t0) * 1e3,
        )
        return out.view(Picture)

    def _resolve(self, pixels: np.ndarray) -> np.ndarray:
        """A supersampled frame averaged down to the output size, in linear light, and
        encoded as the target would have (sRGB 8-bit, or UNORM in the lecture's mode)."""
        k = self.scene.render.supersample
        if k == 1:
            return pixels
        h, w = self.scene.render.height, self.scene.render.width
        mean = pixels.reshape(h, k, w, k, 4).mean(axis=(1, 3), dtype=np.float64)
        if self.float_output:
            return mean.astype(np.float32)
        if self.prepared.lecture:
            return np.round(np.clip(mean, 0, 1) * 255).astype(np.uint8)
        from .colour import to_srgb8

        return to_srgb8(mean)

    def turntable(
        self, frames: int, degrees: float = 360.0, spin: bool = False
    ) -> Iterator[np.ndarray]:
        """``frames`` renders with the camera orbiting ``degrees`` about its target's up
        axis; with ``spin`` the objects turn instead, before a still camera and a still
        environment (the camera orbits and the environment turns with it)."""
        from .transforms import rotation

        cam = self.scene.camera
        for i in range(frames):
            angle = degrees * i / frames
            eye = orbit(cam.eye, cam.target, cam.up, angle)
            turn = rotation(cam.up, -angle) if spin else None
            yield self.render(replace(cam, eye=tuple(eye)), turn)

    # -- teardown -----------------------------------------------------------------------
    def close(self) -> None:
        """Destroy everything this renderer made (and its context, if it made it)."""
        if getattr(self, "ctx", None) is None:
            return
        self.ctx.wait_idle()
        for part in reversed(self._parts):
            part.destroy()
        self._parts.clear()
        self._pipelines.clear()
        self._meshes.clear()
        if self._own_context:
            self.ctx.close()
        self.ctx = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render(scene: Scene, **options: Any) -> np.ndarray:
    """Render ``scene`` once and return the pixels (see `Renderer.render`; ``options`` are
    `Renderer`'s).

    Calls without a ``context`` share one device per (``device``, ``validation``) for the
    whole process (`vkenv.gpu.shared_context`, closed at exit), so repeated renders do not
    grow memory. Under validation, any message the layer reports raises `ValidationError`
    with the messages (and the pixels in its ``result``).
    """
    from .errors import ValidationError
    from .gpu import shared_context

    ctx = options.pop("context", None)
    if ctx is None:
        ctx = shared_context(options.pop("device", None), options.pop("validation", None))
    start = len(ctx.messages)
    with Renderer(scene, context=ctx, **options) as r:
        pixels = r.render()
    new = ctx.messages[start:]
    if new:
        del ctx.messages[start:]
        raise ValidationError(new, pixels)
    return pixels
