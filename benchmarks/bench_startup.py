#!/usr/bin/env python3
"""How long the command line takes to start: `vkenv --help`, `vkenv render --help`, and a
whole `vkenv render` of a 16x12 picture (start, device, build, one frame, write), each
a fresh process, interleaved, medians of several runs; and what importing vkenv.cli
costs (python -X importtime), its largest modules.

    .venv/bin/python benchmarks/bench_startup.py [--runs 9]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def import_costs(top: int = 8) -> list[tuple[int, str]]:
    """(cumulative microseconds, module) of importing vkenv.cli, the largest first."""
    res = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import vkenv.cli"],
        capture_output=True,
        text=True,
        check=True,
    )
    rows = []
    for line in res.stderr.splitlines():
        parts = line.split("|")
        if len(parts) == 3 and parts[1].strip().isdigit():
            rows.append((int(parts[1]), parts[2].strip()))
    return sorted(rows, reverse=True)[:top]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=9)
    args = p.parse_args()
    cli = [sys.executable, "-m", "vkenv.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "x.png")
        cases = {
            "vkenv --help": [*cli, "--help"],
            "vkenv render --help": [*cli, "render", "--help"],
            "vkenv render (16x12)": [*cli, "render", "--size", "16x12", "-o", out],
        }
        times: dict[str, list[float]] = {k: [] for k in cases}
        timed(cases["vkenv render (16x12)"])  # warm the file cache and the shader cache
        for _ in range(args.runs):
            for name, argv in cases.items():
                times[name].append(timed(argv))
    print(f"{os.cpu_count()} cores, {args.runs} runs each, interleaved")
    print("| command | median s | min s |\n|---|---|---|")
    for name, t in times.items():
        print(f"| {name} | {statistics.median(t):.3f} | {min(t):.3f} |")
    print("\nimporting vkenv.cli, the largest (cumulative ms):")
    for us, name in import_costs():
        print(f"  {us / 1e3:7.1f}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
