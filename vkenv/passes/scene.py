"""The passes that make the picture: the objects, the skybox behind them, the copy to the
host, and the per-pixel data (AOVs) drawn in place of the shading."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..budget import RAY_WORK, check, convergence_bytes, device_budget, target_bytes
from ..convergence import watched
from ..formats import DEPTH_FORMAT, image_bytes
from ..techniques import TECHNIQUES
from ..variants import Variant
from .base import Access, Item, Pass, uses
from .resources import target_size
from .surfaces import surface_inputs

if TYPE_CHECKING:
    from ..records import Prepared


def frame_set_uses() -> tuple[Access, ...]:
    """What the frame's set 0 binds (`vkenv.framegraph.FRAME_BINDINGS`), as every pass
    whose draws are recorded with it uses it."""
    return (
        Access("frame-uniforms", "uniform"),
        *uses("sampled", "environment", "prefiltered"),
        Access("light-list", "storage-read"),
        Access("capture", "uniform"),
        Access("material-records", "storage-read"),
    )


def target_uses(prepared: Prepared) -> tuple[Access, ...]:
    """The picture's target as a drawing pass uses it: colour, and depth where there is."""
    depth = (Access("depth", "depth"),) if prepared.plan.depth else ()
    return (Access("colour", "colour"), *depth)


def _target_size(prepared: Prepared) -> tuple[int, int, int]:
    return (*target_size(prepared), prepared.scene.render.samples)


class ObjectsPass(Pass):
    """Clear the picture and draw every object with its material's pipeline, each
    reading where its reflection technique says its light comes from (the frame's set:
    the environment; or its own dynamic map). Its target is the graph's, made from the
    plan's description of ``colour`` and ``depth``."""

    name = "objects"
    draws = True

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        """What the frame's set binds for every draw (`frame_set_uses`), what each
        object's technique reads besides, the pbr textures (where an object is pbr, or
        everything is built: new materials may be), and the target it draws into."""
        from ..techniques import TECHNIQUES

        used = sorted({o.technique for o in prepared.objects})
        lookups = tuple(dict.fromkeys(r for t in used for r in TECHNIQUES[t].reads))
        pbr = prepared.everything or any(o.surface for o in prepared.objects)
        rays = ("scene-rays",) if "scene-rays" in lookups else ()
        sampled = [r for r in lookups if r != "scene-rays"] + (["surface-maps"] if pbr else [])
        if rays and prepared.from_surfaces:  # most traced pixels: the compute pass's light
            sampled += ["gbuffer", "traced-light"]
        frame_set = {a.resource for a in frame_set_uses()}
        return (
            *frame_set_uses(),
            *uses("sampled", *(r for r in sampled if r not in frame_set)),
            *uses("storage-read", *rays),
            *target_uses(prepared),
        )

    def items(self, prepared: Prepared) -> list[Item]:
        models = sorted({o.material.model for o in prepared.scene.objects})
        techniques = sorted({o.technique for o in prepared.objects})
        return [
            *_target_items(prepared),
            *_mesh_items(prepared),
            Item(
                f"pipelines: {', '.join(models) or 'none'}",
                bool(models),
                "one variant per material model present (specialization constants)",
            ),
            _spheres_item(prepared),
            Item(
                f"reflections: {', '.join(techniques) or 'none'}",
                bool(techniques),
                "where each object's reflected light comes from (vkenv/techniques.py)",
            ),
        ]

    def check(self, frame: Any) -> None:
        """Refuse, before any allocation, a target the device cannot hold."""
        from ..errors import GpuError

        prepared, ctx = frame.prepared, frame.ctx
        r = prepared.scene.render
        limit = ctx.limits.maxImageDimension2D
        if max(r.width, r.height) > limit:
            raise GpuError(f"image size {r.width}x{r.height} exceeds the device's limit {limit}")
        w, h, s = _target_size(prepared)
        plan = prepared.plan
        check(
            "render.width x render.height",
            target_bytes(w, h, prepared.float_output)
            + (convergence_bytes(w, h) if watched(r) else 0),
            f"a {w}x{h} picture",
        )
        need, heap = prepared.plan.target_bytes, ctx.largest_heap()
        allowed, source = device_budget(heap)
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
        one = image_bytes(w, h, plan.target_format, samples=s)
        largest = ctx.largest_image(plan.target_format, s)
        if one > largest:
            raise GpuError(
                f"a {r.width}x{r.height} target with {r.samples} samples needs "
                f"{one / 2**20:.0f} MiB in one image; the device makes images of at most "
                f"{largest / 2**20:.0f} MiB"
            )

    def build(self, frame: Any) -> None:
        frame.target = frame.res["colour"]  # the graph made it from its description

    def clear(self, prepared: Prepared) -> tuple[float, ...]:
        # no background: where no object covers, alpha 0 (a transparent PNG)
        sc = prepared.scene
        return (*sc.render.clear, 1.0 if sc.environment.background else 0.0)

    def work(self, frame: Any) -> int:
        """Environment samples a pixel takes at most: a prefiltered pixel also sums the
        bright sources split off (at most one term a light); a traced pixel's rays count
        `RAY_WORK` each (every bounce of every path, with its shadow ray where it draws by
        the light; twice where samples are several: a multisampled pixel's edge runs the
        shader once for each triangle covering it)."""
        pre = frame.res.get("prefiltered")
        lights = len(pre.sun_rows) if pre is not None else 0
        coverage = 2 if frame.prepared.scene.render.samples > 1 else 1

        def pixel(p: Any) -> int:
            m = p.obj.material
            shading = m.spec.work(m) + (lights if m.spec.prefiltered else 0)
            if p.variant.shading != "traced":
                return shading
            return shading + coverage * RAY_WORK * p.constants.rays

        return max((pixel(p) for p in frame.prepared.objects), default=1)

    def draw_list(self, frame: Any) -> list[Any]:
        from ..gpu.frame import MeshDraw
        from .probe_build import probe_set

        plan = frame.prepared.plan
        draws = []
        for i, p in enumerate(frame.prepared.objects):
            vb, ib, count = frame.mesh(p.mesh_key)
            variant = p.variant
            if variant.shading == "traced":  # the traversal the device took, where it starts
                stage = "compute" if frame.prepared.from_surfaces else "fragment"
                variant = variant.but(
                    traversal=frame.res["scene-rays"].traversal, trace_stage=stage
                )
            pipeline = frame.pipeline(variant, p.constants, frame.culls(i), clockwise=p.mirrored)
            own = None
            if "probe-maps" in TECHNIQUES[p.technique].reads:  # reads its own dynamic map
                slot = plan.probes.index(i)
                own = probe_set(frame, frame.res["probe-maps"].world_frame, plan.rounds - 1, slot)
            extra = surface_inputs(frame, i)
            draws.append(MeshDraw(pipeline, vb, ib, count, p.push, own, **extra))
        return draws


