"""``vkenv render``: one picture, or a turntable as numbered frames or an animation."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ImageError, SceneError, require
from ..images import (
    AOV_OUTPUT_SUFFIXES,
    DURABILITY,
    EIGHT_BIT_SUFFIXES,
    FLOAT_OUTPUT_SUFFIXES,
    JPEG_QUALITY,
    PNG_LEVEL,
    OutputSet,
    atomic_write,
    check_writable,
    missing_folders_made,
    png_bytes,
    write_float,
    write_image,
)
from .commands import command_help
from .flags import add_scene_flags, apply_flags, base_scene

ANIMATED_SUFFIXES = (".gif", ".webp", ".mp4")


def _check_output(path: Path, turntable: int | None) -> None:
    check_writable(path)
    suffix = path.suffix.lower()
    allowed = (*EIGHT_BIT_SUFFIXES, *FLOAT_OUTPUT_SUFFIXES) + (
        ANIMATED_SUFFIXES if turntable else ()
    )
    if suffix not in allowed:
        raise ImageError(
            f"{path}: output type {suffix or '(none)'!r} not supported; use {', '.join(allowed)}"
        )
    if suffix == ".mp4":
        require("video", "MP4 output")


def _check_not_an_input(out: Path, scene: Any, args: argparse.Namespace) -> None:
    """Refuse an output that is one of the files the render reads (the scene file, an
    environment image, a mesh): it would be overwritten with the picture made from it."""
    from ..scenefile import input_files

    inputs = input_files(scene) + ([Path(args.scene)] if args.scene else [])
    if args.turntable and out.suffix.lower() not in ANIMATED_SUFFIXES:
        # numbered frames beside the name: the ones this turntable writes
        names = {f"{out.stem}_{i:04d}{out.suffix}" for i in range(args.turntable)}
        targets = [out.with_name(n) for n in names]
    else:
        targets = [out]
    # the same file whatever its name (another spelling, a hard link): its device and inode
    ids = {key: p for p in inputs if (key := _file_id(p)) is not None}
    for t in targets:
        if (p := ids.get(_file_id(t))) is not None:
            raise ImageError(f"{t}: is an input of this render ({p}); write elsewhere")


def _file_id(path: Path) -> tuple[int, int] | None:
    """(device, inode) of ``path``, one stat; None where there is no such file."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_dev, st.st_ino


def write_animation(path: Path, frames: list[Any], fps: float) -> None:
    """An animated GIF or WebP of ``frames`` ((H, W, 3) uint8 sRGB). The GIF shares one
    palette over every frame (chosen from all of them) with Floyd-Steinberg dithering, so
    colours neither shift nor flicker from frame to frame and gradients do not band; the
    WebP is lossless; the MP4 is H.264 (yuv420p, CRF 18: what players expect) through
    imageio-ffmpeg's own ffmpeg binary (the ``video`` extra)."""
    from PIL import Image

    if path.suffix.lower() == ".mp4":
        _write_mp4(path, frames, fps)
        return
    ims = [Image.fromarray(f) for f in frames]
    duration = max(1, round(1000 / fps))
    if path.suffix.lower() == ".gif":
        step = max(1, len(ims) // 16)  # the palette from up to 16 frames side by side
        sample = ims[::step]
        w, h = sample[0].size
        sheet = Image.new("RGB", (w * len(sample), h))
        for i, im in enumerate(sample):
            sheet.paste(im, (i * w, 0))
        palette = sheet.quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        ims = [im.quantize(palette=palette, dither=Image.Dither.FLOYDSTEINBERG) for im in ims]
        options = {"format": "GIF", "optimize": False, "disposal": 1}
    else:
        options = {"format": "WEBP", "lossless": True, "quality": 100, "method": 4}
    ims[0].save(path, save_all=True, append_images=ims[1:], loop=0, duration=duration, **options)


def _write_mp4(path: Path, frames: list[Any], fps: float) -> None:
    from ..errors import optional

    ffmpeg = optional("imageio_ffmpeg", "video", "MP4 output")
    h, w = frames[0].shape[:2]
    # yuv420p needs even sizes: an odd last row or column is repeated
    ph, pw = h + h % 2, w + w % 2
    writer = ffmpeg.write_frames(
        str(path),
        (pw, ph),
        fps=fps,
        codec="libx264",
        pix_fmt_out="yuv420p",
        quality=None,
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=["-crf", "18", "-movflags", "+faststart", "-f", "mp4"],
    )
    writer.send(None)
    for f in frames:
        writer.send(np.ascontiguousarray(np.pad(f, ((0, ph - h), (0, pw - w), (0, 0)), "edge")))
    writer.close()


def _aov_names(text: str | None, out: Path, turntable: int | None) -> tuple[str, ...]:
    """The --aov list, checked: known names, float output, one picture."""
    from ..renderer import AOVS

    if not text:
        return ()
    names = AOVS if text == "all" else tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in AOVS]
    if bad:
        raise SceneError(f"command line: --aov: unknown {', '.join(bad)}; known: {', '.join(AOVS)}")
    if out.suffix.lower() not in AOV_OUTPUT_SUFFIXES or turntable:
        raise SceneError("command line: --aov: needs one .exr or .npy output (not a turntable)")
    return names


