"""Shader variants: which compiled program draws a thing, from one table.

A `Variant` names a program by its stem (``reflect``, ``skybox``, ``gbuffer``) and its
axes: the object's geometry (a mesh, or a sphere ray-cast: ``analytic``), how its
light is computed (``maps``: the model switch reading the maps; ``pbr``: the glTF
material; ``traced``: rays through the scene), the traversal traced rays take (``bvh``
or ``ray-query``), where they start (the fragment stage, or a compute pass over the
surfaces the raster saw: ``trace_stage``) and the views of the target (``one``; a six-layer target's
``layered`` or ``multiview`` faces). `STAGES` says which axes each stem's stages are
compiled over; tools/compile_shaders.py compiles exactly `compiled()`, and the renderer
asks a variant for its stages' names (`Variant.stage`). Nothing else builds a name.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import product

# Each axis value: the part it adds to a program's name and the defines it compiles with
# (its default value adds neither).
AXES: dict[str, dict[str, tuple[str, tuple[str, ...]]]] = {
    "geometry": {"mesh": ("", ()), "analytic": ("analytic", ("ANALYTIC",))},
    "shading": {
        "maps": ("", ()),
        "pbr": ("pbr", ("PBR",)),
        "traced": ("traced", ("TRACED",)),
    },
    "traversal": {"bvh": ("", ()), "ray-query": ("rq", ("RAY_QUERY",))},
    # where traced rays start: in the fragment stage; or in the compute pass over the
    # surfaces (vkenv/passes/trace_surfaces.py), the fragment stage reading what it traced
    "trace_stage": {"fragment": ("", ()), "compute": ("deferred", ("TRACE_READ",))},
    "views": {
        "one": ("", ()),
        "layered": ("layered", ("LAYERED",)),
        "multiview": ("multiview", ("MULTIVIEW",)),
    },
}
AXIS_ORDER = ("geometry", "shading", "traversal", "trace_stage", "views")

# Which axes each stage of each stem varies over (an axis left out takes its default in
# that stage's name), and the combinations compiled: traced rays only in the fragment
# stage of the picture (one view), the pbr vertex stage (its uv and tangent) only for
# meshes, the surfaces' fragment stage over the geometry and the shading (its vertex stage
# is reflect's; only a pbr mesh's differs, by its normal map).
STAGES: dict[tuple[str, str], tuple[str, ...]] = {
    ("reflect", "vert"): ("geometry", "shading", "views"),
    ("reflect", "frag"): ("geometry", "shading", "traversal", "trace_stage", "views"),
    ("skybox", "vert"): ("views",),
    ("skybox", "frag"): ("views",),
    ("gbuffer", "frag"): ("geometry", "shading"),
    ("floor_sphere", "frag"): (),  # benchmarks/bench_render.py's yardstick
    ("trace_surfaces", "comp"): ("traversal",),  # it traces, by either traversal
}


def _exists(stem: str, stage: str, values: dict[str, str]) -> bool:
    """Whether the stage is compiled for these axis values (`Variant.values` already names
    the vertex stages and traversals that are another's): traced rays only into one view
    (the picture; never a dynamic map's faces)."""
    return values.get("shading") != "traced" or values.get("views") == "one"


@dataclass(frozen=True)
class Variant:
    """One program's place on the axes (the module docstring)."""

    stem: str = "reflect"
    geometry: str = "mesh"
    shading: str = "maps"
    traversal: str = "bvh"
    trace_stage: str = "fragment"
    views: str = "one"

    def __post_init__(self) -> None:
        for axis in AXIS_ORDER:
            if getattr(self, axis) not in AXES[axis]:
                raise ValueError(
                    f"variant {axis} {getattr(self, axis)!r}: one of {list(AXES[axis])}"
                )

    def values(self, stage: str) -> dict[str, str]:
        """Its axis values as ``stage`` of its stem is compiled: the axes the stage does
        not vary over left out; a vertex stage of traced rays, or of an analytic sphere of
        the pbr material, is the plain one (its fragment stage differs alone), and so is
        the surfaces' fragment stage of either (only a pbr mesh's normal differs: its
        normal map); a traversal, and where rays start, count only where rays are traced."""
        v = {a: getattr(self, a) for a in STAGES[(self.stem, stage)]}
        if (stage == "vert" or self.stem == "gbuffer") and (
            v.get("shading") == "traced"
            or (v.get("shading") == "pbr" and v.get("geometry") == "analytic")
        ):
            v["shading"] = "maps"
        if "traversal" in v and v.get("shading", "traced") != "traced":
            v["traversal"] = "bvh"
        if "trace_stage" in v and v.get("shading") != "traced":
            v["trace_stage"] = "fragment"
        return v

    def stage(self, stage: str) -> str:
        """The compiled program of ``stage`` ("vert", "frag", "comp"):
        ``reflect.analytic.pbr.frag``."""
        values = self.values(stage)
        parts = [AXES[a][values[a]][0] for a in AXIS_ORDER if a in values]
        return ".".join([self.stem, *(p for p in parts if p), stage])

    def defines(self, stage: str) -> tuple[str, ...]:
        values = self.values(stage)
        return tuple(d for a in AXIS_ORDER if a in values for d in AXES[a][values[a]][1])

    def but(self, **axes: str) -> Variant:
        return replace(self, **axes)

    @property
    def vertex_input(self) -> bool:
        """Its vertex stage reads a mesh's vertex buffer (the skybox's draws one triangle
        from nothing)."""
        return self.stem != "skybox"

    @property
    def surface_input(self) -> bool:
        """Its vertex stage reads the second vertex buffer (uv and tangent): a mesh of
        the pbr material."""
        return self.values("vert").get("shading") == "pbr"


def compiled() -> dict[str, tuple[str, tuple[str, ...]]]:
    """Every program tools/compile_shaders.py makes from a variant: its name -> (the stage
    file it is compiled from, its defines)."""
    out: dict[str, tuple[str, tuple[str, ...]]] = {}
    for (stem, stage), axes in STAGES.items():
        for combo in product(*(AXES[a] for a in axes)):
            values = dict(zip(axes, combo, strict=True))
            if not _exists(stem, stage, values):
                continue
            v = Variant(stem, **values)
            if v.values(stage) != values:
                continue  # named as another combination
            out[v.stage(stage)] = (f"{stem}.{stage}", v.defines(stage))
    return out
