"""Scene files: TOML read with its guards (`read_toml`), validated into a `Scene`
(`scene_from_dict`, `load_scene`), the shipped default, and the files a scene reads.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .errors import SceneError, not_a_file
from .materials import Material
from .scene import SECTIONS, Scene, SceneObject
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
        objects=tuple(_object(o, Where(origin, f"objects[{i}]")) for i, o in enumerate(objs)),
        base_dir=base_dir,
        name=Path(origin).stem if origin != "<scene>" else "scene",
    )


def input_files(scene: Scene) -> list[Path]:
    """The files ``scene`` reads: environment images, the files of a face folder or
    pattern, a KTX2 file, meshes (for refusing an output that would overwrite one, and for
    a batch's digest of what its frames depend on)."""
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
    paths.update(Path(o.mesh) for o in scene.objects if o.mesh and Path(o.mesh).is_file())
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


def load_scene(path: str | Path) -> Scene:
    """Read and validate a TOML scene file; relative paths in it are relative to its folder."""
    return load_toml(path, "scene", scene_from_dict)


def default_scene() -> Scene:
    """The shipped default: a mirror sphere and a gold trefoil knot in the LDR sky."""
    from .environment import assets_dir

    return load_scene(assets_dir() / "scenes" / "default.toml")
