"""A sweep: its file, its variants and cameras, the frames they make (frame ``i`` is
``frame_{i:05d}.png``), and a digest of everything it reads.
"""

from __future__ import annotations

import hashlib
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import Camera, Environment, Scene
from ..scenefile import default_scene, input_files, load_scene, load_toml, parse_material
from ..schema import Where, build, table
from .dataset import DatasetOptions, dataset_options

SWEEP_KEYS = ("scene", "aovs", "objects", "cameras", "environments", "materials", "dataset")


MAX_FRAMES = 1_000_000


@dataclass(frozen=True)
class Frame:
    """One frame: its number, the variant (scene) it renders, and its camera."""

    index: int
    variant: int
    camera: Camera

    @property
    def name(self) -> str:
        return f"frame_{self.index:05d}"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: one scene a variant, what each variant is, every frame, and
    what a frame has beside its picture (``dataset``)."""

    scenes: tuple[Scene, ...]
    variants: tuple[dict, ...]
    frames: tuple[Frame, ...]
    aovs: tuple[str, ...]
    digest: str  # of what the frames depend on: a folder's frames are this sweep's or not
    origin: str
    dataset: DatasetOptions = field(default_factory=DatasetOptions)

    def folder(self, variant: int) -> str:
        """Where a variant's frames and manifest go, in the output folder: the folder
        itself for a sweep of one variant, else ``variant_NNN`` (one dataset a variant:
        a trainer pointed at one folder never mixes two)."""
        return "" if len(self.scenes) == 1 else f"variant_{variant:03d}"

    def folders(self) -> tuple[str, ...]:
        return tuple(self.folder(v) for v in range(len(self.scenes)))

    def files(self, frame: Frame) -> tuple[str, ...]:
        """The files of ``frame``, relative to the output folder."""
        names = (f"{frame.name}.png",) + ((f"{frame.name}.exr",) if self.aovs else ())
        sub = self.folder(frame.variant)
        return tuple(f"{sub}/{n}" if sub else n for n in names + self.dataset.files(frame.name))

    def render_aovs(self) -> tuple[str, ...]:
        """The AOVs each frame is rendered with: the EXR's and what the dataset's files
        are made of."""
        return tuple(dict.fromkeys(self.aovs + self.dataset.aovs()))


def load_sweep(path: str | Path, size: tuple[int, int] | None = None) -> Sweep:
    """Read and validate a sweep file; errors name the file and the field. ``size``:
    every frame's (width, height) in place of the scene's (`vkenv batch --size`)."""
    return load_toml(path, "sweep", lambda d, o, b: sweep_from_dict(d, o, b, size=size))


def _list(data: dict, key: str, at: Where) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        at.fail("must be an array", key)
    return value


def _local(value: Any, base: Path) -> Any:
    """A file name in the sweep, relative to the sweep's folder (built-in names stay)."""
    if isinstance(value, str) and (base / value).exists():
        return str((base / value).resolve())
    return value


