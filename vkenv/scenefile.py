"""Scene files: TOML read with its guards (`read_toml`), validated into a `Scene`
(`scene_from_dict`, `load_scene`), the shipped default, and the files a scene reads.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SceneError, not_a_file
from .materials import Material
from .scene import SECTIONS, Camera, Scene, SceneObject
from .schema import Where, build, table


def parse_material(data: Any, where: str, origin: str) -> Material:
    """A material table, or a preset name as shorthand for a mirror of that colour."""
    if isinstance(data, str):
        data = {"kr": data}
    return build(Material, data, Where(origin, where))


def _object(data: Any, at: Where) -> SceneObject:
    return build(
        SceneObject,
        data,
        at,
        {"material": lambda v, where: parse_material(v, where.where, where.origin)},
    )


def gltf_parts(obj: SceneObject, base_dir: Path | None, keep_material: bool) -> list[SceneObject]:
    """``obj`` as one object a part of its glTF file (placed as ``obj`` is), each with
    the file's material unless ``keep_material`` (the scene gave one: it applies to all);
    ``obj`` itself for any other mesh, a shape, or one part already chosen."""
    from .gltf import is_gltf, material_of, read_gltf

    if obj.mesh is None or obj.part is not None or not is_gltf(obj.mesh):
        return [obj]
    asset = read_gltf(Path(obj.mesh) if base_dir is None else base_dir / obj.mesh)
    return [
        replace(
            obj, part=k, material=obj.material if keep_material else material_of(asset.material(p))
        )
        for k, p in enumerate(asset.parts)
    ]


def _objects(objs: list, origin: str, base_dir: Path | None) -> tuple[SceneObject, ...]:
    out: list[SceneObject] = []
    for i, data in enumerate(objs):
        obj = _object(data, Where(origin, f"objects[{i}]"))
        given = isinstance(data, dict) and "material" in data
        out.extend(gltf_parts(obj, base_dir, given))
    return tuple(out)


def scene_from_dict(
    data: dict[str, Any], origin: str = "<scene>", base_dir: Path | None = None
) -> Scene:
    """Validate a scene given as nested dicts (the TOML structure)."""
    at = Where(origin, "")
    data = table(data, at, (*SECTIONS, "objects"))
    objs = data.get("objects", [])
    if not isinstance(objs, list):
        at.fail("must be an array of tables ([[objects]])", "objects")
    sections = {
        key: build(cls, data.get(key, {}), Where(origin, key)) for key, cls in SECTIONS.items()
    }
    return Scene(
        **sections,
        objects=_objects(objs, origin, base_dir),
        base_dir=base_dir,
        name=Path(origin).stem if origin != "<scene>" else "scene",
    )


def input_files(scene: Scene) -> list[Path]:
    """The files ``scene`` reads: environment images, the files of a face folder or
    pattern, a KTX2 file, meshes and the files a glTF file names (for refusing an output
    that would overwrite one, and for a batch's digest of what its frames depend on)."""
    paths: set[Path] = set()
    sources = scene.environment.source
    for src in (sources,) if isinstance(sources, str) else sources:
        p = Path(src)
        if "{face}" in src:
            paths.update(q for q in p.parent.glob(p.name.replace("{face}", "*")) if q.is_file())
        elif p.is_dir():
            paths.update(q for q in p.iterdir() if q.is_file())
        elif p.is_file():
            paths.add(p)
    base = scene.base_dir
    named = (Path(o.mesh) if base is None else base / o.mesh for o in scene.objects if o.mesh)
    meshes = {m for m in named if m.is_file()}
    paths.update(meshes)
    from .gltf import is_gltf, named_files

    for m in (m for m in meshes if is_gltf(m)):  # its buffers and images beside it
        paths.update(q for q in named_files(m) if q.is_file())
    return sorted(paths)


MAX_TOML_BYTES = 16 * 2**20


def read_toml(path: str | Path, kind: str) -> dict:
    """The TOML structure of the ``kind`` file (scene, sweep) at ``path``, with its guards:
    a regular file (not a FIFO, which would hang, nor a device such as /dev/zero, which
    never ends) of at most 16 MiB, read no further than that, and not nested so deeply
    that parsing it recurses past Python's limit. Errors name the file."""
    path = Path(path)
    what = not_a_file(path, f"{kind} file")
    if what and not what.startswith("no such"):  # a missing file: the open below says so
        raise SceneError(f"{path}: {what}; a {kind} is a TOML file")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_TOML_BYTES + 1)
        if len(raw) > MAX_TOML_BYTES:
            raise SceneError(f"{path}: over {MAX_TOML_BYTES >> 20} MiB: no {kind} file")
        text = raw.decode("utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: no such {kind} file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read {kind} file ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: TOML syntax error: {exc}") from None
    except RecursionError:
        raise SceneError(f"{path}: nested too deeply to be a {kind} file") from None


