#!/usr/bin/env python3
"""Write the shipped procedural environments to assets/env/<name>/<face>.(png|exr).

    python3 tools/make_assets.py

The files are what `vkenv.environment.generate_faces` computes at the shipped size; they
exist so that the default render does not spend a second generating them, and
tests/test_environment.py checks that they still equal the generator's output.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import cubemap  # noqa: E402
from vkenv.environment import HDR_PROCEDURAL, PROCEDURAL, SHIPPED_SIZE, generate_faces  # noqa: E402
from vkenv.images import write_float, write_png  # noqa: E402


def main() -> int:
    for name in PROCEDURAL:
        folder = ROOT / "assets" / "env" / name
        folder.mkdir(parents=True, exist_ok=True)
        faces = generate_faces(name, SHIPPED_SIZE).faces
        for f, face in zip(cubemap.FACE_NAMES, faces, strict=True):
            if name in HDR_PROCEDURAL:
                write_float(folder / f"{f}.exr", face)
            else:
                write_png(folder / f"{f}.png", face)
        print(f"wrote assets/env/{name}/ ({SHIPPED_SIZE}x{SHIPPED_SIZE} faces)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
