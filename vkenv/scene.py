"""Scenes as validated, frozen data: camera, environment, objects and render settings.

The schema is the dataclasses' field metadata (`vkenv.schema`): `load_scene` reads TOML and
`scene_from_dict` validates a dict against it; a dataclass made in code is validated as
strictly in its ``__post_init__``. Unknown keys are rejected by name with the allowed ones
listed; every error names the field (``objects[1].material.lod``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .environment.skies import PROCEDURAL
from .errors import SceneError
from .geometry import SHAPES
from .materials import Material
from .schema import MAX_COORDINATE, Spec, Where, check_instance, spec_field
from .settings import RenderSettings

MAX_CUBE_SIZE = 16384


@dataclass(frozen=True)
class Camera:
    """Where the picture is taken from (docs/conventions.md: right-handed, +Y up)."""

    eye: tuple[float, float, float] = spec_field(
        (0.0, 0.4, 4.2), Spec("vec3", "camera position", flag="--eye")
    )
    target: tuple[float, float, float] = spec_field(
        (0.0, 0.0, 0.0), Spec("vec3", "point looked at", flag="--target")
    )
    up: tuple[float, float, float] = spec_field(
        (0.0, 1.0, 0.0), Spec("vec3", "up direction of the picture", flag="--up")
    )
    fov_y: float = spec_field(
        40.0,
        Spec("number", "vertical field of view, degrees", lo=0.01, hi=179, flag="--fov"),
    )
    near: float = spec_field(0.05, Spec("number", "near plane distance", lo=1e-6, hi=1e18))
    far: float = spec_field(
        100.0,
        Spec(
            "number",
            "far plane distance (may be inf: depth is reversed float)",
            lo=0,
            lo_open=True,
            inf_ok=True,
        ),
    )

    def __post_init__(self) -> None:
        check_instance(self)

    @classmethod
    def cross_check(cls, values: dict, at: Where) -> None:
        d = cls.__dataclass_fields__
        near = values.get("near", d["near"].default)
        far = values.get("far", d["far"].default)
        if far <= near:
            at.fail(f"must be greater than near ({near:g}), got {far:g}", "far")
        eye = values.get("eye", d["eye"].default)
        target = values.get("target", d["target"].default)
        gap = math.dist(eye, target)
        if gap <= 1e-9 * max(1.0, *map(abs, eye), *map(abs, target)):
            at.fail("eye and target are the same point", "target")
        up = values.get("up", d["up"].default)
        f = [(t - e) / gap for t, e in zip(target, eye, strict=True)]
        side = (
            f[1] * up[2] - f[2] * up[1],
            f[2] * up[0] - f[0] * up[2],
            f[0] * up[1] - f[1] * up[0],
        )
        if math.hypot(*side) <= 1e-9 * max(math.hypot(*up), 1e-300):
            at.fail(
                f"{list(up)} is zero or parallel to the view from eye to target; "
                "choose an up that is not (e.g. [0, 0, -1] for a camera looking down)",
                "up",
            )


@dataclass(frozen=True)
class Environment:
    """What surrounds the scene, and how it is filtered."""

    source: str | tuple[str, ...] = spec_field(
        "sky",
        Spec(
            "source",
            f"a procedural sky ({', '.join(PROCEDURAL)}), an image file (equirect, cross, "
            "strip, KTX2), 'dir/{face}.png', a folder of faces or 6 files",
            flag="--env",
        ),
    )
    size: int | None = spec_field(
        None,
        Spec(
            "integer",
            "face size of procedural and equirect sources (default: a sky's 256; an "
            "equirect's what the picture resolves, 256 to the image's width / 4)",
            lo=1,
            hi=MAX_CUBE_SIZE,
            none_ok=True,
            flag="--env-size",
        ),
    )
    seamless: bool = spec_field(
        True, Spec("bool", "filter across cube face edges", flag="--seamless")
    )
    background: bool = spec_field(
        True, Spec("bool", "draw the environment behind the objects", flag="--background")
    )
    prefilter_samples: int = spec_field(
        512,
        Spec(
            "integer",
            "samples per texel of the GGX-prefiltered map",
            lo=1,
            hi=65536,
            flag="--prefilter-samples",
        ),
    )
    prefilter: str = spec_field(
        "fis",
        Spec(
            "choice",
            "prefiltered map: fis, or sun (sources far brighter than the sky split off and "
            "added per pixel at the pixel's own roughness)",
            choices=("fis", "sun"),
            flag="--prefilter",
        ),
    )

    rotation: tuple[float, float, float] = spec_field(
        (0.0, 0.0, 0.0),
        Spec(
            "vec3",
            "turn the environment: yaw about +Y, pitch about +X, roll about +Z, degrees "
            "(roll first), in the lookup",
            lo=-360,
            hi=360,
            flag="--env-rotation",
        ),
    )
    up: str = spec_field(
        "+y",
        Spec(
            "choice",
            "the environment data's up axis, for data made Z-up or turned; not for "
            "Blender's world (--env-convention blender alone matches it: docs/conventions.md)",
            choices=("+y", "-y", "+z", "-z", "+x", "-x"),
            flag="--env-up",
        ),
    )
    mirror: bool = spec_field(
        False, Spec("bool", "mirror the environment left to right", flag="--env-mirror")
    )
    intensity: float = spec_field(
        1.0,
        Spec(
            "number",
            "multiply the environment's radiance",
            lo=0,
            lo_open=True,
            hi=1e9,
            flag="--env-intensity",
        ),
    )
    convention: str = spec_field(
        "vkenv",
        Spec(
            "choice",
            "where the equirect image's centre looks: vkenv (-Z), mitsuba (+Z), "
            "threejs or blender (+X)",
            choices=("vkenv", "mitsuba", "threejs", "blender"),
            flag="--env-convention",
        ),
    )
    box_min: tuple[float, float, float] | None = spec_field(
        None,
        Spec(
            "vec3",
            "a local environment (a room): its box's lowest corner in the world; "
            "reflections are box-projected (parallax-corrected)",
            none_ok=True,
        ),
    )
    box_max: tuple[float, float, float] | None = spec_field(
        None, Spec("vec3", "the local environment's highest corner", none_ok=True)
    )
    capture: tuple[float, float, float] | None = spec_field(
        None,
        Spec(
            "vec3",
            "where the local environment was captured from (default: the box's centre)",
            none_ok=True,
        ),
    )

    def __post_init__(self) -> None:
        check_instance(self)

    @property
    def box(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] | None:
        """(lowest corner, highest corner, capture point) of a local environment, or None
        for one infinitely far away (the lecture's)."""
        if self.box_min is None or self.box_max is None:
            return None
        lo, hi = self.box_min, self.box_max
        capture = self.capture or tuple((a + b) / 2 for a, b in zip(lo, hi, strict=True))
        return lo, hi, capture

    @classmethod
    def cross_check(cls, values: dict, at: Where) -> None:
        lo, hi, capture = values.get("box_min"), values.get("box_max"), values.get("capture")
        if (lo is None) != (hi is None):
            at.fail("a local environment needs both box_min and box_max", "box_max")
        if lo is None:
            if capture is not None:
                at.fail("capture needs a box (box_min and box_max)", "capture")
            return
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            at.fail(f"must exceed box_min {list(lo)} in every component, got {list(hi)}", "box_max")
        if capture is not None and not all(
            a < c < b for a, c, b in zip(lo, capture, hi, strict=True)
        ):
            at.fail(
                f"must lie inside the box {list(lo)} .. {list(hi)}, got {list(capture)}", "capture"
            )


@dataclass(frozen=True)
class SceneObject:
    """One reflective object: a built-in shape or a mesh file, placed and given a material."""

    shape: str = spec_field("sphere", Spec("choice", "built-in shape", choices=(*SHAPES, "mesh")))
    mesh: str | None = spec_field(
        None, Spec("text", "OBJ or glTF file (instead of shape)", none_ok=True)
    )
    part: int | None = spec_field(
        None,
        Spec(
            "integer",
            "one primitive of a glTF mesh (a scene file makes one object a part; none: "
            "all parts merged as one object)",
            lo=0,
            hi=2**31 - 1,
            none_ok=True,
        ),
    )
    segments: int | None = spec_field(
        None, Spec("integer", "tessellation of built-in shapes", lo=3, hi=4096, none_ok=True)
    )
    position: tuple[float, float, float] = spec_field(
        (0.0, 0.0, 0.0), Spec("vec3", "position in the world")
    )
    rotation: tuple[float, float, float] = spec_field(
        (0.0, 0.0, 0.0), Spec("vec3", "rotation about x, y, z, degrees")
    )
    scale: tuple[float, float, float] = spec_field(
        (1.0, 1.0, 1.0),
        Spec("vec3", "scale (non-zero; a negative one mirrors the object)", scalar_ok=True),
    )
    material: Material = field(
        default_factory=Material,
        metadata={"spec": Spec("table", "the object's material (material.* below)")},
    )

    def __post_init__(self) -> None:
        if self.mesh is not None and self.shape == "sphere":
            object.__setattr__(self, "shape", "mesh")
        if not isinstance(self.material, Material):
            raise SceneError(f"SceneObject: material: must be a Material, got {self.material!r}")
        check_instance(self)

    def read_roughness(self) -> tuple[float, ...]:
        """The roughness values its material reads: its own, and 0 too where a glTF
        roughness texture may scale it down (a pbr material reading its maps, on a mesh)."""
        m = self.material
        textured = m.spec.principled and m.maps and self.shape == "mesh"
        return (m.roughness, 0.0) if textured else (m.roughness,)

    @classmethod
    def cross_check(cls, values: dict, at: Where) -> None:
        mesh, shape = values.get("mesh"), values.get("shape")
        if mesh is not None and shape not in (None, "mesh"):
            at.fail("give either shape or mesh, not both", "mesh")
        if shape == "mesh" and mesh is None:
            at.fail("shape 'mesh' needs a mesh file", "shape")
        if mesh is not None:
            values["shape"] = "mesh"
        if values.get("part") is not None and not str(mesh or "").lower().endswith(
            (".gltf", ".glb")
        ):
            at.fail("part needs a glTF mesh (.gltf, .glb)", "part")
        scale = values.get("scale", (1.0, 1.0, 1.0))
        if any(abs(s) < 1 / MAX_COORDINATE for s in scale):
            at.fail(
                f"components must be non-zero, at least {1 / MAX_COORDINATE:g} in size "
                f"(the inverse scale turns normals), got {list(scale)}",
                "scale",
            )


@dataclass(frozen=True)
class Scene:
    camera: Camera = field(default_factory=Camera)
    environment: Environment = field(default_factory=Environment)
    render: RenderSettings = field(default_factory=RenderSettings)
    objects: tuple[SceneObject, ...] = ()
    base_dir: Path | None = None
    name: str = "scene"

    def __post_init__(self) -> None:
        for key, cls in SECTIONS.items():
            if not isinstance(getattr(self, key), cls):
                raise SceneError(f"Scene: {key}: must be a {cls.__name__}")
        objs = tuple(self.objects)
        for i, o in enumerate(objs):
            if not isinstance(o, SceneObject):
                raise SceneError(f"Scene: objects[{i}]: must be a SceneObject, got {o!r}")
        object.__setattr__(self, "objects", objs)

    def __repr__(self) -> str:
        r, env = self.render, self.environment
        models = ", ".join(dict.fromkeys(o.material.model for o in self.objects)) or "none"
        return (
            f"<Scene {self.name!r}: {len(self.objects)} object(s) ({models}), environment "
            f"{env.source!r}, {r.width}x{r.height}, reflections {r.reflections}>"
        )

    def with_overrides(self, **sections: dict[str, Any]) -> Scene:
        """A copy with fields of ``camera``, ``environment``, ``render`` replaced."""
        out = self
        for section, values in sections.items():
            if values:
                out = replace(out, **{section: replace(getattr(out, section), **values)})
        return out


SECTIONS = {"camera": Camera, "environment": Environment, "render": RenderSettings}
