"""``vkenv plan`` and ``vkenv devices``: what a scene needs, and which device is used."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import SceneError, VkenvError
from ..images import FLOAT_OUTPUT_SUFFIXES
from .commands import command_help
from .flags import add_scene_flags, apply_flags, base_scene


def add_plan_parser(sub: Any) -> None:
    """The ``plan`` subcommand and its flags."""
    pl = sub.add_parser(
        "plan",
        help=command_help("plan"),
        description="Print each resource and pass the scene needs, why, "
        "and its memory; and what is left out, and why.",
    )
    pl.add_argument(
        "scene", nargs="?", help="scene TOML file or glTF file (default: the shipped scene)"
    )
    add_scene_flags(pl)
    pl.add_argument(
        "-o",
        "--output",
        default="render.png",
        help="the output the plan is for (.png, or .exr/.npy for float)",
    )


def add_devices_parser(sub: Any) -> None:
    """The ``devices`` subcommand."""
    d = sub.add_parser("devices", help=command_help("devices"))
    d.add_argument("--device", help="show which device this choice selects")


def cmd_plan(args: argparse.Namespace) -> int:
    from ..plan import format_plan
    from ..prepare import prepare

    scene = base_scene(args)
    scene = apply_flags(args, scene)
    floats = Path(args.output).suffix.lower() in FLOAT_OUTPUT_SUFFIXES
    plan = prepare(scene, float_output=floats, everything=args.everything).plan
    from ..gpu.devices import choose_device, list_devices

    try:
        dev = choose_device(list_devices(), args.device)
    except VkenvError as exc:
        if args.device is not None:
            raise
        dev, why = None, str(exc)  # a plan needs no device; say there is none
    if dev is not None and scene.render.samples not in dev.sample_counts:
        raise SceneError(
            f"render.samples = {scene.render.samples} is not supported by {dev.name}; "
            f"it supports {list(dev.sample_counts)}"
        )
    print(
        f"plan for {scene.name} ({scene.render.width}x{scene.render.height}, "
        f"{len(scene.objects)} objects{', everything on' if args.everything else ''}) "
        + (f"on {dev.name}:" if dev is not None else f"(no Vulkan device: {why}):")
    )
    print(format_plan(plan))
    return 0


def cmd_devices(args: argparse.Namespace) -> int:
    from ..gpu.devices import choose_device, list_devices

    infos = list_devices()
    try:
        chosen = choose_device(infos, args.device).index
    except VkenvError as exc:
        chosen = None
        reason = str(exc)
    for d in infos:
        mark = "*" if d.index == chosen else " "
        extra = "" if d.suitable else f"  (unusable: {'; '.join(d.reasons)})"
        seam = "" if d.non_seamless_cube_map else "  (no non-seamless cube maps)"
        counts = ", ".join(map(str, d.sample_counts))
        print(
            f"{mark} {d.index}: {d.name} [{d.type}, Vulkan {d.api_version}, samples {counts}]"
            f"{seam}{extra}"
        )
    if chosen is None:
        print(f"no device used: {reason}")
        return 1
    print(
        "* = used by default (a GPU before lavapipe, unless --device or the environment "
        "variable VKENV_DEVICE names another)"
        if args.device is None
        else f"* = selected by --device {args.device}"
    )
    return 0
