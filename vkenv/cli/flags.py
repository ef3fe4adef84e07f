"""The flags that override a scene, derived from the scene schema (`vkenv.schema`).

Every scene field whose `Spec` names a flag becomes one: its type, choices, help and default
come from the spec, and a value given on the command line is checked by the same
`check_value` as a scene file's (errors name the flag). Only ``--size`` (width and height
at once), ``--device`` and ``--everything`` are written here by hand.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from ..errors import SceneError
from ..materials import Material
from ..scene import SECTIONS, Scene
from ..schema import Spec, Where, check_value, flag_name, specs

# Sections whose fields may have flags; "material" applies to every object.
FLAG_SECTIONS: dict[str, type] = {**SECTIONS, "material": Material}


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    return w, h


def _parse(spec: Spec, text: str, flag: str) -> Any:
    """A vec3 or colour flag's text as the value a scene file would hold."""
    if spec.kind == "colour" and "," not in text:
        return text  # a preset name, checked against the presets
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        want = (
            "a preset (" + ", ".join(spec.choices()) + ") or R,G,B"
            if spec.kind == "colour"
            else "X,Y,Z"
        )
        raise SceneError(f"command line: {flag}: expected {want}, got {text!r}") from None


def _from_cwd(value: Any) -> Any:
    """A source given on the command line: file names are relative to the current folder
    (a scene file's own fields stay relative to the scene file)."""
    from ..environment import PROCEDURAL

    def one(p: str) -> str:
        return p if p in PROCEDURAL or Path(p).is_absolute() else str(Path.cwd() / p)

    if isinstance(value, str):
        return one(value)
    return type(value)(one(p) for p in value)


def _argument(key: str, spec: Spec, default: Any) -> dict[str, Any]:
    """argparse keyword arguments of one field's flag."""
    shown = _shown(default)
    kind = spec.kind
    if kind == "bool":
        help_ = f"do not {spec.help}" if default else f"{spec.help} (off by default)"
        return {"action": "store_const", "const": not default, "help": help_}
    kw: dict[str, Any] = {
        "help": f"{spec.help} (default {shown}; {spec.range_text()})",
        "metavar": key.upper(),
    }
    if kind == "number":
        kw["type"] = float
    elif kind == "integer":
        kw["type"] = int
    elif kind == "choice":
        choices = spec.allowed()
        kw["type"] = type(choices[0])
        kw["choices"] = choices
        kw["help"] = f"{spec.help}: {', '.join(map(str, choices))} (default {shown})"
    elif kind == "vec3":
        kw["metavar"] = "X,Y,Z"
    elif kind == "colour":
        kw["metavar"] = "PRESET|R,G,B"
    return kw


def _shown(default: Any) -> str:
    if isinstance(default, tuple):
        return ",".join(f"{v:g}" for v in default)
    if isinstance(default, bool):
        return "on" if default else "off"
    return f"{default:g}" if isinstance(default, float) else str(default)


def flag_fields() -> list[tuple[str, str, Spec, Any]]:
    """(section, key, spec, default) of every field that has a flag."""
    out = []
    for section, cls in FLAG_SECTIONS.items():
        defaults = {f.name: f.default for f in dataclasses.fields(cls)}
        for key, spec in specs(cls).items():
            if spec.flag:
                out.append((section, key, spec, defaults[key]))
    return out


def add_scene_flags(p: argparse.ArgumentParser) -> None:
    """Flags that override the scene file, shared by every command that renders."""
    p.add_argument("--size", type=_size, metavar="WxH", help="image size, e.g. 1024x768")
    for section, key, spec, default in flag_fields():
        kw = _argument(key, spec, default)
        if (section, key) == ("render", "samples"):
            # help opens no device: listing what one supports took a Vulkan instance
            kw["help"] += "; 'vkenv devices' lists the counts each device supports"
        p.add_argument(flag_name(spec, default), dest=f"{section}.{key}", **kw)
    p.add_argument(
        "--mesh",
        metavar="FILE",
        help="put a mesh file (glTF with its materials, OBJ, PLY, STL) in place of the "
        "scene's objects, centred and scaled to them",
    )
    p.add_argument("--camera", metavar="NAME", help="a glTF scene's camera (default: its first)")
    p.add_argument("--device", help="Vulkan device index or name (see 'vkenv devices')")
    p.add_argument(
        "--everything",
        action="store_true",
        help="build every resource and pass, not only what the scene needs (see 'vkenv plan')",
    )


def base_scene(args: argparse.Namespace) -> Scene:
    """The scene the command line names: its scene file or glTF file (``--camera``), or
    the default scene; with ``--mesh``, that file's objects in place of its own."""
    from ..scenefile import default_scene, load_scene, with_mesh

    camera = getattr(args, "camera", None)
    scene_path = getattr(args, "scene", None)
    if camera is not None and not scene_path:
        raise SceneError("command line: --camera: names a camera of a glTF file given as the scene")
    scene = load_scene(scene_path, camera) if scene_path else default_scene()
    if getattr(args, "mesh", None):
        scene = with_mesh(scene, args.mesh)
    return scene


# the rays a pixel traces in turn where --reflections traced meets a scene of no bounces
# (a glTF file, the default scene) and --bounces is not given
TRACED_BOUNCES = 2


def apply_flags(args: argparse.Namespace, scene: Scene) -> Scene:
    """``scene`` with every flag given on the command line applied (materials to every
    object), each value checked as a scene file's is."""
    values: dict[str, dict[str, Any]] = {s: {} for s in FLAG_SECTIONS}
    at = Where("command line", "")
    if getattr(args, "size", None):
        for key, v in zip(("width", "height"), args.size, strict=True):
            spec = specs(FLAG_SECTIONS["render"])[key]
            values["render"][key] = check_value(spec, v, at, "--size")
    for section, key, spec, default in flag_fields():
        v = getattr(args, f"{section}.{key}", None)
        if v is not None:
            flag = flag_name(spec, default)
            if spec.kind in ("vec3", "colour"):
                v = _parse(spec, v, flag)
            v = check_value(spec, v, at, flag)
            values[section][key] = _from_cwd(v) if spec.kind == "source" else v
    material = values.pop("material")
    r = values["render"]
    if r.get("reflections") == "traced" and "bounces" not in r and scene.render.bounces == 0:
        r["bounces"] = TRACED_BOUNCES  # a scene of none (a glTF file's): the traced default
    scene = scene.with_overrides(**values)
    if material:
        objs = tuple(
            dataclasses.replace(o, material=dataclasses.replace(o.material, **material))
            for o in scene.objects
        )
        scene = dataclasses.replace(scene, objects=objs)
    return scene
