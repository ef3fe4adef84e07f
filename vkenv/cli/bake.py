"""``vkenv bake``: the environment's cube, its mip chain and its GGX-prefiltered levels, as
KTX 2.0 files (for engines) and as one image per face and level (for looking at)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import ImageError
from .commands import command_help
from .flags import add_scene_flags, apply_flags, base_scene


def add_bake_parser(sub: Any) -> None:
    b = sub.add_parser(
        "bake",
        help=command_help("bake"),
        description="Write the scene's environment as the renderer builds it: "
        "DIR/cube.ktx2 (every mip level), DIR/prefiltered.ktx2 (the GGX-prefiltered "
        "levels, their roughness in the key 'vkenv.roughness'), and with --faces one image "
        "per face and level under DIR/cube/LEVEL/ and DIR/prefiltered/LEVEL/.",
    )
    b.add_argument(
        "scene", nargs="?", help="scene TOML file or glTF file (default: the shipped scene)"
    )
    add_scene_flags(b)
    b.add_argument("-o", "--output", default="bake", help="output folder (made if missing)")
    b.add_argument(
        "--faces",
        action="store_true",
        help="also write every face of every level: .png (8-bit) or .exr (float)",
    )
    b.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def _face_images(folder: Path, levels: list[Any], hdr: bool) -> int:
    """Every face of every level, landing together (or none on a failure or signal)."""
    from ..cubemap import FACE_NAMES
    from ..images import OutputSet, write_float, write_png

    count = 0
    with OutputSet() as faces:
        for k, level in enumerate(levels):
            d = folder / str(k)
            d.mkdir(parents=True, exist_ok=True)
            for face, name in zip(level, FACE_NAMES, strict=True):
                if hdr:
                    write_float(d / f"{name}.exr", face[..., :3].astype("float32"), into=faces)
                else:
                    write_png(d / f"{name}.png", face[..., :3], faces)
                count += 1
    return count


def cmd_bake(args: argparse.Namespace) -> int:
    from ..ktx2 import write_cube
    from ..renderer import Renderer

    scene = base_scene(args)
    scene = apply_flags(args, scene)
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise ImageError(f"{out}: output exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    with Renderer(scene, device=args.device, everything=True) as r:
        cube = [r.cube.read_level(k) for k in range(r.cube.levels)]
        pre = r.prefiltered
        pre_levels = [pre.read_level(k) for k in range(pre.levels)]
        rough = ",".join(
            f"{pre.layout.roughness(pre.layout.first + k):.6g}" for k in range(pre.levels)
        )
        fmt = r.cube.format
    write_cube(out / "cube.ktx2", cube, fmt)
    write_cube(out / "prefiltered.ktx2", pre_levels, "rgba16f", {"vkenv.roughness": rough})
    images = 0
    if args.faces:
        images += _face_images(out / "cube", cube, fmt in ("rgba16f", "rgba32f"))
        images += _face_images(out / "prefiltered", pre_levels, True)
    if not args.quiet:
        n = cube[0].shape[1]
        extra = f", {images} face images" if images else ""
        print(
            f"wrote {out}/cube.ktx2 ({n}² {fmt}, {len(cube)} levels), "
            f"{out}/prefiltered.ktx2 ({len(pre_levels)} levels, roughness {rough}){extra}",
            file=sys.stdout,
        )
    return 0
