"""The renderer: the one place that knows both the scene and the GPU.

Scene -> host data (environment faces, meshes, packed uniforms) -> GPU resources, built
once -> per frame: uniforms, one recorded pass, readback -> numpy array.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .environment import CubeFaces, load_environment
from .errors import GpuError
from .materials import Material
from .plan import make_plan, needed_levels
from .prepare import (
    PreparedObject,
    frame_matrices,
    load_mesh,
    lod_notes,
    prepare_objects,
    resolve_tonemap,
)
from .scene import Camera, Scene
from .transforms import orbit, to_std140

# Mirrors shaders/glsl/frame.glsl and reflect.frag: set 0 binding 0 the Frame block,
# binding 1 the environment cube, binding 2 the GGX-prefiltered cube (or the environment).
FRAME_BINDINGS = (
    (0, "uniform", ("vert", "frag")),
    (1, "sampler", ("vert", "frag")),
    (2, "sampler", ("frag",)),
)
FRAME_BYTES = 4 * 64 + 16
# Mirrors the Object push-constant block of reflect.vert / reflect.frag.
OBJECT_PUSH_BYTES = 64 + 16 + 16
TONEMAP_CODES = {"none": 0, "reinhard": 1, "aces": 2, "linear": 3}


@dataclass
class FrameTimes:
    """Where one frame's wall time went, in milliseconds."""

    uniforms_ms: float = 0.0
    gpu_ms: float = 0.0
    readback_ms: float = 0.0
    total_ms: float = 0.0


@dataclass
class _Draw:
    mesh_key: tuple
    push: bytes
    pipeline: Any


@dataclass
class RenderInfo:
    """What the renderer built and decided, for reports and `vkenv plan`-style output."""

    device: str = ""
    cube: str = ""
    target: str = ""
    tonemap: str = ""
    prefilter_ms: float | None = None
    notes: list[str] = field(default_factory=list)