def sweep_from_dict(
    data: dict,
    origin: str = "<sweep>",
    base: Path | None = None,
    size: tuple[int, int] | None = None,
) -> Sweep:
    """A `Sweep` from the TOML structure (see the module's docstring); ``size`` as for
    `load_sweep` (it is part of what the frames depend on: the digest)."""
    base = base or Path.cwd()
    at = Where(origin, "")
    data = table(data, at, SWEEP_KEYS)
    if "scene" in data:
        if not isinstance(data["scene"], str):
            at.fail("must be a scene file name", "scene")
        scene = load_scene(_local(data["scene"], base))
    else:
        scene = default_scene()
    if size is not None:
        scene = scene.with_overrides(render={"width": size[0], "height": size[1]})
    aovs, envs, materials, shapes = _sweep_lists(data, scene, origin, base)
    dataset = dataset_options(data.get("dataset", {}), origin)
    # the frame limit, before a camera is made (a sweep of 10^9 is refused at once)
    count = len(envs) * len(materials) * len(shapes)
    cams = data.get("cameras", {})
    cameras = _cameras(cams, scene, Where(origin, "cameras"), MAX_FRAMES // count)
    scenes, variants = [], []
    for (ei, env), (mi, mat), shape in itertools.product(
        enumerate(envs), enumerate(materials), shapes
    ):
        objs = list(scene.objects)
        if mat is not None:
            objs = [replace(o, material=mat) for o in objs]
        if shape is not None:
            objs[0] = replace(objs[0], shape=shape, mesh=None)
        scenes.append(replace(scene, environment=env, objects=tuple(objs)))
        variants.append(
            {
                "environment": ei,
                "material": mi if mat is not None else None,
                "shape": shape or (objs[0].shape if objs else None),
            }
        )
    frames = tuple(
        Frame(i, v, cam)
        for i, (v, cam) in enumerate(itertools.product(range(len(scenes)), cameras))
    )
    # what the frames depend on: the variants' scenes, the AOVs, and every camera's numbers
    # as bytes (a repr of 10^6 cameras took most of a minute)
    numbers = np.array([(*c.eye, *c.target, *c.up, c.fov_y, c.near, c.far) for c in cameras])
    described = repr((scenes, tuple(aovs), dataset, _input_files(scenes))).encode()
    digest = hashlib.sha256(described + numbers.astype(np.float64).tobytes()).hexdigest()
    return Sweep(tuple(scenes), tuple(variants), frames, tuple(aovs), digest, origin, dataset)


def _sweep_lists(data: dict, scene: Scene, origin: str, base: Path) -> tuple[list, ...]:
    """The sweep's AOVs, environments, materials and shapes, each checked (None: the
    scene's own material or shape)."""
    from ..aovs import AOVS
    from ..geometry import SHAPES

    at = Where(origin, "")
    aovs = _list(data, "aovs", at)
    for i, name in enumerate(aovs):
        if name not in AOVS:
            Where(origin, "aovs").fail(f"unknown AOV {name!r}; allowed: {', '.join(AOVS)}", str(i))
    envs = []
    for i, e in enumerate(_list(data, "environments", at)):
        where = Where(origin, f"environments[{i}]")
        if not isinstance(e, dict):
            where.fail("must be an environment table")
        envs.append(build(Environment, {**e, "source": _local(e.get("source"), base)}
                          if "source" in e else e, where))  # fmt: skip
    materials = [
        parse_material(m, f"materials[{i}]", origin)
        for i, m in enumerate(_list(data, "materials", at))
    ] or [None]
    shapes = _list(data, "objects", at) or [None]
    for i, s in enumerate(shapes):
        if s is not None and s not in SHAPES:
            allowed = ", ".join(SHAPES)
            Where(origin, "objects").fail(f"unknown shape {s!r}; allowed: {allowed}", str(i))
    if not scene.objects and shapes != [None]:
        at.fail("the scene has no object to give a shape", "objects")
    return aovs, envs or [scene.environment], materials, shapes


def _input_files(scenes: Sequence[Scene]) -> list[tuple[str, str]]:
    """(path, content digest) of every file the scenes read (`vkenv.scenefile.input_files`):
    a frame depends on what the files hold, so a file changed between two runs makes
    another sweep (the resumed run mixed old and new frames)."""
    paths = {p for sc in scenes for p in input_files(sc)}
    return [(str(p), _file_digest(p)) for p in sorted(paths)]


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def _cameras(data: Any, scene: Scene, at: Where, limit: int = MAX_FRAMES) -> list[Camera]:
    """The sweep's cameras; at most ``limit`` of them (the frame limit over the variants),
    refused before any is made."""
    from ..transforms import orbit, rotation

    def too_many(n: int, key: str) -> None:
        if n > limit:
            at.fail(
                f"{n} cameras make over {MAX_FRAMES} frames with the sweep's variants "
                f"(a sweep has at most {MAX_FRAMES} frames)",
                key,
            )

    data = table(data, at, ("orbit", "elevations", "list"))
    if "list" in data:
        if "orbit" in data or "elevations" in data:
            at.fail("give a list of cameras or an orbit, not both", "list")
        given = data["list"]
        if not isinstance(given, list) or not given:
            at.fail("must be a non-empty array of camera tables", "list")
        too_many(len(given), "list")
        return [
            build(Camera, c, Where(at.origin, f"cameras.list[{i}]")) for i, c in enumerate(given)
        ]
    n = data.get("orbit", 1)
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_FRAMES:
        at.fail(f"must be an integer in [1, {MAX_FRAMES}], got {n!r}", "orbit")
    elevations = data.get("elevations", [0.0])
    if not isinstance(elevations, list) or not elevations:
        at.fail("must be a non-empty array of angles in degrees", "elevations")
    too_many(n * len(elevations), "orbit")
    cam = scene.camera
    rel = np.asarray(cam.eye, float) - np.asarray(cam.target, float)
    side = np.cross(np.asarray(cam.up, float), rel)
    out = []
    for i, e in enumerate(elevations):
        if not isinstance(e, (int, float)) or isinstance(e, bool) or not -89 <= e <= 89:
            Where(at.origin, f"{at.where}.elevations").fail(
                f"must be a number of degrees in [-89, 89], got {e!r}", str(i)
            )
        if np.linalg.norm(side) < 1e-9:
            at.fail("the scene's camera looks along its up vector: no orbit", "orbit")
        # raise the eye by e degrees towards up (about the axis across the view)
        lifted = rotation(side, -float(e)) @ rel + np.asarray(cam.target, float)
        eyes = orbit(lifted, cam.target, cam.up, 360.0 * np.arange(n) / n)
        out += [_orbit_camera(cam, eye) for eye in eyes.tolist()]
    return out


def _orbit_camera(cam: Camera, eye: list[float]) -> Camera:
    """``cam`` moved to ``eye`` on its orbit, without validating it again: turning the eye
    about the up axis through the target keeps its distance and its angle to up, so what
    made ``cam`` valid holds (validation cost 0.1 ms a camera: a 10^6-frame sweep's 100 s)."""
    moved = object.__new__(Camera)
    moved.__dict__.update(cam.__dict__, eye=tuple(eye))
    return moved