def _turntable(renderer: Any, path: Path, n: int, args: argparse.Namespace) -> list[Path]:
    """Numbered frames, encoded and written by worker threads while the next ones render
    (`vkenv.frames`), landing together when the last is done: an error, Ctrl-C or SIGTERM
    on the way leaves none of them (and no temporary file); or one animation."""
    from ..frames import FrameWriter
    from ..progress import progress

    animated = path.suffix.lower() in ANIMATED_SUFFIXES
    frames = []
    with (
        OutputSet(args.durability) as numbered,
        FrameWriter(numbered, png_level=args.png_level) as writer,
        progress(n, f"turntable {path.name}", unit="frame") as bar,
    ):
        for i, img in enumerate(renderer.turntable(n, spin=args.spin), 1):
            if animated:
                frames.append(img[..., :3].copy())
            else:
                writer.put(path.with_name(f"{path.stem}_{i - 1:04d}{path.suffix}"), img)
            bar.update(1)
    if animated:
        atomic_write(path, lambda p: write_animation(p, frames, args.fps))
        return [path]
    _remove_stale_frames(path, writer.written)
    return writer.written


def _remove_stale_frames(path: Path, written: list[Path]) -> None:
    """Frames of an older, longer turntable of the same name (``x_0040.png`` beside a new
    one of 40 frames) would be read as part of the new one: they go, once the new frames
    have landed."""
    import re

    pattern = re.compile(rf"{re.escape(path.stem)}_\d{{4,}}{re.escape(path.suffix)}")
    keep = {p.name for p in written}
    stale = [
        p
        for p in (path.parent if str(path.parent) else Path(".")).iterdir()
        if pattern.fullmatch(p.name) and p.name not in keep and p.is_file()
    ]
    for p in stale:
        p.unlink(missing_ok=True)
    if stale:
        print(f"vkenv: note: removed {len(stale)} frames of an older turntable", file=sys.stderr)


def add_output_flags(p: Any) -> None:
    """How image files are written: PNG compression and durability."""
    p.add_argument(
        "--png-level",
        type=int,
        default=PNG_LEVEL,
        metavar="N",
        help=f"PNG zlib level 0-9 (default {PNG_LEVEL}: fast; 6-9 smaller and slower)",
    )
    p.add_argument(
        "--png-bits",
        type=int,
        choices=(8, 16),
        default=8,
        help="bits a PNG sample: 8, or 16 (tone-mapped and sRGB-encoded on the host from "
        "the float picture: no banding in slow gradients)",
    )
    p.add_argument(
        "--jpeg-quality",
        type=int,
        default=JPEG_QUALITY,
        metavar="N",
        help=f"JPEG quality 1-95 (default {JPEG_QUALITY})",
    )
    p.add_argument(
        "--durability",
        choices=DURABILITY,
        default="set",
        help="when written files are flushed to disk: once for the whole set of outputs "
        "(set, the default), each file as it is written (file), or by the system (none)",
    )


def check_output_flags(args: argparse.Namespace) -> None:
    if not 0 <= args.png_level <= 9:
        raise SceneError(f"command line: --png-level: must be in [0, 9], got {args.png_level}")
    if not 1 <= args.jpeg_quality <= 95:
        raise SceneError(
            f"command line: --jpeg-quality: must be in [1, 95], got {args.jpeg_quality}"
        )


