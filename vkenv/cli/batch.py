"""``vkenv batch``: a sweep of cameras, environments, materials and shapes rendered into
a dataset folder (`vkenv.batch`), on a local pool or a Ray cluster."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import SceneError
from .commands import command_help
from .flags import _size
from .render import add_output_flags, check_output_flags


def add_batch_parser(sub: Any) -> None:
    b = sub.add_parser(
        "batch",
        help=command_help("batch"),
        description="Render every frame of a sweep file into FOLDER: frame_NNNNN.png (and "
        ".exr of the AOVs the sweep names, depth images and masks its [dataset] table asks "
        "for), and transforms.json, each frame's camera (intrinsics, camera-to-world) as "
        "nerfstudio and instant-ngp read it; a sweep of several variants gets a folder and a "
        "manifest a variant (variant_NNN/). Frames already in FOLDER are skipped, so an "
        "interrupted batch resumes. The sweep file's format: docs/batch.md.",
    )
    b.add_argument("sweep", help="sweep TOML file")
    b.add_argument("-o", "--output", required=True, metavar="FOLDER", help="dataset folder")
    b.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes (or Ray actors), each with its own device (default: one a "
        "core for 16 frames a core or more, else one; on Ray, one for every two of the "
        "cluster's CPUs)",
    )
    b.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="shard the sweep over a Ray cluster: its address (host:port, or auto for the "
        "one this machine runs; local starts one in this process)",
    )
    b.add_argument(
        "--chunk", type=int, default=4, metavar="N", help="frames a worker renders at a time"
    )
    b.add_argument(
        "--size",
        type=_size,
        metavar="WxH",
        help="every frame's size, e.g. 800x800 (default: the scene's)",
    )
    add_output_flags(b)
    b.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def cmd_batch(args: argparse.Namespace) -> int:
    from ..batch import load_sweep, pending, run
    from ..progress import progress

    check_output_flags(args)
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise SceneError(f"command line: --workers: must be in [1, 256], got {args.workers}")
    if not 1 <= args.chunk <= 4096:
        raise SceneError(f"command line: --chunk: must be in [1, 4096], got {args.chunk}")
    if args.size is not None:
        from ..schema import Where, check_value, specs
        from ..settings import RenderSettings

        at, fields = Where("command line", ""), specs(RenderSettings)
        for key, v in zip(("width", "height"), args.size, strict=True):
            check_value(fields[key], v, at, "--size")
    sweep = load_sweep(args.sweep, args.size)
    folder = Path(args.output)
    if folder.exists() and not folder.is_dir():
        raise SceneError(f"{folder}: the output must be a folder")
    todo = len(pending(sweep, folder))
    with progress(todo, f"batch {folder.name}", unit="frame") as bar:
        summary = run(
            sweep,
            folder,
            workers=args.workers,
            ray_address=args.ray,
            png_level=args.png_level,
            durability=args.durability,
            chunk=args.chunk,
            on_frame=lambda _: bar.update(1),
        )
    if not args.quiet:
        where = f"on Ray ({args.ray})" if args.ray else "locally"
        written = [str(p) for p in summary["manifests"]]
        if len(written) > 1:  # one a variant, and the index
            n, first, index = len(written) - 1, written[0], written[-1]
            what = f"{n} manifests, one a variant ({first} ...), and {index}"
        else:
            what = written[0]
        print(
            f"rendered {summary['rendered']} frames {where}, skipped {summary['skipped']} "
            f"already there, {summary['frames_per_second']:.1f} frames/s; wrote {what}",
            file=sys.stdout,
        )
    return 0
