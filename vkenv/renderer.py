"""The renderer: a facade over the prepared scene and the frame built from it.

Scene -> `prepare` (host data, formats, the plan with its passes) -> `vkenv.framegraph.Frame`
(the kept passes built on the device in the plan's order, recorded once) -> per frame:
the camera's blocks, submit, readback -> numpy array. No Vulkan call is made here, and
nothing here decides what the plan has decided.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from .aovs import AOVS, decode_aovs
from .convergence import Converged, Watch, classes_of, object_names, watched
from .errors import GpuError
from .materials import Material
from .pictures import (
    FrameTimes,
    Picture,
    RenderInfo,
    decode_surfaces,
    describe_build,
    picture_of,
)
from .prepare import Prepared, prepare, with_materials
from .progress import progress
from .scene import Camera, Scene
from .transforms import orbit
from .uniforms import frame_uniforms

__all__ = ["AOVS", "FrameTimes", "Picture", "RenderInfo", "Renderer"]


class Renderer:
    """Renders one scene, many times: its passes (`vkenv.passes`) are built once on the
    device by a `vkenv.framegraph.Frame` and recorded; a frame writes the camera's blocks,
    submits and reads back.

    Parameters
    ----------
    scene : the validated scene.
    device : index or part of a device name (see `vkenv devices`); None picks a real GPU
        where there is one, else lavapipe (`vkenv.gpu.devices`).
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
    surfaces : every frame also keeps what the raster sees at each pixel (a G-buffer,
        `vkenv.passes.gbuffer`) and reads it back: `surfaces` gives it.

    One frame at a time: calls from several threads wait for each other.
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
        surfaces: bool = False,
    ):
        self._lock = threading.Lock()  # one frame at a time through this renderer
        if prepared is None:
            prepared = prepare(scene, float_output=float_output, everything=everything,
                               source=environment, surfaces=surfaces)  # fmt: skip
        self.prepared = prepared
        from .gpu import Context

        self._own_context = context is None
        self.ctx = context if context is not None else Context(device, validation=validation)
        self.info = RenderInfo(device=self.ctx.info.name)
        self.times = FrameTimes()
        self._frame: Any = None
        self._surfaces: np.ndarray | None = None  # the last frame's, where read back
        # where the last still that stops early stopped (render.target_error, time_limit)
        self.converged: Converged | None = None
        try:
            from .framegraph import Frame  # the device side: imported when a renderer is made

            self._frame = Frame(self.ctx, prepared, self.info)
            self._frame.commands()
        except BaseException:
            self.close()
            raise
        describe_build(self.info, self.prepared, self._frame.res.peek)

    # -- what was prepared and built ----------------------------------------------------
    @property
    def scene(self) -> Scene:
        return self.prepared.scene

    @property
    def plan(self) -> Any:
        """The plan of the materials the renderer draws now (`vkenv.plan.Plan`)."""
        return self.prepared.plan

    @property
    def float_output(self) -> bool:
        return self.prepared.float_output

    @property
    def tonemap(self) -> str:
        return self.prepared.tonemap

    @property
    def env_hdr(self) -> bool:
        return self.prepared.environment.hdr

    @property
    def cube(self) -> Any:
        """The environment's cube map on the device."""
        return self._frame.res.peek("environment")

    @property
    def prefiltered(self) -> Any:
        """The GGX-prefiltered map on the device, or None."""
        return self._frame.res.peek("prefiltered")

    @property
    def probes(self) -> list[list[Any]]:
        """The dynamic cube maps on the device, per set (rounds take turns), per object."""
        maps = self._frame.res.peek("probe-maps")
        return maps.cubes if maps is not None else []

    def __repr__(self) -> str:
        r = self.scene.render
        return (
            f"<Renderer {self.scene.name!r} {r.width}x{r.height} on {self.info.device}: "
            f"{' -> '.join(p.name for p in self.plan.passes)}>"
        )

    # -- materials ----------------------------------------------------------------------
    def set_materials(
        self,
        materials: list[Material] | Material,
        prefilter_samples: int | None = None,
        prefilter: str | None = None,
    ) -> None:
        """Give the objects new materials (one for all, or one each) without rebuilding
        the cube, meshes or target; pipelines of new models are built and cached. A new
        ``prefilter_samples`` rebuilds the prefiltered map. Materials that need more than
        this renderer built (more mip levels, other passes, other traced objects) are
        refused (`vkenv.prepare.check_same_frame`)."""
        levels = self.cube.levels
        new = with_materials(self.prepared, materials, prefilter_samples, prefilter, levels)
        with self._lock:
            self.prepared = new
            self._frame.update(new)
            self._frame.commands()
            describe_build(self.info, self.prepared, self._frame.res.peek)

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
        made with ``float_output=True``."""
        from .aovs import aov_models

        models = aov_models(names)
        if not self.float_output:
            raise GpuError("AOVs need a renderer made with float_output=True")
        raw = {m: self._render(camera, None, m).astype(np.float64) for m in models}
        return decode_aovs(raw, names)

    def surfaces(self, camera: Camera | None = None) -> dict[str, np.ndarray]:
        """What the raster sees at each pixel of a frame from ``camera``, one sample a
        pixel at the target's size (`vkenv.pictures.decode_surfaces` says what each array
        holds). Needs a renderer made with ``surfaces=True``."""
        if not self.prepared.surfaces:
            raise GpuError("surfaces need a renderer made with surfaces=True")
        self.render(camera)
        return decode_surfaces(self._surfaces, self.prepared)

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
        picture = self._render(camera, turn, None).view(Picture)
        picture.tonemap = self.prepared.display_tonemap  # shown (Jupyter) as a PNG would be
        return picture

    def _render(self, camera: Camera | None, turn: np.ndarray | None, aov: str | None) -> Any:
        # traced reflections: render.accumulate passes, each with new samples, averaged
        # and each pass's paths drawn in chunks (vkenv.trace.trace_chunks) that number
        # their samples on from the one before: pass q is chunk q % chunks of pass q // chunks;
        # the device sums them (vkenv.passes.accumulate), the host reads the sum once
        # (and, where the still stops by an estimate or a clock, each pass: vkenv.convergence)
        chunks = self.prepared.trace_chunks if aov is None else 1
        accumulate = self.scene.render.accumulate if aov is None else 1
        passes = accumulate * chunks
        spent = [0.0, 0.0, 0.0]  # writing the blocks, the GPU, reading back
        watching = aov is None and passes > 1 and watched(self.scene.render)
        watch, stop, done = None, None, passes
        with self._lock:
            frame = self._frame
            frame.see_from(camera or self.scene.camera)
            with progress(passes, "accumulate", unit="pass") as bar:
                for k in range(passes):
                    frame.sample_pass = k if passes > 1 else None
                    frame.jitter_pass = k // chunks if accumulate > 1 else None
                    self._one_pass(frame, camera, turn, aov, spent)
                    bar.update(1)
                    if passes == 1:
                        t = time.perf_counter()
                        pixels = frame.target.pixels()
                        spent[2] += time.perf_counter() - t
                    elif watching:
                        watch = watch or self._watch(frame)
                        stop = self._watched_pass(watch, frame, k, chunks)
                        if stop is not None:
                            done = k + 1
                            break
            frame.sample_pass = None
            read = frame.res.peek("gbuffer-readback")
            if read is not None and aov is None:
                self._surfaces = read.buffer.read(np.float32, read.size // 4)
            t3 = time.perf_counter()
            if passes > 1:
                total = frame.res.peek("accumulated")
                pixels = total.mean(done, frame.target.height, frame.target.width)
        if watch is not None:
            self.converged = watch.result(done // chunks, stop or "most passes")
        out = picture_of(self.prepared, pixels)
        spent[2] += time.perf_counter() - t3
        self.times = FrameTimes(
            uniforms_ms=spent[0] * 1e3,
            gpu_ms=spent[1] * 1e3,
            readback_ms=spent[2] * 1e3,
            total_ms=sum(spent) * 1e3,
        )
        return out

    def _one_pass(self, frame: Any, camera: Camera | None, turn: Any, aov: str | None,
                  spent: list[float]) -> None:  # fmt: skip
        t0 = time.perf_counter()
        frame.per_frame(camera or self.scene.camera, turn, aov)
        t1 = time.perf_counter()
        took = []
        for commands in frame.commands(aov):
            t = time.perf_counter()
            commands.submit()
            took.append(time.perf_counter() - t)
        frame.retime(aov, took)
        spent[0] += t1 - t0
        spent[1] += time.perf_counter() - t1

    def _watch(self, frame: Any) -> Watch:
        """The halves of a still that stops early, its classes from the first pass's
        surfaces (the raster's own: one sample a pixel, at the target's size)."""
        read = frame.res.peek("gbuffer-readback")
        shown = decode_surfaces(read.buffer.read(np.float32, read.size // 4), self.prepared)
        names = object_names(self.scene.objects)
        classes = classes_of(shown["object"], self.prepared.traced.traced, names)
        r = self.scene.render
        return Watch(r.target_error, r.time_limit, classes)

    def _watched_pass(self, watch: Watch, frame: Any, k: int, chunks: int) -> str | None:
        """Pass ``k``'s picture into its half; after a whole accumulated pass, why to stop
        (None: go on)."""
        watch.add(frame.target.pixels(), k // chunks)
        if k % chunks != chunks - 1:
            return None
        return watch.stop(k // chunks + 1)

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
        if self._frame is not None:
            self._frame.destroy()
        if self._own_context:
            self.ctx.close()
        self.ctx = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
