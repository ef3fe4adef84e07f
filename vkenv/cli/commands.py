"""The commands: each one's module, the functions that add its parser and run it, and its
one-line help. Kept apart from the modules so that `vkenv --help` and a mistake in a
command's name list them without importing any (start-up: benchmarks/bench_startup.py);
a command's own module is imported when it is named."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any, NamedTuple


class Command(NamedTuple):
    module: str  # in vkenv.cli
    add: str  # its add_..._parser(sub)
    run: str  # its cmd_...(args) -> exit status
    help: str


COMMANDS = {
    "render": Command("render", "add_render_parser", "cmd_render", "render a scene to an image"),
    "batch": Command(
        "batch",
        "add_batch_parser",
        "cmd_batch",
        "render a sweep of cameras, environments, materials and shapes into a dataset",
    ),
    "compare-gl": Command(
        "measure",
        "add_compare_parser",
        "cmd_compare_gl",
        "render through Vulkan and OpenGL and compare",
    ),
    "accuracy": Command(
        "measure",
        "add_accuracy_parser",
        "cmd_accuracy",
        "measure rough-reflection methods against GGX",
    ),
    "plan": Command(
        "info", "add_plan_parser", "cmd_plan", "print what a scene needs, and what is left out"
    ),
    "bake": Command(
        "bake",
        "add_bake_parser",
        "cmd_bake",
        "write the cube map, its mips and the prefiltered levels (KTX2 and images)",
    ),
    "devices": Command(
        "info", "add_devices_parser", "cmd_devices", "list Vulkan devices and say which is used"
    ),
}


def command_help(name: str) -> str:
    """The one-line help of command ``name`` (its module's parser says it from here)."""
    return COMMANDS[name].help


def function(name: str, which: str) -> Callable[..., Any]:
    """Command ``name``'s ``add`` or ``run`` function, its module imported now."""
    c = COMMANDS[name]
    return getattr(importlib.import_module(f"vkenv.cli.{c.module}"), getattr(c, which))
