"""``vkenv render``: one picture, or a turntable as numbered frames or an animation."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import ImageError, SceneError
from ..images import FLOAT_OUTPUT_SUFFIXES, atomic_write, check_writable, write_float, write_png
from ..scene import default_scene, load_scene
from .flags import add_scene_flags, apply_flags

ANIMATED_SUFFIXES = (".gif", ".webp")


def _save(path: Path, pixels: Any) -> None:
    if path.suffix.lower() in FLOAT_OUTPUT_SUFFIXES:
        write_float(path, pixels)
    else:
        write_png(path, pixels)


def _check_output(path: Path, turntable: int | None) -> None:
    check_writable(path)
    suffix = path.suffix.lower()
    allowed = (".png", *FLOAT_OUTPUT_SUFFIXES) + (ANIMATED_SUFFIXES if turntable else ())
    if suffix not in allowed:
        raise ImageError(
            f"{path}: output type {suffix or '(none)'!r} not supported; use {', '.join(allowed)}"
        )


class _Progress:
    """A one-line progress display on a terminal; silent when stderr is not one."""

    def __init__(self, total: int, quiet: bool):
        self.total, self.on = total, sys.stderr.isatty() and not quiet
        self.t0 = time.perf_counter()

    def step(self, i: int) -> None:
        if self.on:
            ms = (time.perf_counter() - self.t0) * 1e3 / i
            sys.stderr.write(
                f"\rvkenv: frame {i}/{self.total} ({100 * i // self.total}%) {ms:.0f} ms/frame"
            )
            sys.stderr.flush()

    def done(self) -> None:
        if self.on:
            sys.stderr.write("\n")


def _turntable(renderer: Any, path: Path, n: int, fps: float, quiet: bool) -> list[Path]:
    progress = _Progress(n, quiet)
    animated = path.suffix.lower() in ANIMATED_SUFFIXES
    frames, written = [], []
    for i, img in enumerate(renderer.turntable(n), 1):
        if animated:
            frames.append(img[..., :3].copy())
        else:
            out = path.with_name(f"{path.stem}_{i - 1:04d}{path.suffix}")
            _save(out, img)
            written.append(out)
        progress.step(i)
    progress.done()
    if animated:
        from PIL import Image

        ims = [Image.fromarray(f) for f in frames]
        fmt = "GIF" if path.suffix.lower() == ".gif" else "WEBP"
        atomic_write(
            path,
            lambda p: ims[0].save(
                p,
                format=fmt,
                save_all=True,
                append_images=ims[1:],
                loop=0,
                duration=round(1000 / fps),
            ),
        )
        written.append(path)
    return written


def add_render_parser(sub: Any) -> None:
    """The ``render`` subcommand and its flags."""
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


def cmd_render(args: argparse.Namespace) -> int:
    from ..renderer import Renderer

    scene = load_scene(args.scene) if args.scene else default_scene()
    scene = apply_flags(args, scene)
    out = Path(args.output)
    if args.turntable is not None and args.turntable < 1:
        raise SceneError("command line: --turntable: must be at least 1")
    _check_output(out, args.turntable)
    float_output = out.suffix.lower() in FLOAT_OUTPUT_SUFFIXES
    t0 = time.perf_counter()
    with Renderer(
        scene,
        device=args.device,
        validation=args.validation,
        float_output=float_output,
        everything=args.everything,
    ) as r:
        for note in r.info.notes:
            print(f"vkenv: note: {note}", file=sys.stderr)
        if args.turntable:
            written = _turntable(r, out, args.turntable, args.fps, args.quiet)
        else:
            _save(out, r.render())
            written = [out]
        if args.validation and r.ctx.messages:
            for m in r.ctx.messages:
                print(f"vkenv: validation: {m}", file=sys.stderr)
    if not args.quiet:
        what = written[0] if len(written) == 1 else f"{len(written)} frames ({written[0]} ...)"
        print(
            f"wrote {what} ({scene.render.width}x{scene.render.height}, "
            f"{(time.perf_counter() - t0):.2f} s on {r.info.device})"
        )
    return 0
