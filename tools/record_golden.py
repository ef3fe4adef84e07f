#!/usr/bin/env python3
"""Record the SHA-256 of every picture in the golden matrix (tests/golden.py) on this
build, into tests/golden-hashes.json. Run it only when a change is *meant* to change
pictures, and say which and why in the commit.

.venv/bin/python tools/record_golden.py
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import golden  # noqa: E402

from vkenv import Renderer  # noqa: E402
from vkenv.gpu import Context  # noqa: E402


def main() -> int:
    hashes = {}
    with tempfile.TemporaryDirectory() as tmp, Context() as ctx:
        device = golden.device_name(ctx.info)
        for name, scene, options in golden.cases(golden.write_equirects(Path(tmp))):
            with Renderer(scene, context=ctx, **options) as r:
                hashes[name] = golden.digest(r.render())
            print(f"{hashes[name][:16]}  {name}")
        with Context() as ctx2:
            compute = {"reference integrator": golden.digest(golden.reference_output(ctx2))}
    record = {**golden.machine(), "device": device, "hashes": hashes, "compute": compute}
    golden.HASHES.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {golden.HASHES.relative_to(ROOT)}: {len(hashes)} pictures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