class Renderer:
    """Renders one scene, many times: pipelines, meshes and the cube map are built once.

    Parameters
    ----------
    scene : the validated scene.
    device : index or part of a device name (see `vkenv devices`); None picks lavapipe.
    validation : run under the Khronos validation layer (messages in ``context.messages``).
    float_output : render linear, unclamped float32 (for EXR/.npy) instead of sRGB 8-bit.
    context : an existing `vkenv.gpu.Context` to share (it is then not closed here).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        device: int | str | None = None,
        validation: bool = False,
        float_output: bool = False,
        context: Any = None,
        everything: bool = False,
    ):
        from .gpu import Context

        self.scene = scene
        self.float_output, self.everything = float_output, everything
        self._own_context = context is None
        self.ctx = context if context is not None else Context(device, validation=validation)
        self._parts: list[Any] = []
        self._pipelines: dict[Any, Any] = {}
        self._meshes: dict[tuple, tuple[Any, Any, int]] = {}
        self._mesh_notes: list[str] = []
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

    def _build(self) -> None:
        from .gpu.cube import CubeMap
        from .gpu.pipelines import DescriptorSet, DescriptorSetLayout, PipelineLayout
        from .gpu.resources import Buffer
        from .gpu.target import RenderTarget

        sc, ctx = self.scene, self.ctx
        r = sc.render
        limit = ctx.limits.maxImageDimension2D
        if max(r.width, r.height) > limit:
            raise GpuError(f"image size {r.width}x{r.height} exceeds the device's limit {limit}")
        # Colour (MSAA and resolved), depth, readback: refused before any allocation.
        texel = 16 if self.float_output else 4
        need = r.width * r.height * (texel * (r.samples + 2) + 4 * r.samples)
        if need > ctx.largest_heap() // 2:
            raise GpuError(
                f"a {r.width}x{r.height} target with {r.samples} samples needs "
                f"{need / 2**20:.0f} MiB; the device's largest memory heap is "
                f"{ctx.largest_heap() / 2**20:.0f} MiB (vkenv uses at most half)"
            )
        lecture = r.color == "lecture"
        env = load_environment(sc.environment.source, sc.base_dir, sc.environment.size)
        self.env_hdr, self.env_name = env.hdr, env.name
        self.plan = make_plan(
            sc,
            source_size=env.size if isinstance(env, CubeFaces) else sc.environment.size,
            hdr=env.hdr,
            equirect=not isinstance(env, CubeFaces),
            float_output=self.float_output,
            everything=self.everything,
        )
        self.cube = self._own(
            CubeMap(
                ctx,
                env,
                size=sc.environment.size,
                seamless=sc.environment.seamless,
                lecture=lecture,
                levels=self.plan.cube_levels,
                base_level=self.plan.base_level,
            )
        )
        self.tonemap = resolve_tonemap(sc, env.hdr, self.float_output)
        color = "rgba32f" if self.float_output else ("rgba8" if lecture else "rgba8-srgb")
        self._check_samples(r.samples)
        self.target = self._own(
            RenderTarget(ctx, r.width, r.height, color, r.samples, depth=self.plan.depth)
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
        self._skybox = self._pipeline("skybox", 0, False) if sc.environment.background else None
        self._frame = None
        self._set_objects(sc)
        self.info.cube = repr(self.cube)
        self.info.target = f"{r.width}x{r.height} {color} samples={r.samples}"
        self.info.tonemap = self.tonemap

    def _set_objects(self, scene: Scene) -> None:
        """Prepare the objects' draws (and the prefiltered map once some material needs it),
        then record the frame."""
        from .gpu.commands import RecordedCommands

        want = scene.environment.prefilter_samples
        split = scene.environment.prefilter == "sun"
        if self.prefiltered is not None and (
            self.prefiltered.samples != want or self.prefiltered.split_sun != split
        ):
            self._parts.remove(self.prefiltered)
            self.prefiltered.destroy()
            self.prefiltered = None
            self.descriptors.write_image(2, self.cube.view, self.cube.sampler)
        if self.prefiltered is None and (
            self.plan.prefiltered or any(o.material.model == "prefiltered" for o in scene.objects)
        ):
            from .gpu.prefilter import PrefilteredCube

            self.prefiltered = self._own(
                PrefilteredCube(self.ctx, self.cube, samples=want, split_sun=split)
            )
            self.info.prefilter_ms = self.prefiltered.build_ms
            self.descriptors.write_image(2, self.prefiltered.view, self.prefiltered.sampler)
        self._draws = [self._prepare(p) for p in prepare_objects(scene)]
        self.info.notes = (
            self.cube.sanitized.notes(self.env_name)
            + self._mesh_notes
            + lod_notes(scene, self.cube.full_levels)
        )
        if self._frame is not None:
            self._parts.remove(self._frame)
            self._frame.destroy()
        self._frame = self._own(RecordedCommands(self.ctx, "frame", self._record_frame))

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
        need, why = needed_levels(self.scene, self.cube.size)
        if need > self.cube.levels:
            raise GpuError(
                f"the new materials need {need} mip levels ({why}); this renderer "
                f"planned {self.cube.levels}: make it with everything=True"
            )
        self._set_objects(self.scene)

    def _check_samples(self, samples: int) -> None:
        lim = self.ctx.limits
        allowed = lim.framebufferColorSampleCounts & lim.framebufferDepthSampleCounts
        if not allowed & samples:
            ok = [s for s in (1, 2, 4, 8) if allowed & s]
            raise GpuError(
                f"render.samples = {samples} is not supported by {self.ctx.info.name}; "
                f"it supports {ok}"
            )

    def _prepare(self, p: PreparedObject) -> _Draw:
        if p.mesh_key not in self._meshes:
            self._meshes[p.mesh_key] = self._upload_mesh(p.mesh_key)
        mat = p.obj.material
        push = (
            to_std140(p.model)
            + np.array([*mat.kr, mat.roughness, mat.lod, 0, 0, 0], np.float32).tobytes()
        )
        pipeline = self._pipeline(
            "reflect",
            mat.model_index,
            p.closed,
            (mat.samples, int(mat.filtered)) if mat.model == "mc" else (),
        )
        return _Draw(p.mesh_key, push, pipeline)

    def _upload_mesh(self, key: tuple) -> tuple[Any, Any, int]:
        from .gpu.commands import upload_buffer

        mesh = load_mesh(key)
        self._mesh_notes += list(mesh.notes)
        vb = self._own(
            upload_buffer(self.ctx, f"{mesh.name}-vertices", mesh.interleaved(), ("vertex",))
        )
        ib = self._own(
            upload_buffer(
                self.ctx,
                f"{mesh.name}-indices",
                np.ascontiguousarray(mesh.indices).tobytes(),
                ("index",),
            )
        )
        return vb, ib, mesh.indices.size

    def _pipeline(
        self, program: str, material: int, cull_back: bool, extra: tuple[int, ...] = ()
    ) -> Any:
        from .gpu.pipelines import GraphicsKey, GraphicsPipeline, ShaderModule

        key = GraphicsKey(
            vertex=f"{program}.vert",
            fragment=f"{program}.frag",
            constants=(material, TONEMAP_CODES[self.tonemap], *extra),
            color_format=self.target.color_format,
            samples=self.target.samples,
            vertex_input=program == "reflect",
            cull_back=cull_back,
            depth_test=self.plan.depth,
            depth_write=self.plan.depth and program == "reflect",
        )
        if key not in self._pipelines:
            modules = {}
            for name in (key.vertex, key.fragment):
                mkey = ("module", name)
                if mkey not in self._pipelines:
                    self._pipelines[mkey] = self._own(ShaderModule(self.ctx, name))
                modules[name] = self._pipelines[mkey]
            self._pipelines[key] = self._own(
                GraphicsPipeline(
                    self.ctx, key, self.layout, self.target.render_pass.handle, modules
                )
            )
        return self._pipelines[key]

    # -- frames -------------------------------------------------------------------------
    def frame_uniforms(self, camera: Camera) -> bytes:
        """The Frame block for ``camera``: view, proj, inverse view, inverse proj, exposure."""
        m = frame_matrices(self.scene, camera)
        exposure = np.array([self.scene.render.exposure, 0, 0, 0], np.float32).tobytes()
        return to_std140(m.view, m.proj, m.inv_view, m.inv_proj) + exposure

    def _record_frame(self, cb: Any) -> None:
        """The whole frame, recorded once: only the Frame uniforms change between frames."""
        from .gpu.resources import host_bytes
        from .gpu.vk import vk

        target, layout = self.target, self.layout
        target.begin(cb, self.scene.render.clear)
        sets = [self.descriptors.set]
        vk.vkCmdBindDescriptorSets(
            cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, layout.handle, 0, 1, sets, 0, None
        )
        if self._skybox is not None and not self.plan.depth:
            # No depth buffer: the background first, the one convex object over it.
            vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, self._skybox.handle)
            vk.vkCmdDraw(cb, 3, 1, 0, 0)
        bound = None
        for d in self._draws:
            if d.pipeline is not bound:
                vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, d.pipeline.handle)
                bound = d.pipeline
            vb, ib, count = self._meshes[d.mesh_key]
            vk.vkCmdPushConstants(
                cb, layout.handle, layout.push_stages, 0, len(d.push), host_bytes(d.push)
            )
            buffers, offsets = [vb.handle], [0]
            vk.vkCmdBindVertexBuffers(cb, 0, 1, buffers, offsets)
            vk.vkCmdBindIndexBuffer(cb, ib.handle, 0, vk.VK_INDEX_TYPE_UINT32)
            vk.vkCmdDrawIndexed(cb, count, 1, 0, 0, 0)
        if self._skybox is not None and self.plan.depth:
            # Drawn last: depth-tested against the cleared far plane, it shades only the
            # pixels no object covers.
            vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, self._skybox.handle)
            vk.vkCmdDraw(cb, 3, 1, 0, 0)
        target.end(cb)

    def render(self, camera: Camera | None = None) -> np.ndarray:
        """Render one frame.

        Returns
        -------
        (height, width, 4) uint8 sRGB-encoded (the lecture's mode: unencoded), or float32
        linear and unclamped when ``float_output``. Row 0 is the top of the picture.
        """
        t0 = time.perf_counter()
        self.frame_buffer.write(self.frame_uniforms(camera or self.scene.camera))
        t1 = time.perf_counter()
        self._frame.submit()
        t2 = time.perf_counter()
        out = self.target.pixels()
        t3 = time.perf_counter()
        self.times = FrameTimes(
            uniforms_ms=(t1 - t0) * 1e3,
            gpu_ms=(t2 - t1) * 1e3,
            readback_ms=(t3 - t2) * 1e3,
            total_ms=(t3 - t0) * 1e3,
        )
        return out

    def turntable(self, frames: int, degrees: float = 360.0) -> Iterator[np.ndarray]:
        """``frames`` renders with the camera orbiting ``degrees`` about its target's up axis."""
        cam = self.scene.camera
        for i in range(frames):
            eye = orbit(cam.eye, cam.target, cam.up, degrees * i / frames)
            yield self.render(replace(cam, eye=tuple(eye)))

    # -- teardown -----------------------------------------------------------------------
    def close(self) -> None:
        """Destroy everything this renderer made (and its context, if it made it)."""
        if getattr(self, "ctx", None) is None:
            return
        from .gpu.vk import vk

        vk.vkDeviceWaitIdle(self.ctx.device)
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
    """Render ``scene`` once and return the pixels (see `Renderer.render`)."""
    with Renderer(scene, **options) as r:
        return r.render()