def add_render_parser(sub: Any) -> None:
    """The ``render`` subcommand and its flags."""
    r = sub.add_parser(
        "render",
        help=command_help("render"),
        description="Render a scene file (default: the shipped scene).",
    )
    r.add_argument("scene", nargs="?", help="scene TOML file or glTF file (.gltf, .glb)")
    add_scene_flags(r)
    r.add_argument(
        "-o",
        "--output",
        default="render.png",
        help="output file: .png (sRGB, 8 or 16 bits: --png-bits), .jpg (sRGB), .exr, .npy "
        "or .tif (linear float), or - for a PNG on standard output; with --turntable, .gif "
        "(one palette, dithered), .webp (lossless) or .mp4 (H.264) for an animation, or .png "
        "for numbered frames; a missing folder is made (and removed again on a failure)",
    )
    r.add_argument(
        "--aov",
        metavar="NAMES",
        help="with .exr/.npy output, extra channels: comma-separated alpha, depth, normal, "
        "object, direction (or all)",
    )
    r.add_argument("--turntable", type=int, metavar="N", help="render N frames orbiting 360°")
    r.add_argument(
        "--spin",
        action="store_true",
        help="with --turntable: the objects turn before a still camera and environment",
    )
    r.add_argument(
        "--fps", type=float, default=24.0, help="animation frame rate, in (0, 1000] (default 24)"
    )
    r.add_argument(
        "--denoise",
        action="store_true",
        help="a still through Intel Open Image Denoise (the denoise extra), guided by the "
        "raster's albedo and normals: fewer paths for a clean picture, biased (blur); "
        "tone-mapped on the host",
    )
    add_output_flags(r)
    r.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def cmd_render(args: argparse.Namespace) -> int:
    check_output_flags(args)
    scene = base_scene(args)
    scene = apply_flags(args, scene)
    to_stdout = args.output == "-"
    if to_stdout and sys.stdout is None:
        raise ImageError("-o -: standard output is closed; redirect it (vkenv render -o - > x.png)")
    if to_stdout and (args.turntable or sys.stdout.isatty()):
        raise ImageError(
            "-o -: writes one PNG to standard output; not with --turntable"
            if args.turntable
            else "-o -: standard output is a terminal; redirect it (vkenv render -o - > x.png)"
        )
    out = Path("stdout.png" if to_stdout else args.output)
    if args.turntable is not None and args.turntable < 1:
        raise SceneError("command line: --turntable: must be at least 1")
    if args.spin and not args.turntable:
        raise SceneError("command line: --spin: needs --turntable N")
    if not (math.isfinite(args.fps) and 0 < args.fps <= 1000):
        raise SceneError(f"command line: --fps: must be in (0, 1000], got {args.fps:g}")
    if args.png_bits == 16 and (out.suffix.lower() != ".png" or args.turntable):
        raise SceneError("command line: --png-bits 16: needs one .png output (not a turntable)")
    if args.denoise and (args.turntable or args.aov):
        raise SceneError("command line: --denoise: one still's picture, not --turntable or --aov")
    if args.denoise:
        require("denoise", "denoising (--denoise)")
    for flag, on in (("--png-bits 16", args.png_bits == 16), ("--denoise", args.denoise)):
        if on and scene.render.color == "lecture":  # encoded on the host, from floats
            raise SceneError(f"command line: {flag}: not with render.color = lecture (UNORM)")
    if to_stdout:
        return _render(args, scene, out, to_stdout)
    with missing_folders_made(out):  # and removed again if the render fails
        return _render(args, scene, out, to_stdout)


