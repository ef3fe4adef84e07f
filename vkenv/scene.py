"""Scenes as validated, frozen data: camera, environment, objects and render settings.

`load_scene` reads TOML; `scene_from_dict` validates a dict. Unknown keys are rejected by
name with the allowed ones listed; every error names the field (``objects[1].material.lod``).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .colour import TONEMAPS
from .errors import SceneError
from .geometry import SHAPES
from .materials import DEFAULT_BLUR_LOD, KR_PRESETS, MAX_MC_SAMPLES, MODELS, Material

COLOR_MODES = ("srgb", "lecture")
SAMPLE_COUNTS = (1, 2, 4, 8)
MAX_IMAGE_SIZE = 16384
MAX_CUBE_SIZE = 16384


@dataclass(frozen=True)
class Camera:
    eye: tuple[float, float, float] = (0.0, 0.4, 4.2)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = 40.0
    near: float = 0.05
    far: float = 100.0


@dataclass(frozen=True)
class Environment:
    """``source``: procedural name, ``{face}`` pattern, six face files or an equirect file."""

    source: str | tuple[str, ...] = "sky"
    size: int = 256
    seamless: bool = True
    background: bool = True
    prefilter_samples: int = 512
    prefilter: str = "fis"  # or "sun": split a small bright sun off and add it exactly


@dataclass(frozen=True)
class RenderSettings:
    width: int = 640
    height: int = 480
    samples: int = 1
    exposure: float = 1.0
    tonemap: str = "auto"
    color: str = "srgb"
    clear: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SceneObject:
    shape: str = "sphere"
    mesh: str | None = None
    segments: int | None = None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    material: Material = field(default_factory=Material)


@dataclass(frozen=True)
class Scene:
    camera: Camera = field(default_factory=Camera)
    environment: Environment = field(default_factory=Environment)
    render: RenderSettings = field(default_factory=RenderSettings)
    objects: tuple[SceneObject, ...] = ()
    base_dir: Path | None = None
    name: str = "scene"

    def with_overrides(self, **sections: dict[str, Any]) -> Scene:
        """A copy with fields of ``camera``, ``environment``, ``render`` replaced."""
        out = self
        for section, values in sections.items():
            if values:
                out = replace(out, **{section: replace(getattr(out, section), **values)})
        return out


class _Fields:
    """Reads one table of a scene, reporting errors with its dotted path."""

    def __init__(self, data: Any, where: str, origin: str, allowed: tuple[str, ...]):
        self.where, self.origin = where, origin
        if not isinstance(data, dict):
            self.fail(f"must be a table, got {type(data).__name__}")
        for key in data:
            if key not in allowed:
                near = difflib.get_close_matches(str(key), allowed, n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                self.fail(f"unknown key {key!r}{hint}; allowed: {', '.join(allowed)}")
        self.data = data

    def name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, msg: str, key: str | None = None) -> None:
        where = self.name(key) if key else self.where or "scene"
        raise SceneError(f"{self.origin}: {where}: {msg}")

    def get(self, key: str, default: Any) -> Any:
        return self.data.get(key, default)

    def number(
        self,
        key: str,
        default: float,
        lo: float = -math.inf,
        hi: float = math.inf,
        lo_open: bool = False,
    ) -> float:
        v = self.data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(f"must be a number, got {v!r}", key)
        if not math.isfinite(v) and not (v == math.inf and hi == math.inf):
            self.fail(f"must be finite, got {v!r}", key)
        if v < lo or v > hi or (lo_open and v == lo):
            rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
            self.fail(f"must be in {rng}, got {v!r}", key)
        return float(v)

    def integer(self, key: str, default: int | None, lo: int, hi: int) -> int | None:
        v = self.data.get(key, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(f"must be an integer, got {v!r}", key)
        if not lo <= v <= hi:
            self.fail(f"must be in [{lo}, {hi}], got {v}", key)
        return v

    def boolean(self, key: str, default: bool) -> bool:
        v = self.data.get(key, default)
        if not isinstance(v, bool):
            self.fail(f"must be true or false, got {v!r}", key)
        return v

    def choice(self, key: str, default: Any, allowed: tuple) -> Any:
        v = self.data.get(key, default)
        if v not in allowed:
            near = difflib.get_close_matches(str(v), [str(a) for a in allowed], n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            self.fail(f"must be one of {', '.join(map(str, allowed))}, got {v!r}{hint}", key)
        return v

    def vec3(self, key: str, default: tuple, scalar_ok: bool = False) -> tuple[float, ...]:
        v = self.data.get(key, default)
        if scalar_ok and isinstance(v, (int, float)) and not isinstance(v, bool):
            v = (v, v, v)
        if (
            not isinstance(v, (list, tuple))
            or len(v) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        ):
            self.fail(f"must be a list of 3 numbers, got {v!r}", key)
        if not all(math.isfinite(x) for x in v):
            self.fail(f"must be finite, got {v!r}", key)
        return tuple(float(x) for x in v)


def _camera(data: Any, origin: str) -> Camera:
    f = _Fields(data, "camera", origin, ("eye", "target", "up", "fov_y", "near", "far"))
    d = Camera()
    cam = Camera(
        eye=f.vec3("eye", d.eye),
        target=f.vec3("target", d.target),
        up=f.vec3("up", d.up),
        fov_y=f.number("fov_y", d.fov_y, 0, 179, lo_open=True),
        near=f.number("near", d.near, 0, math.inf, lo_open=True),
        far=f.number("far", d.far, 0, math.inf, lo_open=True),
    )
    if cam.far <= cam.near:
        f.fail(f"must be greater than near ({cam.near:g}), got {cam.far:g}", "far")
    if math.dist(cam.eye, cam.target) == 0:
        f.fail("eye and target are the same point", "target")
    return cam


def _environment(data: Any, origin: str) -> Environment:
    f = _Fields(
        data,
        "environment",
        origin,
        ("source", "size", "seamless", "background", "prefilter_samples", "prefilter"),
    )
    d = Environment()
    src = f.get("source", d.source)
    if isinstance(src, list):
        if len(src) != 6 or not all(isinstance(s, str) for s in src):
            f.fail("a list of faces must hold 6 file names (+X, -X, +Y, -Y, +Z, -Z)", "source")
        src = tuple(src)
    elif not isinstance(src, str) or not src:
        f.fail(f"must be a name, a file, or a list of 6 face files, got {src!r}", "source")
    return Environment(
        source=src,
        size=f.integer("size", d.size, 1, MAX_CUBE_SIZE),
        seamless=f.boolean("seamless", d.seamless),
        background=f.boolean("background", d.background),
        prefilter_samples=f.integer("prefilter_samples", d.prefilter_samples, 1, 65536),
        prefilter=f.choice("prefilter", d.prefilter, ("fis", "sun")),
    )


def _render(data: Any, origin: str) -> RenderSettings:
    f = _Fields(
        data,
        "render",
        origin,
        ("width", "height", "samples", "exposure", "tonemap", "color", "clear"),
    )
    d = RenderSettings()
    return RenderSettings(
        width=f.integer("width", d.width, 1, MAX_IMAGE_SIZE),
        height=f.integer("height", d.height, 1, MAX_IMAGE_SIZE),
        samples=f.choice("samples", d.samples, SAMPLE_COUNTS),
        exposure=f.number("exposure", d.exposure, 0, math.inf, lo_open=True),
        tonemap=f.choice("tonemap", d.tonemap, ("auto", *TONEMAPS)),
        color=f.choice("color", d.color, COLOR_MODES),
        clear=f.vec3("clear", d.clear),
    )


def parse_material(data: Any, where: str, origin: str) -> Material:
    """A material table, or a preset name as shorthand for a mirror of that colour."""
    if isinstance(data, str):
        data = {"kr": data}
    f = _Fields(data, where, origin, ("model", "kr", "lod", "roughness", "samples", "filtered"))
    kr = f.get("kr", "mirror")
    if isinstance(kr, str):
        if kr not in KR_PRESETS:
            f.choice("kr", kr, tuple(KR_PRESETS))
        kr = KR_PRESETS[kr]
    else:
        kr = f.vec3("kr", kr)
        if not all(0.0 <= c <= 1.0 for c in kr):
            f.fail(f"components must be in [0, 1], got {list(kr)}", "kr")
    model = f.choice("model", "mirror", MODELS)
    return Material(
        model=model,
        kr=tuple(kr),
        lod=f.number("lod", DEFAULT_BLUR_LOD, 0, 32),
        roughness=f.number("roughness", 0.0, 0.0, 1.0),
        samples=f.integer("samples", 64, 1, MAX_MC_SAMPLES),
        filtered=f.boolean("filtered", True),
    )


def _object(data: Any, i: int, origin: str) -> SceneObject:
    where = f"objects[{i}]"
    f = _Fields(
        data,
        where,
        origin,
        ("shape", "mesh", "segments", "position", "rotation", "scale", "material"),
    )
    d = SceneObject()
    mesh = f.get("mesh", None)
    if mesh is not None and (not isinstance(mesh, str) or not mesh):
        f.fail(f"must be a file name, got {mesh!r}", "mesh")
    if mesh is not None and "shape" in f.data:
        f.fail("give either shape or mesh, not both", "mesh")
    scale = f.vec3("scale", d.scale, scalar_ok=True)
    if any(s == 0 for s in scale):
        f.fail(f"components must be non-zero, got {list(scale)}", "scale")
    return SceneObject(
        shape="mesh" if mesh else f.choice("shape", d.shape, SHAPES),
        mesh=mesh,
        segments=f.integer("segments", None, 3, 4096),
        position=f.vec3("position", d.position),
        rotation=f.vec3("rotation", d.rotation),
        scale=scale,
        material=parse_material(f.get("material", {}), f"{where}.material", origin),
    )


def scene_from_dict(
    data: dict[str, Any], origin: str = "<scene>", base_dir: Path | None = None
) -> Scene:
    """Validate a scene given as nested dicts (the TOML structure)."""
    f = _Fields(data, "", origin, ("camera", "environment", "render", "objects"))
    objs = f.get("objects", [])
    if not isinstance(objs, list):
        f.fail("must be an array of tables ([[objects]])", "objects")
    return Scene(
        camera=_camera(f.get("camera", {}), origin),
        environment=_environment(f.get("environment", {}), origin),
        render=_render(f.get("render", {}), origin),
        objects=tuple(_object(o, i, origin) for i, o in enumerate(objs)),
        base_dir=base_dir,
        name=Path(origin).stem if origin != "<scene>" else "scene",
    )


def load_scene(path: str | Path) -> Scene:
    """Read and validate a TOML scene file; relative paths in it are relative to its folder."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read scene file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: TOML syntax error: {exc}") from None
    return scene_from_dict(data, str(path), path.resolve().parent)


def default_scene() -> Scene:
    """The shipped default: a mirror sphere and a gold trefoil knot in the LDR sky."""
    from .environment import assets_dir

    return load_scene(assets_dir() / "scenes" / "default.toml")
