"""The ``vkenv`` command line: ``render``, ``plan``, ``compare-gl``, ``accuracy`` and
``devices``, one module each by concern (`render`, `measure`, `info`); the flags that
override a scene come from the scene schema (`flags`).

Every `VkenvError` becomes one line on stderr and exit status 1; usage errors exit 2.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import VkenvError
from .flags import add_scene_flags
from .info import cmd_devices, cmd_plan
from .measure import cmd_accuracy, cmd_compare_gl
from .render import cmd_render


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="vkenv", description="Environment-mapped reflections rendered offscreen on Vulkan."
    )
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser(
        "render",
        help="render a scene to an image",
        description="Render a scene file (default: the shipped scene).",
    )
    r.add_argument("scene", nargs="?", help="scene TOML file")
    add_scene_flags(r)
    r.add_argument(
        "-o",
        "--output",
        default="render.png",
        help="output file: .png (sRGB), .exr or .npy (linear float); with "
        "--turntable, .gif/.webp for an animation or .png for numbered frames",
    )
    r.add_argument("--turntable", type=int, metavar="N", help="render N frames orbiting 360°")
    r.add_argument("--fps", type=float, default=24.0, help="animation frame rate (default 24)")
    r.add_argument("--validation", action="store_true", help="run under the validation layer")
    r.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    c = sub.add_parser(
        "compare-gl",
        help="render through Vulkan and OpenGL and compare",
        description="Render a scene through Vulkan and through the lecture's "
        "GLSL 400 shaders on OpenGL (EGL), write both images and their "
        "difference, and print the figures and both frame times.",
    )
    c.add_argument("scene", nargs="?", help="scene TOML file")
    add_scene_flags(c)
    c.add_argument(
        "-o",
        "--output",
        default="compare",
        help="prefix of the PNGs written: PREFIX-vulkan.png, PREFIX-opengl.png, "
        "PREFIX-diff.png (default: compare)",
    )
    c.add_argument("--frames", type=int, default=5, help="timed frames per backend (median)")
    a = sub.add_parser(
        "accuracy",
        help="measure rough-reflection methods against GGX",
        description="Measure the lecture's blurred-mip methods, per-pixel "
        "Monte Carlo and the GGX-prefiltered map against the GGX ground "
        "truth; write a Markdown table, a CSV and a log-log plot.",
    )
    a.add_argument("scene", nargs="?", help="scene TOML file (default: one sphere in the sky)")
    a.add_argument("--env", help="environment, as for render")
    a.add_argument("--size", type=int, default=128, help="image size in pixels (square)")
    a.add_argument(
        "--roughness", default="0.1,0.25,0.5,0.75,1", help="comma-separated roughness values"
    )
    a.add_argument(
        "--methods",
        default="lod,blend,mc,mc-fis,prefiltered,prefiltered-sun",
        help="comma-separated: lod, blend, mc, mc-fis, prefiltered, prefiltered-sun",
    )
    a.add_argument(
        "--mc-samples",
        default="1,4,16,64,256,1024",
        help="sample counts of the Monte Carlo methods",
    )
    a.add_argument(
        "--prefilter-samples", default="32,128,512", help="sample counts of the prefilter"
    )
    a.add_argument(
        "--reference-samples",
        type=int,
        default=16384,
        help="Monte Carlo samples of the ground truth, per seed",
    )
    a.add_argument("--frames", type=int, default=3, help="timed frames per measurement")
    a.add_argument(
        "-o", "--output", default="accuracy", help="prefix of PREFIX.md, PREFIX.csv and PREFIX.png"
    )
    a.add_argument("--device", help="Vulkan device index or name")
    a.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    pl = sub.add_parser(
        "plan",
        help="print what a scene needs, and what is left out",
        description="Print each resource and pass the scene needs, why, "
        "and its memory; and what is left out, and why.",
    )
    pl.add_argument("scene", nargs="?", help="scene TOML file (default: the shipped scene)")
    add_scene_flags(pl)
    pl.add_argument(
        "-o",
        "--output",
        default="render.png",
        help="the output the plan is for (.png, or .exr/.npy for float)",
    )
    d = sub.add_parser("devices", help="list Vulkan devices and say which is used")
    d.add_argument("--device", help="show which device this choice selects")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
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
