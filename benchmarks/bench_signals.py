#!/usr/bin/env python3
"""How fast SIGINT and SIGTERM end vkenv's work: prints the median and worst response
(signal sent to process gone) over several runs of each case (never asserts).

    .venv/bin/python benchmarks/bench_signals.py [--repeat N]

Cases: a 400-frame turntable of numbered PNGs, signalled once frames are being written;
a 65536-sample GGX prefilter of a 256² cube (tens of seconds of GPU work, which was one
submission a level and took 37.8 s to answer Ctrl-C), signalled 4 s in; one frame of the
default scene with the mc model at 4096 samples a pixel (over a minute, drawn in bands
of rows), signalled 4 s in. Each run also
checks what the signal must leave: exit 130 / 143 and no file in the output folder.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {
    "turntable 400 frames": ["--turntable", "400", "--size", "32x24", "-o", "f/x.png"],
    "prefilter 65536 samples": [
        "--material", "prefiltered", "--roughness", "0.05", "--prefilter-samples", "65536",
        "--env-size", "256", "--size", "32x24", "-o", "p.png",
    ],
    "mc frame 4096 samples": [
        "--material", "mc", "--mc-samples", "4096", "--roughness", "0.3", "-o", "mc.png",
    ],
}  # fmt: skip


def once(args: list[str], sig: int) -> tuple[float, bool]:
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, VKENV_VALIDATION="0")
        p = subprocess.Popen(
            [sys.executable, "-m", "vkenv.cli", "render", *args],
            cwd=d,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        if "--turntable" in args:
            while not (Path(d, "f").is_dir() and len(os.listdir(Path(d, "f"))) >= 5):
                time.sleep(0.02)
        else:
            time.sleep(4)
        t0 = time.perf_counter()
        p.send_signal(sig)
        p.wait()
        took = time.perf_counter() - t0
        clean = p.returncode == 128 + sig and not any(Path(d).rglob("*.*"))
        return took, clean


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", help="one case name")
    a = ap.parse_args()
    print(f"{'case':28s} {'signal':8s} {'median s':>9s} {'worst s':>8s}  clean")
    for name, args in CASES.items():
        if a.only and name != a.only:
            continue
        for sig in (signal.SIGINT, signal.SIGTERM):
            runs = [once(args, sig) for _ in range(a.repeat)]
            times = [t for t, _ in runs]
            clean = sum(c for _, c in runs)
            print(
                f"{name:28s} {sig.name:8s} {statistics.median(times):9.3f} {max(times):8.3f}"
                f"  {clean}/{a.repeat}",
                flush=True,
            )


if __name__ == "__main__":
    main()
