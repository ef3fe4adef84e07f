"""The ``vkenv`` command line: ``render``, ``plan``, ``compare-gl``, ``accuracy`` and
``devices``, one module each by concern (`render`, `measure`, `info`); the flags that
override a scene come from the scene schema (`flags`).

Every `VkenvError` becomes one line on stderr and exit status 1; usage errors exit 2.
"""

from __future__ import annotations

import argparse
import os
import sys

from .. import __version__
from ..errors import VkenvError
from .info import add_devices_parser, add_plan_parser, cmd_devices, cmd_plan
from .measure import add_accuracy_parser, add_compare_parser, cmd_accuracy, cmd_compare_gl
from .render import add_render_parser, cmd_render


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="vkenv",
        description="Environment-mapped reflections rendered offscreen on Vulkan.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    ap.add_argument("--version", action="version", version=f"vkenv {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    for add in (
        add_render_parser,
        add_compare_parser,
        add_accuracy_parser,
        add_plan_parser,
        add_devices_parser,
    ):
        add(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if getattr(args, "quiet", False):
        from .. import progress

        progress.QUIET = True
    try:
        commands = {
            "render": cmd_render,
            "compare-gl": cmd_compare_gl,
            "plan": cmd_plan,
            "accuracy": cmd_accuracy,
            "devices": cmd_devices,
        }
        return commands[args.command](args)
    except VkenvError as exc:
        print(f"vkenv: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("vkenv: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`vkenv plan | head`): no traceback, and none at exit either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
