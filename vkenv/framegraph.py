"""The frame on the device: the plan's kept passes (`vkenv.passes`) built in the plan's
order, each reaching the frame's resources only as it declared them (`Resources`), the
host buffers they write allocated from the plan's descriptions, their records recorded
into command buffers with the uses of what they read brought about before each
(`vkenv.frameuses`; the barriers are `vkenv.gpu.sync`'s), and what passes share:
the frame's set-0 interface (shaders/glsl/frame.glsl), descriptor sets, pipelines (of
`vkenv.variants` variants) and meshes, each made once and kept.

Nothing here decides: the passes, their order, the constants and sizes are the
`Prepared` record's.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from . import budget
from .budget import frame_tiles
from .frameuses import allocate, entering
from .gpu.commands import RecordedCommands, upload_buffer
from .gpu.frame import RenderPassRecord, describe, record_passes
from .gpu.pipelines import (
    DescriptorSet,
    DescriptorSetLayout,
    GraphicsKey,
    GraphicsPipeline,
    PipelineLayout,
    ShaderModule,
)
from .gpu.sync import recording
from .passes import Pass
from .passes.base import Resources, cull
from .passes.surfaces import SURFACE_BINDINGS
from .records import Prepared
from .uniforms import CAPTURE_BYTES, OBJECT_PUSH_BYTES, ShaderConstants
from .variants import Variant

# frame.glsl's set 0, which every graphics pass reads: binding 0 the Frame block, 1 the
# environment cube (or a dynamic map), 2 the GGX-prefiltered cube (or the environment),
# 3 the light list (shaders/glsl/lights.glsl), 4 the Capture block (where the set's maps
# were captured, their prefiltered levels), 5 the objects' material records
# (shaders/glsl/material_records.glsl).
FRAME_BINDINGS = (
    (0, "uniform", ("vert", "frag", "comp")),  # the compute pass tracing from the surfaces
    (1, "sampler", ("vert", "frag", "comp")),  # binds the frame's set too
    (2, "sampler", ("frag",)),
    (3, "storage-buffer", ("frag",)),
    (4, "uniform", ("vert", "frag", "comp")),
    (5, "storage-buffer", ("frag",)),
)


class Frame:
    """Builds ``prepared``'s kept passes on ``ctx`` and records them. ``res`` holds the
    passes' resources by name (`vkenv.passes.base.Resources`: a pass reaches what it
    declared); ``info`` (a `vkenv.pictures.RenderInfo`) gets the recorded passes. Not
    thread-safe: the renderer holds its lock around it."""

    def __init__(self, ctx: Any, prepared: Prepared, info: Any):
        self.ctx, self.prepared, self.info = ctx, prepared, info
        self.parts: list[Any] = []
        self.res = Resources()  # reached by the pass running, as it declared
        self.target: Any = None
        # the prefiltered map whose sources are written, and the buffer they are in
        self.lights_from: tuple[Any, Any] | None = None
        # the buffer the environment light's table is written in (`LightTablePass`)
        self.light_table_in: Any = None
        self._pipelines: dict[Any, Any] = {}
        self._meshes: dict[tuple, tuple[Any, Any, int]] = {}
        self._surfaces: dict[tuple, Any] = {}  # the pbr model's second vertex buffers
        self._sets: dict[tuple, Any] = {}
        self._frames: dict[str | None, list[Any]] = {}  # recorded: picture (None), AOVs
        self._aov_passes: dict[str, list[Pass]] = {}  # each AOV's frame passes
        self._layout: Any = None
        self.uncull: frozenset[int] = frozenset()  # closed objects the eye may be inside
        # the bands each recording drew, and those joined from what they took (`retime`)
        self._bands: dict[str | None, list[tuple[int, int, int, int]]] = {}
        self._merged: dict[str | None, list[tuple[int, int, int, int]]] = {}
        self._bounds: list[tuple[np.ndarray, float]] | None = None
        # which of render.accumulate passes is drawn (None: a picture not accumulated)
        self.sample_pass: int | None = None
        # which of render.accumulate passes it is, for the pixel's jitter (chunks of one
        # pass's paths share it)
        self.jitter_pass: int | None = None
        by_name = {p.name: p for p in prepared.passes}
        self.passes: list[Pass] = [by_name[p.name] for p in prepared.plan.passes]
        try:
            self._build()
        except BaseException:
            self.destroy()  # nothing it made outlives a failed build
            raise

    def _build(self) -> None:
        for p in self.passes:
            p.check(self)
        ctx = self.ctx
        self.set_layout = self.own(DescriptorSetLayout(ctx, "frame-set", FRAME_BINDINGS))
        self.surface_layout = self.own(DescriptorSetLayout(ctx, "surface-set", SURFACE_BINDINGS))
        for p in self.passes:
            with self.running(p, check=True):
                allocate(self, p)
                p.build(self)
        self._rebind()

    def running(self, p: Pass, check: bool = False) -> Any:
        """While pass ``p`` runs: it reaches `res` as it declared (``check``: what it
        makes is checked against the plan's description)."""
        return self.res.running(p, self.prepared, check)

    @property
    def layout(self) -> Any:
        """The graphics passes' pipeline layout: set 0 (`FRAME_BINDINGS`), set 1 where
        rays are traced (what they hit: `vkenv.passes.trace`; else an empty one), set 2
        the pbr model's (`vkenv.passes.surfaces`), made once the passes that make set 1's
        layout are built."""
        if self._layout is None:
            rays = self.res.peek("scene-rays")  # the frame's one layout: not a pass's
            if rays is not None:
                middle = rays.set_layout
            else:
                middle = self.own(DescriptorSetLayout(self.ctx, "no-rays-set", ()))
            sets = (self.set_layout, middle, self.surface_layout)
            self._layout = self.own(
                PipelineLayout(
                    self.ctx, "reflect-layout", sets, OBJECT_PUSH_BYTES, ("vert", "frag")
                )
            )
        return self._layout

    # -- ownership ----------------------------------------------------------------------
    def see_from(self, camera: Any) -> None:
        """Draw whole (no back face culled) every closed object the eye of ``camera`` may
        be inside (within its bounding sphere): seen from inside, a closed surface shows
        only back faces. The recorded frames are made again when this changes which
        objects are culled; an object stays drawn whole once it has been."""
        eye = np.asarray(camera.eye, np.float64)
        if self._bounds is None:
            self._bounds = []
            for p in self.prepared.objects:
                pos = np.asarray(self.prepared.meshes[p.mesh_key].positions, np.float64)
                world = pos @ p.model[:3, :3].T + p.model[:3, 3]
                lo, hi = world.min(0), world.max(0)
                centre = (lo + hi) / 2
                self._bounds.append((centre, float(np.linalg.norm(world - centre, axis=1).max())))
        inside = {
            i
            for i, (c, r) in enumerate(self._bounds)
            if self.prepared.objects[i].closed and np.linalg.norm(eye - c) < r
        }
        if inside - self.uncull:
            self.uncull = frozenset(self.uncull | inside)
            for frames in self._frames.values():
                for f in frames:
                    self.drop(f)
            self._frames.clear()

    def culls(self, index: int) -> bool:
        """Whether object ``index``'s back faces are culled (`see_from`)."""
        return self.prepared.objects[index].closed and index not in self.uncull

    def own(self, obj: Any) -> Any:
        self.parts.append(obj)
        return obj

    def drop(self, obj: Any) -> None:
        self.parts.remove(obj)
        obj.destroy()

    def destroy(self) -> None:
        for part in reversed(self.parts):
            part.destroy()
        self.parts.clear()
        self._layout = None
        self._pipelines.clear()
        self._meshes.clear()
        self._surfaces.clear()
        self._sets.clear()
        self._frames.clear()

    # -- shared objects -----------------------------------------------------------------
    def surface(self, key: tuple) -> Any:
        """The mesh's second vertex buffer (uv and tangent: `Mesh.surface_attributes`),
        uploaded once, for the pbr model."""
        if key not in self._surfaces:
            mesh = self.prepared.meshes[key]
            data = mesh.surface_attributes()
            buf = self.own(upload_buffer(self.ctx, f"{mesh.name}-surface", data, ("vertex",)))
            self._surfaces[key] = buf
        return self._surfaces[key]

    def mesh(self, key: tuple) -> tuple[Any, Any, int]:
        """The mesh's vertex and index buffers, uploaded once."""
        if key not in self._meshes:
            mesh = self.prepared.meshes[key]
            vb = self.own(
                upload_buffer(self.ctx, f"{mesh.name}-vertices", mesh.interleaved(), ("vertex",))
            )
            indices = np.ascontiguousarray(mesh.indices).tobytes()
            ib = self.own(upload_buffer(self.ctx, f"{mesh.name}-indices", indices, ("index",)))
            self._meshes[key] = (vb, ib, mesh.indices.size)
        return self._meshes[key]

    def pipeline(
        self,
        variant: Variant,
        constants: ShaderConstants,
        cull_back: bool,
        target: Any = None,
        fragment: Variant | None = None,
        clockwise: bool = False,
    ) -> Any:
        """A pipeline of ``variant`` (`vkenv.variants`) for the picture's target, or for
        ``target`` (a probe's face target, the surfaces': always with depth); ``fragment``
        another variant's fragment stage (the surfaces' after reflect's vertex stage);
        ``clockwise``: its front faces are wound clockwise (a mirrored object:
        `PreparedObject.mirrored`)."""
        target = target or self.target
        depth = self.prepared.plan.depth if target is self.target else True
        # a six-face target is drawn with the variants that read each view's camera: of a
        # multiview pass, or routing each instance to a layer
        views = ("multiview" if target.multiview else "layered") if target.layers > 1 else "one"
        vertex, fragment = variant.but(views=views), (fragment or variant).but(views=views)
        mesh = vertex.vertex_input
        key = GraphicsKey(
            vertex=vertex.stage("vert"),
            fragment=fragment.stage("frag"),
            constants=tuple(constants.for_target(target.samples, target.encoded).compiled()),
            color_format=target.color_format,
            samples=target.samples,
            vertex_input=mesh,
            surface=vertex.surface_input,
            cull_back=cull_back,
            depth_test=depth,
            depth_write=depth and mesh,
            outputs=target.outputs,
            clockwise=clockwise,
        )
        if key not in self._pipelines:
            modules = {}
            for name in (key.vertex, key.fragment):
                mkey = ("module", name)
                if mkey not in self._pipelines:
                    self._pipelines[mkey] = self.own(ShaderModule(self.ctx, name))
                modules[name] = self._pipelines[mkey]
            self._pipelines[key] = self.own(
                GraphicsPipeline(self.ctx, key, self.layout, target.render_pass.handle, modules)
            )
        return self._pipelines[key]

    def descriptor_set(
        self, uniforms: Any, cube: Any, capture: Any, pre: Any = None, light_list: Any = None
    ) -> Any:
        """The set reading the Frame block ``uniforms`` and the cube ``cube`` (a dynamic
        map, or the environment) captured as ``capture`` says, with ``pre`` its
        prefiltered levels (None: the environment's prefiltered map, or the environment)
        and ``light_list`` (None: the environment's), made once and kept."""
        key = (id(uniforms), id(cube), id(capture), id(pre), id(light_list))
        if key not in self._sets:
            d = self.own(DescriptorSet(self.ctx, "frame-descriptors", self.set_layout))
            d.write_uniform(0, uniforms, uniforms.size)
            d.write_image(1, cube.view, cube.sampler)
            filtered = pre or self.res.get("prefiltered") or self.res["environment"]
            d.write_image(2, filtered.view, filtered.sampler)
            lights = light_list or self.res["light-list"]
            d.write_uniform(3, lights, lights.size, "storage-buffer")
            d.write_uniform(4, capture, CAPTURE_BYTES)
            records = self.res["material-records"]
            d.write_uniform(5, records, records.size, "storage-buffer")
            self._sets[key] = d
        return self._sets[key]

    def environment_set(self, uniforms: Any) -> Any:
        """The set reading the environment (its prefiltered map, light list and capture
        block) through the Frame block ``uniforms``."""
        return self.descriptor_set(uniforms, self.res["environment"], self.res["capture"])

    # -- recording ----------------------------------------------------------------------
    def _rebind(self) -> None:
        """Forget the sets and recorded frames (they name the prefiltered map and the
        light list)."""
        for d in self._sets.values():
            self.drop(d)
        self._sets.clear()
        for frames in self._frames.values():
            for f in frames:
                self.drop(f)
        self._frames.clear()
        self._merged.clear()  # new materials: what a band takes is not known

    def update(self, prepared: Prepared) -> None:
        """New materials (``prepared`` has the same environment, meshes and plan shape):
        each pass remakes what depends on them, and the frame is recorded again."""
        self.prepared = prepared
        self.res.redeclare()
        self._aov_passes.clear()
        # a pass the new materials keep that the old did not (a prefiltered map once a
        # material reads one) joins the frame, in the graph's order; none is dropped
        # (what exists stays valid)
        kept = {p.name for p in self.passes} | {p.name for p in prepared.plan.passes}
        by_name = {p.name: p for p in prepared.passes}
        self.passes = [by_name[n] for n in prepared.plan.order if n in kept]
        for p in self.passes:
            with self.running(p):
                allocate(self, p, images=False)
                p.update(self)  # one that joins makes what it now needs
        self._rebind()

    def commands(self, aov: str | None = None) -> list[Any]:
        """The recorded command buffers of the picture (or of the AOV model ``aov``), in
        submission order: the passes before the render pass, then one a band of rows."""
        if aov not in self._frames:
            passes = self._frame_passes(aov)
            commands, lines, self._bands[aov] = self._record(passes, self._merged.get(aov))
            if aov is None:
                self.info.passes = lines
            self._frames[aov] = commands
        return self._frames[aov]

    def _frame_passes(self, aov: str | None) -> list[Pass]:
        """The passes of the picture's frame (or of the AOV model ``aov``'s: the picture's
        frame passes with its drawing ones replaced by the AOV's, less what the AOV does
        not read, the dynamic maps), made once each."""
        if aov is None:
            return self.passes
        if aov not in self._aov_passes:
            from .passes import AovPass

            # an AOV is drawn once: no pass that carries a sum from the frame before
            frame = [p for p in self.passes if p.stage == "frame" and not self._carries(p)]
            first = next(i for i, p in enumerate(frame) if p.draws)
            passes = [p for p in frame if not p.draws]
            passes.insert(first, AovPass(aov))
            self._aov_passes[aov], _ = cull(passes, self.prepared)
        return self._aov_passes[aov]

    def _carries(self, p: Pass) -> bool:
        """Pass ``p`` reads what the frame before left (a `history` use)."""
        return any(a.use == "history" for a in p.uses(self.prepared))

    def retime(self, aov: str | None, seconds: list[float]) -> None:
        """What the last submissions of `commands` (``aov``) took, one a command buffer:
        bands of whole rows that together took under `vkenv.budget.BAND_TARGET_S` are
        joined for the next frame, or chunk, of the same picture. The bands come from the
        worst case (every path taking every bounce), which most pixels are far from; the
        next chunk draws the same pixels with as many paths, so what a band took is what
        it will take. The bytes are the same however the rows are cut (a test holds it)."""
        bands = self._bands.get(aov) or []
        if len(bands) < 2 or len(seconds) < len(bands) or bands[0][2] != self.target.width:
            return  # one band, or pieces of a row: left as they are
        times = seconds[len(seconds) - len(bands) :]
        merged, start, spent = [], bands[0], 0.0
        for band, t in zip(bands, times, strict=True):
            if spent and spent + t > budget.BAND_TARGET_S:
                merged.append((0, start[1], self.target.width, band[1]))
                start, spent = band, 0.0
            spent += t
        merged.append((0, start[1], self.target.width, bands[-1][3]))
        if len(merged) * 2 <= len(bands):
            self._merged[aov] = merged
            for f in self._frames.pop(aov, []):
                self.drop(f)

    def _record(
        self, passes: list[Pass], merged: list[tuple[int, int, int, int]] | None = None
    ) -> tuple[list[Any], list[str], list[tuple[int, int, int, int]]]:
        """The command buffers of ``passes`` (the bands ``merged`` gives, else those of
        `frame_tiles`), their description, and the bands (none for a whole frame)."""
        frame = [p for p in passes if p.stage == "frame"]
        drawing = [p for p in frame if p.draws]
        first = frame.index(drawing[0])
        last = frame.index(drawing[-1])
        if any(not p.draws for p in frame[first:last]):
            raise ValueError("the passes drawing into the picture are not consecutive")
        before = [r for p in frame[:first] for r in self._records_of(p, frame)]
        after = [r for p in frame[last + 1 :] for r in self._records_of(p, frame)]
        draws = tuple(d for p in drawing for d in self._records_of(p, frame, draws=True))
        opening = [r for p in drawing for r in entering(self, p, frame)]  # before the pass
        with self.running(drawing[0]):  # its set binds the frame's blocks and maps
            work = max(p.work(self) for p in drawing)
            base = self.environment_set(self.res["frame-uniforms"])
            traced = "scene-rays" in drawing[0].reads(self.prepared)
            rays = self.res["scene-rays"] if traced else None
        # a frame of heavy shading (mc with many samples, many bright sources) is drawn in
        # bands of rows, one submission each, so that no submission outlasts SUBMIT_WORK
        bands = merged or frame_tiles(self.target.width, self.target.height, work)
        rows = [None] if len(bands) == 1 else bands
        clear = drawing[0].clear(self.prepared)
        scene = rays.descriptors if rays is not None else None
        banded = [
            [RenderPassRecord(self.target, clear, self.layout, base, draws, band, scene)]
            for band in rows
        ]
        banded[0][:0] = opening
        banded[-1] += after
        lines = describe(before) + describe([r for b in banded for r in b])
        # the passes before the picture's (the dynamic maps, the surfaces and the paths
        # traced from them) in one submission, or one a piece where a pass cut its work
        # (`SubmitBreak`), then a band of rows each
        names = ", ".join(p.name for p in frame[:first])
        pieces = submissions(before)
        parts = [
            (f"{names} {k}" if len(pieces) > 1 else names, piece) for k, piece in enumerate(pieces)
        ]
        parts += [(f"frame band {i}", b) for i, b in enumerate(banded)]
        # submitted in this order every frame: together they leave each image as they
        # found it (`vkenv.gpu.sync.recording`), though one alone need not
        out: list[Any] = []
        with recording(f"frame of {', '.join(p.name for p in frame)}"):
            for label, r in parts:
                record = partial(record_passes, passes=r)
                out.append(self.own(RecordedCommands(self.ctx, label, record, closed=False)))
        return out, lines, (bands if len(bands) > 1 else [])

    def _records_of(self, p: Pass, frame: list[Pass], draws: bool = False) -> list[Any]:
        """Pass ``p``'s records (of the frame's passes ``frame``), after those that bring
        what it reads to the uses it declared (`vkenv.frameuses.entering`); ``draws``: its
        draws (a drawing pass's entering records go before its render pass)."""
        with self.running(p):
            if draws:
                return p.draw_list(self)
            return [*entering(self, p, frame), *p.records(self)]

    def per_frame(self, camera: Any, turn: np.ndarray | None, aov: str | None) -> None:
        """Write the blocks that follow the camera (and the probes' faces a turn): of the
        passes built once, and of those the frame of ``aov`` records."""
        framed = self._frame_passes(aov)
        for p in self.passes:
            if p.stage == "build" or p in framed:
                with self.running(p):
                    p.per_frame(self, camera, turn)


def submissions(records: list[Any]) -> list[list[Any]]:
    """``records`` cut at each `vkenv.gpu.frame.SubmitBreak` (which go), the empty pieces
    left out."""
    from .gpu.frame import SubmitBreak

    out: list[list[Any]] = [[]]
    for r in records:
        if isinstance(r, SubmitBreak):
            out.append([])
        else:
            out[-1].append(r)
    return [piece for piece in out if piece]
