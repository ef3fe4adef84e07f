"""The accuracy report's outputs: CSV, the Markdown table, and the error-time plot."""

from __future__ import annotations

import csv
import math
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .measure import Reference, Row
from .methods import ACCURACY_METHODS


@dataclass(frozen=True)
class Summary:
    """One method at one parameter over the whole roughness sweep: its mean and its worst
    relative RMSE (the headline figure), where the worst is, and its median frame time."""

    method: str
    parameter: str
    value: float
    mean: float
    worst: float
    worst_at: float
    frame_ms: float
    prefilter_ms: float | None
    count: int
    worst_brdf: float = math.nan
    mean_brdf: float = math.nan


def summarise(rows: list[Row]) -> list[Summary]:
    """A `Summary` per (method, parameter value), in the order the rows came."""
    groups: dict[tuple, list[Row]] = {}
    for r in rows:
        groups.setdefault((r.method, r.parameter, r.value), []).append(r)
    out = []
    for (method, parameter, value), rs in groups.items():
        worst = max(rs, key=lambda r: r.rel_rmse if math.isfinite(r.rel_rmse) else math.inf)
        pre = [r.prefilter_ms for r in rs if r.prefilter_ms is not None]
        brdf = [r.rel_rmse_brdf for r in rs if math.isfinite(r.rel_rmse_brdf)]
        out.append(
            Summary(
                method,
                parameter,
                value,
                mean=statistics.fmean(r.rel_rmse for r in rs),
                worst=worst.rel_rmse,
                worst_at=worst.roughness,
                frame_ms=statistics.median(r.frame_ms for r in rs),
                prefilter_ms=statistics.median(pre) if pre else None,
                count=len(rs),
                worst_brdf=max(brdf) if brdf else math.nan,
                mean_brdf=statistics.fmean(brdf) if brdf else math.nan,
            )
        )
    return out


def headline_table(summaries: list[Summary]) -> str:
    """Each method's figures over the sweep, the worst case first: the best parameter of
    each method (by its worst case) in bold."""
    best: dict[str, Summary] = {}
    for s in summaries:
        if s.method not in best or s.worst < best[s.method].worst:
            best[s.method] = s
    lines = [
        "| method | parameter | worst rel. RMSE | at roughness | mean rel. RMSE | "
        "worst vs full BRDF | mean vs full BRDF | frame ms | prefilter ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        mark = "**" if best[s.method] is s else ""
        pre = f"{s.prefilter_ms:.0f}" if s.prefilter_ms is not None else ""
        lines.append(
            f"| {mark}{s.method}{mark} | {s.parameter}={s.value:g} | {mark}{s.worst:.4f}{mark} | "
            f"{s.worst_at:g} | {s.mean:.4f} | {s.worst_brdf:.4f} | {s.mean_brdf:.4f} | "
            f"{s.frame_ms:.2f} | {pre} |"
        )
    return "\n".join(lines) + "\n"


def write_csv(rows: list[Row], path: Path, into: Any = None) -> Path:
    """Every row as CSV; with ``into`` (an `OutputSet`) the file joins that set."""
    from ..images import write_file

    def save(p: Path) -> None:
        with open(p, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(Row.FIELDS)
            for r in rows:
                w.writerow([getattr(r, k) if getattr(r, k) is not None else "" for k in Row.FIELDS])

    return write_file(path, save, into)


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


def model_cost_table(refs: list[Reference]) -> str:
    """How far the split-sum lobe (n = v = R) is from the full GGX BRDF (Smith shadowing,
    F = 1) on the same pixels: the error no split-sum method can remove."""
    costs = [r for r in refs if math.isfinite(r.model_cost)]
    if not costs:
        return ""
    worst = max(costs, key=lambda r: r.model_cost)
    lines = [
        f"The split-sum lobe against the full BRDF: worst {worst.model_cost:.4f} (relative "
        f"RMSE) at roughness {worst.roughness:g}, mean "
        f"{statistics.fmean(r.model_cost for r in costs):.4f} over the sweep.",
        "",
        "| roughness | split-sum vs full BRDF | full-BRDF reference noise |",
        "|---|---|---|",
    ]
    lines += [f"| {r.roughness:g} | {r.model_cost:.4f} | {r.brdf_noise:.4f} |" for r in costs]
    return "\n".join(lines) + "\n"


def plot_sweep(rows: list[Row], path: Path, title: str, into: Any = None) -> Path:
    """Relative RMSE against roughness: one panel per method, one curve per parameter."""
    plt = _pyplot()

    names = [n for n in ACCURACY_METHODS if any(r.method == n for r in rows)]
    cols = min(3, len(names))
    nrows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(
        nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), sharey=True, squeeze=False
    )
    for ax, name in zip(axes.flat, names, strict=False):
        sel = [r for r in rows if r.method == name]
        values = sorted({r.value for r in sel})
        cmap = plt.get_cmap("viridis")
        for i, v in enumerate(values):
            pts = sorted((r.roughness, r.rel_rmse) for r in sel if r.value == v)
            colour = cmap(i / max(1, len(values) - 1))
            label = f"{sel[0].parameter}={v:g}"
            ax.plot(*zip(*pts, strict=True), "-", lw=1.2, color=colour, label=label)
        ax.set_yscale("log")
        ax.set_title(name, color=ACCURACY_METHODS[name].colour)
        ax.set_xlabel("roughness")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    for row in axes:
        row[0].set_ylabel("relative RMSE")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save_figure(fig, path, into)


def _pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend (no screen), or a `VkenvError` naming the
    extra that installs it."""
    from ..errors import optional

    optional("matplotlib", "report", "the accuracy report's plots").use("Agg")
    return optional("matplotlib.pyplot", "report", "the accuracy report's plots")


def _save_figure(fig: Any, path: Path, into: Any = None) -> Path:
    """Write ``fig`` as a PNG atomically, and release it."""
    plt = _pyplot()

    from ..images import write_file

    def save(p: Path) -> None:
        fig.savefig(p, format="png", dpi=110)

    try:
        return write_file(path, save, into)
    finally:
        plt.close(fig)


def pareto(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The (time, error) points no other point beats in both, sorted by time."""
    front, best = [], math.inf
    for t, e in sorted(points):
        if e < best:
            front.append((t, e))
            best = e
    return front


def plot(rows: list[Row], path: Path, title: str, into: Any = None) -> Path:
    """Log-log worst-case error over the roughness sweep against frame time: one curve per
    method (its parameter sweep), the Pareto front dashed."""
    plt = _pyplot()
    from matplotlib.ticker import FormatStrFormatter

    summaries = summarise(rows)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for name, spec in ACCURACY_METHODS.items():
        # In parameter order, so each curve traces its method's sweep.
        pts = [
            (s.frame_ms, s.worst)
            for s in sorted(summaries, key=lambda s: s.value)
            if s.method == name
        ]
        if pts:
            ax.plot(*zip(*pts, strict=True), "o-", ms=3, lw=1, color=spec.colour, label=name)
    front = pareto([(s.frame_ms, s.worst) for s in summaries])
    ax.plot(*zip(*front, strict=True), "k--", lw=1, alpha=0.6, label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # Plain numbers on the time axis: "3" rather than an overlapping "3x10^0".
    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(FormatStrFormatter("%g"))
    rough = sorted({r.roughness for r in rows})
    ax.set_xlabel("median frame time (ms)")
    ax.set_ylabel(f"worst relative RMSE over {len(rough)} roughness values")
    ax.set_title(f"{title}\nroughness {rough[0]:g} to {rough[-1]:g}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save_figure(fig, path, into)
