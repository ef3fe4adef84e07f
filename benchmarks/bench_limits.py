#!/usr/bin/env python3
"""Peak memory and time at each input's limit: prints one row per case (never asserts).

    .venv/bin/python benchmarks/bench_limits.py [--budget SIZE] [--only NAME ...]

Each case is one `vkenv render` of a 64x48 picture in its own process, so its peak
resident set (VmHWM of the child) is the case's own; the first row is a plain render, the
process's own footprint (Python, numpy, the Vulkan driver), which the estimates leave
out: a case's peak less that baseline should stay under its estimate. The estimate is what
`vkenv.budget` predicted before allocating (printed by the render with
``VKENV_BUDGET_REPORT=1``); a case the budget refuses prints its one-line error instead.
The inputs: a 2M-triangle OBJ without normals (made here, 76 MB), procedural skies of
512² to the largest face the budget admits, a sphere at the validator's largest
tessellation, and a constant 16384x8192 EXR and Radiance HDR (the decoder's pixel limit).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def make_obj(path: Path, n: int = 1000) -> int:
    """A UV sphere of n x n vertices without normals: 2 n (n - 1) triangles."""
    th = np.linspace(0, np.pi, n)
    ph = np.linspace(0, 2 * np.pi, n + 1)[:-1]
    t, p = np.meshgrid(th, ph, indexing="ij")
    v = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    i, j = np.arange(n - 1)[:, None], np.arange(n)[None, :]
    a, b, c, d = i * n + j, i * n + (j + 1) % n, (i + 1) * n + j, (i + 1) * n + (j + 1) % n
    f = np.concatenate([np.stack([a, c, b], -1), np.stack([b, c, d], -1)]).reshape(-1, 3) + 1
    with open(path, "w") as out:
        out.write("".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in v))
        out.write("".join(f"f {p} {q} {r}\n" for p, q, r in f))
    return len(f)


def make_equirects(folder: Path) -> dict[str, Path]:
    from vkenv.images import MAX_PIXELS, encode_rgbe, write_float

    h = int((MAX_PIXELS // 2) ** 0.5)
    w = 2 * h
    rgb = np.full((h, w, 3), 0.5, np.float32)
    exr, hdr = folder / "big.exr", folder / "big.hdr"
    write_float(exr, rgb)
    hdr.write_bytes(encode_rgbe(rgb))
    return {"exr": exr, "hdr": hdr}


# VmHWM, not ru_maxrss: Linux carries a parent's ru_maxrss into a child across exec
WRAP = (
    "import sys\n"
    "from vkenv.cli import main\n"
    "rc = main(sys.argv[1:])\n"
    "hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0]\n"
    "print(f'peak={hwm.split()[1]}', file=sys.stderr)\n"
    "sys.exit(rc)\n"
)


def run(args: list[str], env: dict[str, str]) -> tuple[float, int, str, str]:
    """Seconds, peak RSS (bytes), the budget's estimate and the error line (if it failed)
    of one vkenv command, in a process of its own."""
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", WRAP, *args], capture_output=True, text=True, env=env)
    took = time.perf_counter() - t0
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    peak = next((int(ln[5:]) * 1024 for ln in lines if ln.startswith("peak=")), 0)
    reported = [ln[len("vkenv: budget: ") :].rsplit(" ~", 1) for ln in lines if "budget: " in ln]
    sizes = [(float(mib.split()[0]), field) for field, mib in reported if mib.endswith("MiB")]
    big = max(sizes, default=None)
    estimate = f"{big[0]:.0f} ({Path(big[1]).name})" if big else ""
    error = next((ln for ln in lines if ln.startswith("vkenv: error")), "")
    return took, peak, estimate, error


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", help="VKENV_MEMORY_BUDGET for every case (default: its own)")
    ap.add_argument("--only", nargs="*", help="case names to run")
    a = ap.parse_args()
    env = dict(os.environ, VKENV_BUDGET_REPORT="1", VKENV_VALIDATION="0")
    if a.budget:
        env["VKENV_MEMORY_BUDGET"] = a.budget
    tmp = Path(tempfile.mkdtemp(prefix="vkenv-limits-"))
    out = str(tmp / "out.png")
    small = ["--size", "64x48", "-q", "-o", out]
    cases: list[tuple[str, list[str]]] = []
    want = set(a.only or [])

    def case(name: str, args: list[str]) -> None:
        if not want or any(name.startswith(w) for w in want):
            cases.append((name, args))

    case("baseline (default scene, shipped 256² sky)", ["render", *small])
    if not want or "obj-2M" in want:
        tri = make_obj(tmp / "big.obj")
        (tmp / "mesh.toml").write_text(f'[[objects]]\nmesh = "{tmp / "big.obj"}"\n')
        case(f"obj-2M ({tri} triangles, no normals)", [str(tmp / "mesh.toml"), *small])
    for n in (512, 768, 1024, 2048, 4096, 16384):
        case(f"sky {n}²", ["render", "--env", "sky", "--env-size", str(n), *small])
    case("sky-hdr 1024²", ["render", "--env", "sky-hdr", "--env-size", "1024", *small])
    (tmp / "seg.toml").write_text('[[objects]]\nshape = "sphere"\nsegments = 4096\n')
    case("sphere segments 4096", [str(tmp / "seg.toml"), *small])
    if not want or any(k.startswith("equirect") for k in want):
        eq = make_equirects(tmp)
        for k, p in eq.items():
            case(f"equirect {k} 16384x8192", ["render", "--env", str(p), *small])
    print(f"{'case':44s} {'seconds':>8s} {'peak RSS MiB':>13s}  largest estimate MiB / error")
    for name, args in cases:
        if args[0] != "render":
            args = ["render", *args]
        took, peak, estimate, error = run(args, env)
        print(f"{name:44s} {took:8.2f} {peak / 2**20:13.0f}  {estimate} {error}", flush=True)


if __name__ == "__main__":
    main()