def _render(args: argparse.Namespace, scene: Any, out: Path, to_stdout: bool) -> int:
    from ..renderer import Renderer

    if not to_stdout:
        _check_output(out, args.turntable)
        _check_not_an_input(out, scene, args)
    aovs = _aov_names(args.aov, out, args.turntable)
    deep = args.png_bits == 16
    floats = out.suffix.lower() in FLOAT_OUTPUT_SUFFIXES
    float_output = floats or deep or args.denoise
    t0 = time.perf_counter()
    with Renderer(
        scene,
        device=args.device,
        float_output=float_output,
        everything=args.everything,
    ) as r:
        for note in r.info.notes:
            print(f"vkenv: note: {note}", file=sys.stderr)
        if args.turntable:
            written = _turntable(r, out, args.turntable, args)
        elif to_stdout:
            pixels = _still(r, deep, args.denoise, floats)
            write_stdout(png_bytes(pixels, args.png_level))
            written = [Path("-")]
        elif aovs:
            pixels = r.render()
            data = r.aovs(aovs)
            if "alpha" in data:
                pixels = np.concatenate([pixels[..., :3], data.pop("alpha")[..., None]], -1)
            with OutputSet(args.durability) as one:
                write_float(out, pixels, data, into=one)
            written = [out]
        else:
            pixels = _still(r, deep, args.denoise, floats)
            with OutputSet(args.durability) as one:
                write_image(
                    out, pixels, one, png_level=args.png_level, jpeg_quality=args.jpeg_quality
                )
            written = [out]
    if not args.quiet:
        what = written[0] if len(written) == 1 else f"{len(written)} frames ({written[0]} ...)"
        if to_stdout:
            what = "a PNG to standard output"
        print(
            f"wrote {what} ({scene.render.width}x{scene.render.height}, "
            f"{(time.perf_counter() - t0):.2f} s on {r.info.device})",
            file=sys.stderr if to_stdout else sys.stdout,
        )
        if r.converged is not None:  # render.target_error or time_limit
            print(f"traced: {r.converged.describe()}", file=sys.stderr if to_stdout else sys.stdout)
    return 0


def _still(renderer: Any, deep: bool, denoise: bool, floats: bool) -> np.ndarray:
    """One still's pixels as its file takes them: rendered (and denoised), then where the
    picture was rendered in float for the host's work, tone-mapped there."""
    if not denoise:
        return host_encoded(renderer.render()) if deep else renderer.render()
    from ..denoise import denoised

    linear = denoised(renderer)
    return linear if floats else host_encoded(linear, 16 if deep else 8)


def host_encoded(linear: Any, bits: int = 16) -> np.ndarray:
    """A float picture (exposed, linear: a `vkenv.renderer.Picture`, which carries the tone
    map the 8-bit output uses) tone-mapped and sRGB-encoded in 16 bits a sample: (H, W, 4)
    uint16 (``bits`` 8: uint8, the GPU's own encoding done on the host). Not for the
    lecture's UNORM colour (the command line refuses it before any work)."""
    from ..colour import linear_to_srgb, tonemap

    rgb = linear_to_srgb(tonemap(np.asarray(linear[..., :3]), linear.tonemap))
    alpha = np.clip(np.asarray(linear[..., 3:4]), 0.0, 1.0)
    top = (1 << bits) - 1
    kind = np.uint16 if bits > 8 else np.uint8
    return np.round(np.concatenate([rgb, alpha], -1) * top).astype(kind)


def silence_stdout() -> None:
    """Point standard output at /dev/null: what is left in its buffer after a failed or
    broken write must not be flushed (and fail again, a traceback) at exit."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def write_stdout(data: bytes) -> None:
    """Write ``data`` (one whole file) to standard output, and into a pipe wait until its
    reader has taken all of it: a pipe holds what a reader never reads, so a reader that
    stops early (``| head -c 10``) would otherwise leave the command saying it wrote a
    PNG. A reader gone before the end is a one-line error."""
    import select
    import stat

    fd = sys.stdout.fileno()
    try:
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
    except OSError as exc:
        silence_stdout()
        why = "its reader closed it" if isinstance(exc, BrokenPipeError) else exc.strerror
        raise ImageError(f"-o -: cannot write the PNG to standard output ({why})") from None
    if not stat.S_ISFIFO(os.fstat(fd).st_mode):
        return
    poll = select.poll()
    poll.register(fd, select.POLLERR | select.POLLHUP)
    while (left := _unread(fd)) > 0:
        if poll.poll(50):  # the reader closed its end (signals are answered between polls)
            left = _unread(fd)
            if left > 0:
                raise ImageError(
                    f"-o -: the reader of standard output closed it with {left} of the "
                    f"PNG's {len(data)} bytes unread"
                )


def _unread(fd: int) -> int:
    """Bytes written into the pipe ``fd`` that its reader has not taken yet."""
    import array
    import fcntl
    import termios

    n = array.array("i", [0])
    try:
        fcntl.ioctl(fd, termios.FIONREAD, n)
    except OSError:  # a pipe that cannot say: trust the write
        return 0
    return n[0]
