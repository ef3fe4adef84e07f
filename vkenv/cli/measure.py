"""``vkenv compare-gl`` and ``vkenv accuracy``: the commands that measure."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import SceneError
from ..images import OutputSet, check_writable, write_png
from ..scenefile import load_scene, scene_from_dict
from .commands import command_help
from .flags import add_scene_flags, apply_flags, base_scene


def add_compare_parser(sub: Any) -> None:
    """The ``compare-gl`` subcommand and its flags."""
    c = sub.add_parser(
        "compare-gl",
        help=command_help("compare-gl"),
        description="Render a scene through Vulkan and through the lecture's "
        "GLSL 400 shaders on OpenGL (EGL), write both images and their "
        "difference, and print the figures and both frame times.",
    )
    c.add_argument("scene", nargs="?", help="scene TOML file or glTF file (.gltf, .glb)")
    add_scene_flags(c)
    c.add_argument(
        "-o",
        "--output",
        default="compare",
        help="prefix of the PNGs written: PREFIX-vulkan.png, PREFIX-opengl.png, "
        "PREFIX-diff.png (default: compare)",
    )
    c.add_argument("--frames", type=int, default=5, help="timed frames per backend (median)")
    c.add_argument(
        "--max-diff",
        type=int,
        metavar="N",
        help="fail (exit status 3) if any pixel differs by more than N/255",
    )
    c.add_argument(
        "--max-share",
        type=float,
        metavar="PERCENT",
        help="fail (exit status 3) if more than PERCENT%% of pixels differ at all",
    )
    c.add_argument(
        "--json", metavar="FILE", help="also write the figures as JSON to FILE (- for stdout)"
    )


def _add_scene_report_flags(a: Any) -> None:
    """``accuracy --scene``: the whole scene against the path tracer, and its flags."""
    a.add_argument(
        "--scene",
        dest="whole_scene",
        action="store_true",
        help="measure the whole scene (default: the default scene) against a path tracer "
        "instead: the environment alone, prefiltered, dynamic maps with 1-3 bounces and "
        "traced reflections (1-4 bounces, 1-1024 paths), overall, where objects reflect "
        "each other and where they reflect themselves; writes PREFIX.md, .csv, .png",
    )
    a.add_argument(
        "--pbr",
        action="store_true",
        help="measure the glTF material (pbr) against the path tracer's principled BSDF "
        "instead: a gold metal and a red dielectric sphere at roughness 0 to 1, with and "
        "without multiple scattering, beside the path tracer's noise (--env: the "
        "environment, default studio); writes PREFIX.md, .csv, .png",
    )
    a.add_argument("--paths", type=int, default=256, help="with --scene or --pbr: paths a pixel")
    a.add_argument(
        "--truth-brdf",
        choices=("auto", "principled", "own"),
        default="auto",
        help="with --scene or --pbr: the path tracer's BSDF for the glTF material: Mitsuba's "
        "principled (Disney's diffuse), or the metal-rough BRDF itself as traced rays shade "
        "it, single scattering (own: the scene's glTF materials then render without multiple "
        "scattering too; slow in Mitsuba's scalar variant: VKENV_TRUTH_VARIANT=llvm_ad_rgb "
        "runs it 100x faster); auto: own where Mitsuba runs an llvm or cuda variant "
        "(VKENV_TRUTH_VARIANT, or unset with an LLVM >= 16 found), else principled",
    )
    a.add_argument(
        "--rows",
        choices=("all", "maps", "traced"),
        default="all",
        help="with --scene: every approximation (all), or leave out the traced rows (maps), "
        "or keep only the environment alone and the traced rows (traced)",
    )


def add_accuracy_parser(sub: Any) -> None:
    """The ``accuracy`` subcommand and its flags."""
    a = sub.add_parser(
        "accuracy",
        help=command_help("accuracy"),
        description="Measure the lecture's blurred-mip methods, per-pixel "
        "Monte Carlo and the GGX-prefiltered map against the GGX ground "
        "truth over a dense roughness sweep; write a Markdown report whose headline is each "
        "method's worst case over the sweep, a CSV of every measurement, the worst case "
        "against frame time (PREFIX.png) and the error against roughness "
        "(PREFIX-roughness.png).",
    )
    a.add_argument("scene", nargs="?", help="scene TOML file (default: one sphere in the sky)")
    _add_scene_report_flags(a)
    a.add_argument("--env", help="environment, as for render")
    a.add_argument("--size", type=int, default=128, help="image size in pixels (square)")
    a.add_argument(
        "--roughness",
        default="sweep",
        help="roughness values: 'sweep' (every 0.02 from 0.02 to 1, and the roughness of "
        "each prefiltered level), a comma-separated list, or START:STOP:STEP",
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


def _print_comparison(scene: Any, c: Any, frames: int, out: Any) -> None:
    d, r = c.difference, scene.render
    print(
        f"scene {scene.name} {r.width}x{r.height}, samples {r.samples}, color {r.color}", file=out
    )
    print(f"  max |diff|       {d.max_abs}/255", file=out)
    print(f"  mean |diff|      {d.mean_abs:.4f}/255", file=out)
    print(
        f"  pixels differing {100 * d.share_differing:.3f}% (by at most {d.max_abs}/255)",
        file=out,
    )
    print(f"  PSNR             {d.psnr_db:.2f} dB", file=out)
    print(f"  FLIP mean        {d.flip_mean:.5f}", file=out)
    print(
        f"  frame time       Vulkan {c.vulkan_ms:.2f} ms, OpenGL {c.opengl_ms:.2f} ms "
        f"(median of {frames}; OpenGL takes {c.opengl_ms / c.vulkan_ms:.2f}x Vulkan's time)",
        file=out,
    )


def _comparison_json(
    scene: Any, c: Any, max_diff: Any, share: Any, passed: bool, outs: dict
) -> str:
    import json

    d = c.difference
    figures = {
        "scene": scene.name,
        "width": scene.render.width,
        "height": scene.render.height,
        "samples": scene.render.samples,
        "max_abs": int(d.max_abs),
        "mean_abs": float(d.mean_abs),
        "share_differing": float(d.share_differing),
        "psnr_db": float(d.psnr_db),
        "flip_mean": float(d.flip_mean),
        "vulkan_ms": float(c.vulkan_ms),
        "opengl_ms": float(c.opengl_ms),
        "max_diff": max_diff,
        "max_share_percent": share,
        "passed": passed,
        "images": {k: str(p) for k, p in outs.items()},
    }
    return json.dumps(figures, indent=1) + "\n"


def cmd_compare_gl(args: argparse.Namespace) -> int:
    from ..errors import require
    from ..images import missing_folders_made

    require("gl", "the OpenGL comparison")
    scene = apply_flags(args, base_scene(args))
    with missing_folders_made(f"{args.output}-vulkan.png"):  # removed again on a failure
        return _compare_gl(args, scene)


def _compare_gl(args: argparse.Namespace, scene: Any) -> int:
    from ..compare import compare_gl, heatmap

    outs = {k: Path(f"{args.output}-{k}.png") for k in ("vulkan", "opengl", "diff")}
    for p in outs.values():
        check_writable(p)
    if args.frames < 1:
        raise SceneError("command line: --frames: must be at least 1")
    if args.max_diff is not None and not 0 <= args.max_diff <= 255:
        raise SceneError(f"command line: --max-diff: must be in [0, 255], got {args.max_diff}")
    share = args.max_share
    if share is not None and not (math.isfinite(share) and 0 <= share <= 100):
        raise SceneError(f"command line: --max-share: must be in [0, 100], got {share:g}")
    if args.json and args.json != "-":
        check_writable(args.json)
    c = compare_gl(scene, frames=args.frames, device=args.device)
    d = c.difference
    with OutputSet() as images:  # the pictures (and the JSON) land together or none
        write_png(outs["vulkan"], c.vulkan, images)
        write_png(outs["opengl"], c.opengl, images)
        write_png(outs["diff"], heatmap(d.diff), images)
        out = sys.stderr if args.json == "-" else sys.stdout  # stdout: the JSON only
        _print_comparison(scene, c, args.frames, out)
        failed = []
        if args.max_diff is not None and d.max_abs > args.max_diff:
            failed.append(f"max |diff| {d.max_abs}/255 > --max-diff {args.max_diff}")
        if share is not None and 100 * d.share_differing > share:
            failed.append(
                f"{100 * d.share_differing:.3f}% of pixels differ > --max-share {share:g}%"
            )
        if args.json:
            text = _comparison_json(scene, c, args.max_diff, share, not failed, outs)
            if args.json != "-":
                images.write(Path(args.json), lambda p: p.write_text(text))
    if args.json == "-":
        sys.stdout.write(text)
    print("wrote " + ", ".join(str(p) for p in outs.values()), file=out)
    if failed:
        print("vkenv: compare-gl: " + "; ".join(failed), file=sys.stderr)
        return 3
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


def _roughness(text: str, face_size: int = 256) -> tuple[float, ...]:
    """``sweep`` (with the levels of a ``face_size`` cube), a list, or START:STOP:STEP
    (both ends included)."""
    from ..accuracy import roughness_sweep

    if text == "sweep":
        return roughness_sweep(face_size=face_size)
    if ":" in text:
        parts = _numbers(text.replace(":", ","), "--roughness")
        if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
            raise SceneError(f"command line: --roughness: expected START:STOP:STEP, got {text!r}")
        start, stop, step = parts
        n = math.floor((stop - start) / step + 1e-9) + 1
        return tuple(round(start + i * step, 6) for i in range(n))
    return _numbers(text, "--roughness")


def _accuracy_inputs(args: argparse.Namespace, scene: Any) -> tuple:
    """The roughness sweep, method names and sample counts the flags give, each checked."""
    from ..accuracy import METHOD_NAMES
    from ..environment import equirect_header
    from ..plan import environment_size

    header = equirect_header(scene.environment.source, scene.base_dir)
    rough = _roughness(args.roughness, environment_size(scene, header)[0])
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
        and all(1 <= n <= 65536 for n in pre)
    ):
        raise SceneError(
            "command line: --size in [8, 2048], --reference-samples in "
            "[1, 4194304], --frames >= 1, --mc-samples in [1, 4096], --prefilter-samples in "
            "[1, 65536]"
        )
    return rough, names, mc, pre


def _accuracy_text(
    args: argparse.Namespace,
    title: str,
    rough: tuple,
    rows: Any,
    refs: Any,
    mirrors: str,
    outs: dict,
) -> str:
    """The report's Markdown: the worst case, the split-sum model's cost, the mirror's level
    of detail, every measurement."""
    from ..accuracy import headline_table, markdown_table, summarise
    from ..accuracy.report import model_cost_table

    return (
        f"# Accuracy: {title}\n\nGenerated by `vkenv accuracy` (reference: "
        f"{args.reference_samples} x 2 samples; frame times: median of {args.frames}), "
        f"over {len(rough)} roughness values from {min(rough):g} to {max(rough):g}.\n\n"
        "## Worst case over the sweep\n\nA method's headline figure is its worst relative "
        "RMSE over every roughness measured; each method's best parameter by that figure is "
        "in bold.\n\n"
        f"{headline_table(summarise(rows))}\n"
        f"![worst case against time]({outs['png'].name})\n\n"
        f"![error against roughness]({outs['sweep'].name})\n\n"
        "## What the split-sum model costs\n\nEvery method above approximates the "
        "split-sum lobe (normal = view = reflected direction). The second pair of columns "
        "measures the same renders against the full GGX BRDF (the pixel's own normal and "
        "view, Smith shadowing, F = 1); the split-sum lobe itself is this far from it:\n\n"
        f"{model_cost_table(refs)}\n"
        f"## The mirror's level of detail\n\n{mirrors}\n"
        "## Every measurement\n\n<details><summary>the full table (also in "
        f"{outs['csv'].name})</summary>\n\n{markdown_table(rows, refs)}\n</details>\n"
    )


def cmd_accuracy(args: argparse.Namespace) -> int:
    from ..accuracy import default_methods, plot, run_accuracy
    from ..environment import assets_dir
    from ..errors import require

    require("report", "vkenv accuracy")
    if args.whole_scene or args.pbr:
        require("truth", "the path-traced ground truth")
        from .truth_reports import cmd_pbr_accuracy, cmd_scene_accuracy

        return cmd_pbr_accuracy(args) if args.pbr else cmd_scene_accuracy(args)

    scene = load_scene(args.scene or assets_dir() / "scenes" / "accuracy.toml")
    if args.env:
        from .flags import _from_cwd

        scene_from_dict({"environment": {"source": args.env}}, "command line")
        scene = scene.with_overrides(environment={"source": _from_cwd(args.env)})
    rough, names, mc, pre = _accuracy_inputs(args, scene)
    outs = {k: Path(f"{args.output}.{k}") for k in ("md", "csv", "png")}
    outs["sweep"] = Path(f"{args.output}-roughness.png")
    for p in outs.values():
        check_writable(p)
    say = None if args.quiet else (lambda m: print(f"vkenv accuracy: {m}", file=sys.stderr))
    from ..accuracy import plot_sweep, write_csv
    from ..accuracy.mirror import mirror_study, mirror_table
    from ..gpu import Context

    with Context(args.device) as ctx:
        rows, refs = run_accuracy(
            scene,
            methods=default_methods(names, mc, pre),
            roughness=rough,
            size=args.size,
            reference_samples=args.reference_samples,
            frames=args.frames,
            progress=say,
            context=ctx,
        )
        if say:
            say("mirror: automatic, point-sampled and supersampled against the pixel-area average")
        study = mirror_study(scene, size=args.size, factor=8, context=ctx)
    mirrors = mirror_table(study, 8)

    src = scene.environment.source
    title = f"{scene.name}, environment {src}, {args.size}x{args.size}"
    text = _accuracy_text(args, title, rough, rows, refs, mirrors, outs)
    with OutputSet() as report:  # the report's four files land together or not at all
        report.write(outs["md"], lambda p: p.write_text(text))
        write_csv(rows, outs["csv"], report)
        plot(rows, outs["png"], title, report)
        plot_sweep(rows, outs["sweep"], title, report)
    print("wrote " + ", ".join(str(p) for p in outs.values()))
    return 0
