"""The ``vkenv`` command line: ``render`` and ``devices``.

Every `VkenvError` becomes one line on stderr and exit status 1; usage errors exit 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from .colour import TONEMAPS
from .errors import ImageError, SceneError, VkenvError
from .images import FLOAT_OUTPUT_SUFFIXES, atomic_write, check_writable, write_float, write_png
from .materials import KR_PRESETS, MODELS
from .scene import (
    COLOR_MODES,
    SAMPLE_COUNTS,
    Scene,
    default_scene,
    load_scene,
    parse_material,
    scene_from_dict,
)

ANIMATED_SUFFIXES = (".gif", ".webp")


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    return w, h


def _scene_flags(p: argparse.ArgumentParser) -> None:
    """Flags that override the scene file, shared by every command that renders."""
    p.add_argument("--size", type=_size, metavar="WxH", help="image size, e.g. 1024x768")
    p.add_argument(
        "--env",
        help="environment: a procedural name (sky, sky-hdr, axes), an "
        "equirect image, or a face pattern such as 'cube/{face}.png'",
    )
    p.add_argument("--env-size", type=int, help="cube face size for procedural/equirect sources")
    p.add_argument("--material", choices=MODELS, help="reflection model of every object")
    p.add_argument("--kr", help=f"reflectance of every object: {', '.join(KR_PRESETS)} or R,G,B")
    p.add_argument("--roughness", type=float, help="blend weight of the blurred level, 0..1")
    p.add_argument("--lod", type=float, help="blurred mip level of lod and blend materials")
    p.add_argument(
        "--mc-samples",
        type=int,
        dest="mc_samples",
        help="GGX importance samples per pixel of the mc material",
    )
    p.add_argument(
        "--no-fis",
        action="store_true",
        help="mc material: read every sample at level 0 (no filtered importance sampling)",
    )
    p.add_argument(
        "--prefilter-samples",
        type=int,
        dest="prefilter_samples",
        help="samples per texel of the GGX-prefiltered map",
    )
    p.add_argument("--samples", type=int, choices=SAMPLE_COUNTS, help="multisampling")
    p.add_argument("--exposure", type=float, help="exposure multiplier before tone mapping")
    p.add_argument("--tonemap", choices=("auto", *TONEMAPS), help="tone map for PNG output")
    p.add_argument(
        "--color",
        choices=COLOR_MODES,
        help="srgb (correct) or lecture (UNORM, as the lecture's shaders do)",
    )
    p.add_argument(
        "--no-seamless",
        action="store_true",
        help="filter cube faces separately, showing the lecture's seams",
    )
    p.add_argument("--no-background", action="store_true", help="do not draw the skybox")
    p.add_argument("--device", help="Vulkan device index or name (see 'vkenv devices')")
    p.add_argument(
        "--everything",
        action="store_true",
        help="build every resource and pass, not only what the scene needs (see 'vkenv plan')",
    )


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
    _scene_flags(r)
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
    _scene_flags(c)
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
    _scene_flags(pl)
    pl.add_argument(
        "-o",
        "--output",
        default="render.png",
        help="the output the plan is for (.png, or .exr/.npy for float)",
    )
    d = sub.add_parser("devices", help="list Vulkan devices and say which is used")
    d.add_argument("--device", help="show which device this choice selects")
    return ap


def _overrides(args: argparse.Namespace, scene: Scene) -> Scene:
    render: dict[str, Any] = {}
    if args.size:
        render["width"], render["height"] = args.size
    for key in ("samples", "exposure", "tonemap", "color"):
        if getattr(args, key) is not None:
            render[key] = getattr(args, key)
    env: dict[str, Any] = {}
    if args.env:
        env["source"] = args.env
    if args.env_size is not None:
        env["size"] = args.env_size
    if args.no_seamless:
        env["seamless"] = False
    if args.no_background:
        env["background"] = False
    if getattr(args, "prefilter_samples", None) is not None:
        env["prefilter_samples"] = args.prefilter_samples
    # Validate through the scene parser, so that flags get the same checks as files.
    scene_from_dict({"render": render, "environment": env}, "command line")
    scene = scene.with_overrides(render=render, environment=env)
    mat = _material_flags(args)
    if mat:
        objs = []
        for i, o in enumerate(scene.objects):
            m = o.material
            fields = {
                "model": m.model,
                "kr": list(m.kr),
                "lod": m.lod,
                "roughness": m.roughness,
                "samples": m.samples,
                "filtered": m.filtered,
                **mat,
            }
            objs.append(
                replace(
                    o, material=parse_material(fields, f"objects[{i}].material", "command line")
                )
            )
        scene = replace(scene, objects=tuple(objs))
    return scene


def _material_flags(args: argparse.Namespace) -> dict[str, Any]:
    mat: dict[str, Any] = {}
    if args.material:
        mat["model"] = args.material
    if args.kr:
        if args.kr in KR_PRESETS:
            mat["kr"] = args.kr
        else:
            try:
                mat["kr"] = [float(v) for v in args.kr.split(",")]
            except ValueError:
                raise SceneError(
                    f"command line: --kr: expected a preset "
                    f"({', '.join(KR_PRESETS)}) or R,G,B, got {args.kr!r}"
                ) from None
    if args.roughness is not None:
        mat["roughness"] = args.roughness
    if args.lod is not None:
        mat["lod"] = args.lod
    if getattr(args, "mc_samples", None) is not None:
        mat["samples"] = args.mc_samples
    if getattr(args, "no_fis", False):
        mat["filtered"] = False
    return mat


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


def cmd_render(args: argparse.Namespace) -> int:
    from .renderer import Renderer

    scene = load_scene(args.scene) if args.scene else default_scene()
    scene = _overrides(args, scene)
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


def cmd_compare_gl(args: argparse.Namespace) -> int:
    from .compare import compare_gl, heatmap

    scene = load_scene(args.scene) if args.scene else default_scene()
    scene = _overrides(args, scene)
    outs = {k: Path(f"{args.output}-{k}.png") for k in ("vulkan", "opengl", "diff")}
    for p in outs.values():
        check_writable(p)
    if args.frames < 1:
        raise SceneError("command line: --frames: must be at least 1")
    c = compare_gl(scene, frames=args.frames)
    d = c.difference
    write_png(outs["vulkan"], c.vulkan)
    write_png(outs["opengl"], c.opengl)
    write_png(outs["diff"], heatmap(d.diff))
    w, h = scene.render.width, scene.render.height
    print(f"scene {scene.name} {w}x{h}, samples {scene.render.samples}, color {scene.render.color}")
    print(f"  max |diff|       {d.max_abs}/255")
    print(f"  mean |diff|      {d.mean_abs:.4f}/255")
    print(f"  pixels differing {100 * d.share_differing:.3f}%")
    print(f"  PSNR             {d.psnr_db:.2f} dB")
    print(f"  FLIP mean        {d.flip_mean:.5f}")
    print(
        f"  frame time       Vulkan {c.vulkan_ms:.2f} ms, OpenGL {c.opengl_ms:.2f} ms "
        f"(median of {args.frames}; ratio {c.opengl_ms / c.vulkan_ms:.2f})"
    )
    print("wrote " + ", ".join(str(p) for p in outs.values()))
    return 0


def _numbers(text: str, flag: str, kind: type = float) -> tuple:
    try:
        values = tuple(kind(v) for v in text.split(","))
    except ValueError:
        raise SceneError(
            f"command line: {flag}: expected comma-separated numbers, got {text!r}"
        ) from None
    if not values:
        raise SceneError(f"command line: {flag}: no values")
    return values


def cmd_accuracy(args: argparse.Namespace) -> int:
    from .accuracy import METHOD_NAMES, default_methods, markdown_table, plot, run_accuracy
    from .environment import assets_dir

    scene = load_scene(args.scene or assets_dir() / "scenes" / "accuracy.toml")
    if args.env:
        scene_from_dict({"environment": {"source": args.env}}, "command line")
        scene = scene.with_overrides(environment={"source": args.env})
    rough = _numbers(args.roughness, "--roughness")
    if not all(0 <= r <= 1 for r in rough):
        raise SceneError(f"command line: --roughness: values must be in [0, 1], got {rough}")
    names = tuple(args.methods.split(","))
    bad = [n for n in names if n not in METHOD_NAMES]
    if bad:
        raise SceneError(
            f"command line: --methods: unknown {', '.join(bad)}; allowed: {', '.join(METHOD_NAMES)}"
        )
    mc = _numbers(args.mc_samples, "--mc-samples", int)
    pre = _numbers(args.prefilter_samples, "--prefilter-samples", int)
    if not (
        8 <= args.size <= 2048
        and 1 <= args.reference_samples <= 1 << 22
        and args.frames >= 1
        and all(1 <= n <= 4096 for n in mc)
    ):
        raise SceneError(
            "command line: --size in [8, 2048], --reference-samples in "
            "[1, 4194304], --frames >= 1, --mc-samples in [1, 4096]"
        )
    outs = {k: Path(f"{args.output}.{k}") for k in ("md", "csv", "png")}
    for p in outs.values():
        check_writable(p)
    say = None if args.quiet else (lambda m: print(f"vkenv accuracy: {m}", file=sys.stderr))
    rows, refs = run_accuracy(
        scene,
        methods=default_methods(names, mc, pre),
        roughness=rough,
        size=args.size,
        reference_samples=args.reference_samples,
        frames=args.frames,
        progress=say,
    )
    from .accuracy import write_csv

    src = scene.environment.source
    title = f"{scene.name}, environment {src}, {args.size}x{args.size}"
    table = markdown_table(rows, refs)
    header = (
        f"# Accuracy: {title}\n\nGenerated by `vkenv accuracy` (reference: "
        f"{args.reference_samples} x 2 samples; frame times: median of {args.frames}).\n\n"
        f"![error against time]({outs['png'].name})\n\n"
    )
    atomic_write(outs["md"], lambda p: p.write_text(header + table))
    write_csv(rows, outs["csv"])
    plot(rows, outs["png"], title)
    print("wrote " + ", ".join(str(p) for p in outs.values()))
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    from .plan import format_plan
    from .prepare import prepare

    scene = load_scene(args.scene) if args.scene else default_scene()
    scene = _overrides(args, scene)
    floats = Path(args.output).suffix.lower() in FLOAT_OUTPUT_SUFFIXES
    plan = prepare(scene, float_output=floats, everything=args.everything).plan
    print(
        f"plan for {scene.name} ({scene.render.width}x{scene.render.height}, "
        f"{len(scene.objects)} objects{', everything on' if args.everything else ''}):"
    )
    print(format_plan(plan))
    return 0


def cmd_devices(args: argparse.Namespace) -> int:
    from .gpu.context import choose_device, list_devices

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
        print(f"{mark} {d.index}: {d.name} [{d.type}, Vulkan {d.api_version}]{seam}{extra}")
    if chosen is None:
        print(f"no device used: {reason}")
        return 1
    print(
        "* = used by default (lavapipe unless --device or VKENV_DEVICE names another)"
        if args.device is None
        else f"* = selected by --device {args.device}"
    )
    return 0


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


if __name__ == "__main__":
    sys.exit(main())
