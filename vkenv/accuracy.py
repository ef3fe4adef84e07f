"""How wrong is each rough-reflection method, and how fast: measured against the GGX ground
truth (docs/accuracy.md defines the lobe).

One run: a direction pass writes every pixel's world-space reflected vector; the GPU
reference integrator (brute-force Monte Carlo, two independent seeds, so its own noise is
known) gives the true lobe radiance there; then every method renders the same scene in
linear float, and its error is taken over the pixels the objects cover.
"""

from __future__ import annotations

import csv
import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .materials import Material
from .scene import Scene

ROUGHNESS = (0.1, 0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class Method:
    """One method at one parameter; ``material(roughness)`` is what objects are given."""

    name: str
    parameter: str
    value: float

    def material(self, roughness: float) -> Material:
        if self.name == "lod":
            return Material(model="lod", lod=self.value)
        if self.name == "blend":
            return Material(model="blend", lod=self.value, roughness=roughness)
        if self.name in ("mc", "mc-fis"):
            return Material(
                model="mc",
                roughness=roughness,
                samples=int(self.value),
                filtered=self.name == "mc-fis",
            )
        if self.name in ("prefiltered", "prefiltered-sun"):
            return Material(model="prefiltered", roughness=roughness)
        raise ValueError(f"unknown method {self.name!r}")

    @property
    def label(self) -> str:
        return f"{self.name} {self.parameter}={self.value:g}"


METHOD_NAMES = ("lod", "blend", "mc", "mc-fis", "prefiltered", "prefiltered-sun")


def default_methods(
    names: tuple[str, ...] = METHOD_NAMES,
    mc_samples: tuple[int, ...] = (1, 4, 16, 64, 256, 1024),
    prefilter_samples: tuple[int, ...] = (32, 128, 512),
) -> list[Method]:
    """The lecture's fixed blur (levels 3-8) and blend (levels 4-8, weight = roughness), per
    pixel Monte Carlo with and without filtered importance sampling, and the prefiltered map
    at several prefilter sample counts."""
    out: list[Method] = []
    for name in names:
        if name == "lod":
            out += [Method("lod", "level", v) for v in (3, 4, 5, 6, 7, 8)]
        elif name == "blend":
            out += [Method("blend", "level", v) for v in (4, 5, 6, 7, 8)]
        elif name in ("mc", "mc-fis"):
            out += [Method(name, "N", n) for n in mc_samples]
        elif name in ("prefiltered", "prefiltered-sun"):
            out += [Method(name, "prefilter N", n) for n in prefilter_samples]
        else:
            raise ValueError(f"unknown method {name!r}; expected one of {METHOD_NAMES}")
    return out


@dataclass
class Row:
    method: str
    parameter: str
    value: float
    roughness: float
    rmse: float
    rel_rmse: float
    max_error: float
    flip: float
    energy: float
    nonfinite: int
    frame_ms: float
    prefilter_ms: float | None

    FIELDS = (
        "method",
        "parameter",
        "value",
        "roughness",
        "rmse",
        "rel_rmse",
        "max_error",
        "flip",
        "energy",
        "nonfinite",
        "frame_ms",
        "prefilter_ms",
    )


@dataclass
class Reference:
    """The ground truth of one roughness: (H, W, 3) linear radiance, and its own noise
    (RMS of the two seeds' difference over sqrt(2), relative to the mean radiance)."""

    roughness: float
    radiance: np.ndarray
    noise: float


def accuracy_scene(scene: Scene, size: int) -> Scene:
    """The scene as measured: ``size`` square, single-sampled, no skybox, Kr = 1 (the lobe
    is compared, not the metal's colour)."""
    r = replace(scene.render, width=size, height=size, samples=1)
    env = replace(scene.environment, background=False)
    objs = tuple(replace(o, material=Material()) for o in scene.objects)
    return replace(scene, render=r, environment=env, objects=objs)


def direction_pass(renderer: Any) -> tuple[np.ndarray, np.ndarray]:
    """World-space reflected direction of every covered pixel, and the coverage mask."""
    renderer.set_materials(Material(model="direction"))
    img = renderer.render()[..., :3].astype(np.float64)
    mask = np.linalg.norm(img, axis=-1) > 0.5
    return img, mask


def references(
    renderer: Any,
    directions: np.ndarray,
    mask: np.ndarray,
    roughness: tuple[float, ...],
    samples: int,
) -> list[Reference]:
    from .gpu.reference import ReferenceIntegrator

    integ = ReferenceIntegrator(renderer.ctx, renderer.cube)
    flat = np.where(mask[..., None], directions, 0.0).reshape(-1, 3)
    out = []
    try:
        for rough in roughness:
            a = integ.integrate(flat, rough, samples, seed=1).astype(np.float64)
            b = integ.integrate(flat, rough, samples, seed=2).astype(np.float64)
            m = mask.reshape(-1)
            scale = max(float(np.abs(a[m] + b[m]).mean() / 2), 1e-30)
            noise = float(np.sqrt(np.mean((a[m] - b[m]) ** 2) / 2) / scale)
            out.append(Reference(rough, ((a + b) / 2).reshape(*mask.shape, 3), noise))
    finally:
        integ.destroy()
    return out


def _flip(reference: np.ndarray, test: np.ndarray, hdr: bool) -> float:
    import flip_evaluator

    if hdr:
        ref = np.ascontiguousarray(np.maximum(reference, 0), np.float32)
        tst = np.ascontiguousarray(np.nan_to_num(np.maximum(test, 0), posinf=65504), np.float32)
        return float(flip_evaluator.evaluate(ref, tst, "HDR", applyMagma=False)[1])
    from .colour import linear_to_srgb

    ref = np.ascontiguousarray(linear_to_srgb(reference), np.float32)
    tst = np.ascontiguousarray(linear_to_srgb(np.nan_to_num(test)), np.float32)
    return float(flip_evaluator.evaluate(ref, tst, "LDR", applyMagma=False)[1])


def measure(image: np.ndarray, ref: Reference, mask: np.ndarray, hdr: bool) -> dict:
    """Error figures of one (H, W, 3) linear render against the reference, on ``mask``."""
    x, y = image[mask], ref.radiance[mask]
    finite = np.isfinite(x).all(axis=-1)
    err = np.where(finite[:, None], x, 0.0) - y
    rmse = float(np.sqrt(np.mean(err**2)))
    mean_ref = float(np.abs(y).mean())
    masked_ref = np.where(mask[..., None], ref.radiance, 0.0)
    masked_img = np.where(mask[..., None], np.nan_to_num(image), 0.0)
    return {
        "rmse": rmse,
        "rel_rmse": rmse / max(mean_ref, 1e-30),
        "max_error": float(np.abs(err).max()),
        "flip": _flip(masked_ref, masked_img, hdr),
        "energy": float(np.where(finite[:, None], x, 0.0).mean() / max(y.mean(), 1e-30)),
        "nonfinite": int((~finite).sum()),
    }


def run_accuracy(
    scene: Scene,
    *,
    methods: list[Method] | None = None,
    roughness: tuple[float, ...] = ROUGHNESS,
    size: int = 128,
    reference_samples: int = 16384,
    frames: int = 3,
    progress: Callable[[str], None] | None = None,
    context: Any = None,
) -> tuple[list[Row], list[Reference]]:
    """Measure every method at every roughness. Returns the rows and the references."""
    from .renderer import Renderer

    methods = methods if methods is not None else default_methods()
    sc = accuracy_scene(scene, size)
    say = progress or (lambda _msg: None)
    with Renderer(sc, float_output=True, context=context) as base:
        hdr = base.env_hdr
        directions, mask = direction_pass(base)
        if not mask.any():
            from .errors import SceneError

            raise SceneError("accuracy: no object covers any pixel of the image")
        say(f"reference: {len(roughness)} roughness values x {reference_samples} samples x 2")
        refs = references(base, directions, mask, roughness, reference_samples)
        rows: list[Row] = []
        total = len(methods) * len(roughness)
        for method in methods:
            rows += _measure_method(base, method, refs, mask, hdr, frames)
            say(f"{len(rows)}/{total} {method.label}")
    return rows, refs


def _measure_method(
    renderer: Any, method: Method, refs: list[Reference], mask: np.ndarray, hdr: bool, frames: int
) -> list[Row]:
    rows = []
    for ref in refs:
        prefiltered = method.name.startswith("prefiltered")
        pre_n = int(method.value) if prefiltered else None
        mode = ("sun" if method.name == "prefiltered-sun" else "fis") if prefiltered else None
        renderer.set_materials(
            method.material(ref.roughness), prefilter_samples=pre_n, prefilter=mode
        )
        img = renderer.render()  # compiles a new pipeline: not timed
        times = []
        for _ in range(frames):
            img = renderer.render()
            times.append(renderer.times.total_ms)
        figures = measure(img[..., :3].astype(np.float64), ref, mask, hdr)
        pre = renderer.info.prefilter_ms if prefiltered else None
        rows.append(
            Row(
                method.name,
                method.parameter,
                method.value,
                ref.roughness,
                frame_ms=statistics.median(times) if times else math.nan,
                prefilter_ms=pre,
                **figures,
            )
        )
    return rows


def write_csv(rows: list[Row], path: Path) -> Path:
    from .images import atomic_write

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

    from .images import atomic_write

    rough = sorted({r.roughness for r in rows})
    fig, axes = plt.subplots(
        1, len(rough), figsize=(3.6 * len(rough), 3.8), sharey=True, squeeze=False
    )
    colours = dict(
        zip(
            METHOD_NAMES,
            ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"),
            strict=True,
        )
    )
    for ax, rv in zip(axes[0], rough, strict=True):
        sel = [r for r in rows if r.roughness == rv]
        for name in METHOD_NAMES:
            # In parameter order, so each curve traces its method's sweep.
            pts = [
                (r.frame_ms, r.rel_rmse)
                for r in sorted(sel, key=lambda r: r.value)
                if r.method == name
            ]
            if pts:
                ax.plot(*zip(*pts, strict=True), "o-", ms=3, lw=1, color=colours[name], label=name)
        front = pareto([(r.frame_ms, r.rel_rmse) for r in sel])
        ax.plot(*zip(*front, strict=True), "k--", lw=1, alpha=0.6, label="Pareto front")
        ax.set_xscale("log")
        ax.set_yscale("log")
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