def load_toml(path: str | Path, kind: str, parse: Callable[[dict, str, Path], Any]) -> Any:
    """The ``kind`` file (scene, sweep) at ``path`` read (`read_toml`) and validated by
    ``parse(data, origin, folder)``; relative paths in it are relative to its folder."""
    path = Path(path)
    data = read_toml(path, kind)
    try:
        return parse(data, str(path), path.resolve().parent)
    except RecursionError:
        raise SceneError(f"{path}: nested too deeply to be a {kind} file") from None


def load_scene(path: str | Path, camera: str | None = None) -> Scene:
    """Read and validate a TOML scene file (relative paths in it are relative to its
    folder), or make the scene of a glTF file (`gltf_scene`; ``camera``: which of its
    cameras)."""
    from .gltf import is_gltf

    if is_gltf(path):
        return gltf_scene(path, camera)
    if camera is not None:
        raise SceneError(f"{path}: --camera names a glTF file's camera; a scene file has one")
    return load_toml(path, "scene", scene_from_dict)


def _bounds(objects: tuple[SceneObject, ...], base_dir: Path | None) -> tuple[np.ndarray, float]:
    """Centre and radius of the sphere around the objects' meshes, as placed."""
    lo, hi = objects_box(objects, base_dir)
    return (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 1e-9)


def objects_box(
    objects: tuple[SceneObject, ...], base_dir: Path | None
) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest corners of the objects' meshes, as placed."""
    from .geometry import builtin, load_mesh
    from .gltf import is_gltf, read_gltf
    from .transforms import model_matrix

    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for o in objects:
        path = None if o.mesh is None else (Path(o.mesh) if base_dir is None else base_dir / o.mesh)
        if path is None:
            positions = builtin(o.shape, o.segments).positions
        elif is_gltf(path):  # the parts' positions as read: no normals made for a box
            parts = read_gltf(path).parts
            chosen = parts if o.part is None else parts[o.part : o.part + 1]
            positions = np.concatenate([q.positions for q in chosen])
        else:
            positions = load_mesh(path).positions
        m = model_matrix(o.position, o.rotation, o.scale)
        p = positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
        lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
    return lo, hi


def framing(centre: np.ndarray, radius: float, fov_y: float = 40.0) -> Camera:
    """A camera a little above the front (+Z) that holds the sphere (``centre``,
    ``radius``) in its vertical field of view, with room around it."""
    d = 1.15 * radius / math.sin(math.radians(fov_y) / 2)
    view = np.array([0.0, 0.25, 1.0]) / math.hypot(0.25, 1.0)
    eye = centre + d * view
    return Camera(
        eye=tuple(map(float, eye)),
        target=tuple(map(float, centre)),
        fov_y=fov_y,
        near=max(d - 2 * radius, d * 1e-3),
        far=10 * (d + radius),
    )


def gltf_scene(path: str | Path, camera: str | None = None) -> Scene:
    """A glTF file's scene: each of its parts an object with its material, seen by the
    file's camera called ``camera`` (default: its first; with none, a camera that frames
    the parts), in the procedural studio (three softboxes) and the default scene's render
    settings."""
    from .gltf import camera_named, read_gltf

    path = Path(path)
    asset = read_gltf(path)
    base = path.resolve().parent
    objects = tuple(gltf_parts(SceneObject(mesh=path.name), base, False))
    cam = camera_named(asset, camera)
    if cam is None:
        view = framing(*_bounds(objects, base))
    else:
        far = cam.far if cam.far > cam.near else math.inf
        view = Camera(eye=cam.eye, target=cam.target, up=cam.up, fov_y=cam.fov_y,
                      near=cam.near, far=far)  # fmt: skip
    d = default_scene()
    env = replace(d.environment, source="studio")
    return Scene(view, env, d.render, objects, base_dir=base, name=path.stem)


def with_mesh(scene: Scene, mesh: str | Path) -> Scene:
    """``scene`` with its objects replaced by the mesh file ``mesh`` (a glTF file's parts
    with their materials; another file a mirror), centred where the scene's objects were
    and scaled to their size."""
    mesh = Path(mesh)
    old_c, old_r = _bounds(scene.objects, scene.base_dir) if scene.objects else (np.zeros(3), 1.0)
    new = tuple(gltf_parts(SceneObject(mesh=str(mesh.resolve())), None, False))
    c, r = _bounds(new, None)
    k = old_r / r
    place = {"position": tuple(map(float, old_c - k * c)), "scale": (k, k, k)}
    return replace(scene, objects=tuple(replace(o, **place) for o in new))


def default_scene() -> Scene:
    """The shipped default: a mirror sphere and a gold trefoil knot in the LDR sky."""
    from .environment import assets_dir

    return load_scene(assets_dir() / "scenes" / "default.toml")