def _target_items(prepared: Prepared) -> list[Item]:
    """The picture's target."""
    plan, scene = prepared.plan, prepared.scene
    w, h, s = _target_size(prepared)
    k, target, depth = scene.render.supersample, plan.target_format, plan.depth
    return [
        Item(
            "depth buffer",
            depth,
            plan.why_depth,
            image_bytes(w, h, DEPTH_FORMAT, samples=s) if depth else 0,
            group="target",
        ),
        Item(
            f"multisampled colour x{s}",
            s > 1,
            "asked for (render.samples); resolved at the end of the render pass"
            if s > 1
            else "not asked for",
            image_bytes(w, h, target, samples=s) if s > 1 else 0,
            group="target",
        ),
        Item(
            f"colour target {w}x{h} ({target})",
            True,
            f"{k}x{k} samples a pixel, averaged on the host in linear light"
            if k > 1
            else "float output asked for (.exr, .npy)"
            if target == "rgba32f"
            else "PNG output: 8-bit after tone mapping",
            image_bytes(w, h, target),
            group="target",
        ),
    ]


def _mesh_items(prepared: Prepared) -> list[Item]:
    """Each mesh's buffers (with uv and tangents where the pbr model draws it), and the
    staging they are uploaded through."""
    from ..geometry import SURFACE_STRIDE, VERTEX_STRIDE

    items = []
    textured = {p.mesh_key for p in prepared.objects if p.variant.surface_input}
    for key, mesh in prepared.meshes.items():
        stride = VERTEX_STRIDE + (SURFACE_STRIDE if key in textured else 0)
        v, i = len(mesh.positions) * stride, mesh.indices.nbytes
        items.append(
            Item(
                f"mesh {mesh.name}: vertices and indices",
                True,
                f"{len(mesh.positions)} vertices, {len(mesh.indices)} triangles",
                v + i,
            )
        )
        items.append(
            Item(
                f"staging buffers ({mesh.name})",
                True,
                "host data copied over",
                max(v, i),
                transient=True,
            )
        )
    return items


