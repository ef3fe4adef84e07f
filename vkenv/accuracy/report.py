"""The accuracy report's outputs: CSV, the Markdown table, and the error-time plot."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from .measure import Reference, Row
from .methods import ACCURACY_METHODS


def write_csv(rows: list[Row], path: Path) -> Path:
    from ..images import atomic_write

    def save(p: Path) -> None:
        with open(p, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(Row.FIELDS)
            for r in rows:
                w.writerow([getattr(r, k) if getattr(r, k) is not None else "" for k in Row.FIELDS])

    return atomic_write(path, save)


def markdown_table(rows: list[Row], refs: list[Reference]) -> str:
    head = (
        "| method | parameter | roughness | RMSE | rel. RMSE | max error | FLIP | energy | "
        "non-finite | frame ms | prefilter ms |"
    )
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        pre = f"{r.prefilter_ms:.0f}" if r.prefilter_ms is not None else ""
        lines.append(
            f"| {r.method} | {r.parameter}={r.value:g} | {r.roughness:g} | "
            f"{r.rmse:.4g} | {r.rel_rmse:.4f} | {r.max_error:.4g} | {r.flip:.4f} | "
            f"{r.energy:.3f} | {r.nonfinite} | {r.frame_ms:.2f} | {pre} |"
        )
    noise = ", ".join(f"{ref.roughness:g}: {100 * ref.noise:.3f}%" for ref in refs)
    lines += ["", f"Reference noise (relative RMS, per roughness): {noise}."]
    return "\n".join(lines) + "\n"


def pareto(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The (time, error) points no other point beats in both, sorted by time."""
    front, best = [], math.inf
    for t, e in sorted(points):
        if e < best:
            front.append((t, e))
            best = e
    return front


def plot(rows: list[Row], path: Path, title: str) -> Path:
    """Log-log error against frame time: one panel per roughness, one curve per method
    (its parameter sweep), the Pareto front dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter

    from ..images import atomic_write

    rough = sorted({r.roughness for r in rows})
    fig, axes = plt.subplots(
        1, len(rough), figsize=(3.6 * len(rough), 3.8), sharey=True, squeeze=False
    )
    for ax, rv in zip(axes[0], rough, strict=True):
        sel = [r for r in rows if r.roughness == rv]
        for name, spec in ACCURACY_METHODS.items():
            # In parameter order, so each curve traces its method's sweep.
            pts = [
                (r.frame_ms, r.rel_rmse)
                for r in sorted(sel, key=lambda r: r.value)
                if r.method == name
            ]
            if pts:
                ax.plot(*zip(*pts, strict=True), "o-", ms=3, lw=1, color=spec.colour, label=name)
        front = pareto([(r.frame_ms, r.rel_rmse) for r in sel])
        ax.plot(*zip(*front, strict=True), "k--", lw=1, alpha=0.6, label="Pareto front")
        ax.set_xscale("log")
        ax.set_yscale("log")
        # Plain numbers on the time axis: "3" rather than an overlapping "3x10^0".
        ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(FormatStrFormatter("%g"))
        ax.set_title(f"roughness {rv:g}")
        ax.set_xlabel("frame time (ms)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("relative RMSE vs GGX ground truth")
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()

    def save(p: Path) -> None:
        fig.savefig(p, format="png", dpi=110)

    try:
        return atomic_write(path, save)
    finally:
        plt.close(fig)
