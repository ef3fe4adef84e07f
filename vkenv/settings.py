"""The picture's settings (a scene's ``[render]`` table): size, multisampling, exposure,
tone map, colour mode, how spheres are drawn, and reflections between objects (dynamic
cube maps, or traced rays). `vkenv.scene` holds the rest of a scene."""

from __future__ import annotations

from dataclasses import dataclass

from .colour import TONEMAPS
from .schema import Spec, Where, check_instance, spec_field

COLOR_MODES = ("srgb", "lecture")
SAMPLE_COUNTS = (1, 2, 4, 8)
MAX_IMAGE_SIZE = 16384
# rounds of dynamic cube maps; rays traced in turn from a pixel (render.bounces)
MAX_MAP_BOUNCES = 4
MAX_TRACED_BOUNCES = 16
# render.target_error's estimate is made after every this many passes (two a half:
# `vkenv.convergence`)
CHECK_PASSES = 4


@dataclass(frozen=True)
class RenderSettings:
    """The picture: size, multisampling, exposure, tone map, colour mode."""

    width: int = spec_field(640, Spec("integer", "image width", lo=1, hi=MAX_IMAGE_SIZE))
    height: int = spec_field(480, Spec("integer", "image height", lo=1, hi=MAX_IMAGE_SIZE))
    samples: int = spec_field(
        1,
        Spec(
            "choice",
            "multisampling (the device may support fewer)",
            choices=SAMPLE_COUNTS,
            flag="--samples",
        ),
    )
    exposure: float = spec_field(
        1.0,
        Spec(
            "number",
            "exposure multiplier before tone mapping",
            lo=0,
            lo_open=True,
            hi=1e9,
            flag="--exposure",
        ),
    )
    tonemap: str = spec_field(
        "auto",
        Spec(
            "choice",
            "tone map of PNG output (auto: aces for HDR, else none)",
            choices=("auto", *TONEMAPS),
            flag="--tonemap",
        ),
    )
    color: str = spec_field(
        "srgb",
        Spec(
            "choice",
            "srgb, or lecture (UNORM textures, as the lecture's shaders)",
            choices=COLOR_MODES,
            flag="--color",
        ),
    )
    supersample: int = spec_field(
        1,
        Spec(
            "integer",
            "k: shade k x k samples a pixel and average them in linear light (an "
            "anti-aliased reference mirror)",
            lo=1,
            hi=8,
            flag="--supersample",
        ),
    )
    clear: tuple[float, float, float] = spec_field(
        (0.0, 0.0, 0.0), Spec("vec3", "background colour where no skybox is drawn")
    )
    spheres: str = spec_field(
        "mesh",
        Spec(
            "choice",
            "how sphere objects are drawn: mesh, the tessellated sphere (the lecture's); "
            "analytic, ray-cast per pixel inside a coarse hull around it (exact silhouette, "
            "normals and depth, no tessellation; docs/analytic.md)",
            choices=("mesh", "analytic"),
            flag="--spheres",
        ),
    )

    bounces: int = spec_field(
        0,
        Spec(
            "integer",
            "reflections between objects: with reflections = maps, k rounds of dynamic cube "
            "maps (at most 4), each object that can see another rendered from its centre; "
            "with reflections = traced, k rays traced in turn from each pixel (0: the "
            "lecture's environment only)",
            lo=0,
            hi=MAX_TRACED_BOUNCES,
            flag="--bounces",
        ),
    )
    reflections: str = spec_field(
        "maps",
        Spec(
            "choice",
            "how reflections between objects are made: maps, dynamic cube maps "
            "(render.bounces rounds); traced, each pixel's reflected rays traced through "
            "the scene's triangles and spheres (self-reflection and parallax right; "
            "docs/traced.md; on the command line without --bounces, a scene of none "
            "traces 2)",
            choices=("maps", "traced"),
            flag="--reflections",
        ),
    )
    trace_samples: int = spec_field(
        4,
        Spec(
            "integer",
            "traced reflections: rays a pixel of a rough surface, GGX-sampled (a mirror "
            "traces one)",
            lo=1,
            hi=1024,
            flag="--trace-samples",
        ),
    )
    light_sampling: str = spec_field(
        "mis",
        Spec(
            "choice",
            "traced reflections: how a rough lobe's directions are drawn: mis, by the lobe "
            "and by the environment's light (a small sun is found by its own draws, each "
            "weighted by the power heuristic; docs/traced.md); lobe, by the lobe alone",
            choices=("mis", "lobe"),
            flag="--light-sampling",
        ),
    )
    accumulate: int = spec_field(
        1,
        Spec(
            "integer",
            "traced reflections: passes averaged into a still, each with new samples "
            "(noise falls as 1/sqrt(trace_samples x accumulate))",
            lo=1,
            hi=4096,
            flag="--accumulate",
        ),
    )
    target_error: float = spec_field(
        0.0,
        Spec(
            "number",
            "traced reflections: stop accumulating once the still's estimated error is at "
            "most this (0.02: two percent; from the spread between two independent halves of its "
            f"passes, over each traced object's pixels, checked every {CHECK_PASSES} passes); "
            "render.accumulate is then the most passes; 0: off",
            lo=0,
            hi=1,
            flag="--target-error",
        ),
    )
    time_limit: float = spec_field(
        0.0,
        Spec(
            "number",
            "traced reflections: stop accumulating once this many seconds have gone "
            "(checked after each pass; render.accumulate is then the most passes); 0: none",
            lo=0,
            hi=1e6,
            flag="--time-limit",
        ),
    )
    traversal: str = spec_field(
        "auto",
        Spec(
            "choice",
            "how traced rays find their hits: ray-query, the device's acceleration "
            "structures (VK_KHR_ray_query); bvh, a BVH in storage buffers walked in the "
            "shader (any device); auto, ray queries where the device has them (the BVH "
            "for a big scene on a CPU device, where it is faster: docs/traced.md)",
            choices=("auto", "ray-query", "bvh"),
            flag="--traversal",
        ),
    )
    trace_stage: str = spec_field(
        "compute",
        Spec(
            "choice",
            "where traced paths start: compute, a compute pass over the surfaces the raster "
            "saw, one pixel's paths once whatever render.samples (an edge whose centre "
            "another object covers is traced by the fragment stage); fragment, the fragment "
            "stage of every triangle covering a pixel (the way before; for comparison)",
            choices=("compute", "fragment"),
            flag="--trace-stage",
        ),
    )
    probe_size: int = spec_field(
        128, Spec("integer", "face size of the dynamic cube maps", lo=4, hi=2048)
    )
    probe_samples: int = spec_field(
        64,
        Spec(
            "integer",
            "GGX samples a texel of a dynamic map's prefiltered levels (objects with a "
            "prefiltered material), remade every round",
            lo=1,
            hi=4096,
        ),
    )
    probe_box: str = spec_field(
        "auto",
        Spec(
            "choice",
            "the box a dynamic cube map is read as (box projection from its object's centre): "
            "auto, the environment's box if it has one, else none; bounds, the box holding "
            "every object; none, read as distant",
            choices=("auto", "bounds", "none"),
        ),
    )
    probe_box_min: tuple[float, float, float] | None = spec_field(
        None, Spec("vec3", "a given box for the dynamic cube maps: lowest corner", none_ok=True)
    )
    probe_box_max: tuple[float, float, float] | None = spec_field(
        None, Spec("vec3", "a given box for the dynamic cube maps: highest corner", none_ok=True)
    )

    def __post_init__(self) -> None:
        check_instance(self)

    @classmethod
    def cross_check(cls, values: dict, at: Where) -> None:
        traced = values.get("reflections", "maps") == "traced"
        bounces = values.get("bounces", 0)
        if not traced and bounces > MAX_MAP_BOUNCES:
            at.fail(
                f"dynamic cube maps take at most {MAX_MAP_BOUNCES} rounds, got {bounces} "
                "(reflections = traced takes more)",
                "bounces",
            )
        if traced and bounces == 0:
            at.fail("reflections = traced traces rays only with bounces >= 1, got 0", "bounces")
        if not traced and values.get("accumulate", 1) > 1:
            at.fail(
                "accumulate averages traced passes: it needs reflections = traced", "accumulate"
            )
        for name, least in (("target_error", CHECK_PASSES), ("time_limit", 2)):
            if values.get(name, 0.0) > 0 and values.get("accumulate", 1) < least:
                at.fail(
                    f"{name} stops accumulating passes: it needs accumulate >= {least} "
                    f"(the most passes), got {values.get('accumulate', 1)}",
                    name,
                )
        lo, hi = values.get("probe_box_min"), values.get("probe_box_max")
        if (lo is None) != (hi is None):
            at.fail("a given probe box needs both probe_box_min and probe_box_max", "probe_box_max")
        if lo is None:
            return
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            at.fail(
                f"must exceed probe_box_min {list(lo)} in every component, got {list(hi)}",
                "probe_box_max",
            )
        if values.get("probe_box", "auto") != "auto":
            at.fail("a given box (probe_box_min, probe_box_max) goes with auto", "probe_box")