def _spheres_item(prepared: Prepared) -> Item:
    scene = prepared.scene
    spheres = sum(o.shape == "sphere" for o in scene.objects)
    if scene.render.spheres == "analytic":
        return Item(
            f"analytic spheres ({spheres})",
            spheres > 0,
            "render.spheres = analytic: ray-cast in a hull around each, no tessellation"
            if spheres
            else "render.spheres = analytic, but the scene has no sphere",
        )
    return Item(
        "analytic spheres",
        False,
        "render.spheres = mesh: spheres are tessellated (the lecture's)"
        if spheres
        else "no sphere in the scene",
    )


class SkyboxPass(Pass):
    """The environment behind the objects: one full-screen triangle, depth-tested
    against the cleared far plane, so it shades only the pixels no object covers (it
    reads the depth the objects wrote: it comes after them)."""

    name = "skybox"
    draws = True

    def kept(self, prepared: Prepared) -> bool:
        return prepared.plan.skybox

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (
            Access("environment", "sampled"),
            Access("frame-uniforms", "uniform"),
            Access("depth", "depth-test"),
            Access("colour", "colour"),
        )

    def items(self, prepared: Prepared) -> list[Item]:
        bg = prepared.plan.skybox
        why = "the background is visible" if bg else "environment.background = false"
        return [Item("skybox pass", bg, why)]

    def draw_list(self, frame: Any) -> list[Any]:
        from ..gpu.frame import FullScreenDraw

        sky = Variant("skybox")
        return [FullScreenDraw(frame.pipeline(sky, frame.prepared.skybox_constants, False))]


class ReadbackPass(Pass):
    """Copy the finished picture's single-sample colour to a host-visible buffer."""

    name = "readback"

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (Access("colour", "transfer-src"), Access("readback", "transfer-dst"))

    def build(self, frame: Any) -> None:
        frame.res["readback"] = frame.target.readback

    def items(self, prepared: Prepared) -> list[Item]:
        w, h, _ = _target_size(prepared)
        return [
            Item(
                "readback buffer",
                True,
                "the finished image, read by the host",
                image_bytes(w, h, prepared.plan.target_format),
                group="target",
            )
        ]

    def records(self, frame: Any) -> list[Any]:
        from ..gpu.frame import ReadbackRecord

        return [ReadbackRecord(frame.target)]


class AovPass(Pass):
    """Per-pixel data in place of the shading: every object drawn with the diagnostic
    model ``model`` (depth, normal, direction) reading the environment, no skybox, alpha
    0 where no object covers. Made when `Renderer.aovs` asks, not part of the plan's
    picture."""

    draws = True

    def __init__(self, model: str):
        self.model = model
        self.name = f"aov {model}"

    def kept(self, prepared: Prepared) -> bool:
        return prepared.float_output

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (*frame_set_uses(), *target_uses(prepared))

    def items(self, prepared: Prepared) -> list[Item]:
        return [
            Item(
                f"AOV pipelines ({self.model})",
                False,
                "made on demand by Renderer.aovs, drawn into the picture's target",
            )
        ]

    def clear(self, prepared: Prepared) -> tuple[float, ...]:
        return (0.0, 0.0, 0.0, 0.0)

    def work(self, frame: Any) -> int:
        return 1

    def draw_list(self, frame: Any) -> list[Any]:
        from ..gpu.frame import MeshDraw

        constants = frame.prepared.aov_constants[self.model]
        draws = []
        for i, p in enumerate(frame.prepared.objects):
            vb, ib, count = frame.mesh(p.mesh_key)
            pipeline = frame.pipeline(
                p.aov_variant, constants, frame.culls(i), clockwise=p.mirrored
            )
            draws.append(MeshDraw(pipeline, vb, ib, count, p.push))
        return draws
