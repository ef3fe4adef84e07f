"""The glTF material (pbr) against its path-traced truth, Mitsuba's principled BSDF
(`vkenv.truth_pbr`), over the roughness range: a metal and a dielectric sphere alone in
the environment (what a sphere reflects is all environment: the "direct environment"
class), with and without the multiple-scattering energy, beside the path tracer's own
noise. `vkenv accuracy --pbr` writes the table, a CSV and the plot.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..materials import KR_PRESETS
from ..scene import Scene
from ..scenefile import scene_from_dict

ROUGHNESS = tuple(round(0.1 * k, 1) for k in range(11))
# (name, metallic, base colour)
SURFACES = (
    ("gold metal", 1.0, KR_PRESETS["gold"]),
    ("red dielectric", 0.0, (0.7, 0.05, 0.04)),
)
# vkenv's side is supersampled 4x4 a pixel: the path tracer's film averages each pixel
# (box filter), and a small bright source reflected sharply is otherwise a point sample's
# hit or miss (a mirror in the studio measured 27% off at 1 sample, 4.6% at 16)
SUPERSAMPLE = 4
# the traced row: the same sphere's rays traced by its own BRDF (single scattering, the
# truth's lobe), paths x passes a pixel, spread over it (no supersampling needed)
TRACED_PATHS, TRACED_PASSES = 64, 16


@dataclass
class PbrRow:
    surface: str
    metallic: float
    roughness: float
    error: float  # sum |vkenv - truth| / sum truth, multiple scattering added
    single: float  # the same without it (multiscatter = false: the truth's lobe)
    noise: float  # a second truth with another seed against the first
    frame_ms: float
    traced: float  # traced (single scattering), TRACED_PATHS x TRACED_PASSES
    traced_ms: float  # the traced still's time, all its passes (a second one)
    traced_bias: float  # sum (traced - truth) / sum truth: not noise, model


def sphere_scene(env: str, metallic: float, base: tuple, roughness: float, size: int) -> Scene:
    """A pbr sphere alone in ``env``, filling most of a ``size``² picture."""
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y": 34},
            "environment": {"source": env, "background": False, "prefilter": "sun"},
            "render": {"width": size, "height": size, "samples": 1, "spheres": "analytic"},
            "objects": [
                {
                    "material": {
                        "model": "pbr",
                        "base_colour": list(base),
                        "metallic": metallic,
                        "roughness": roughness,
                    }
                }
            ],
        },
        "pbr sweep",
    )


def _render(scene: Scene, context: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """The sphere supersampled, with multiple scattering and without (one renderer, its
    material changed), and the median time of the first's frame."""
    from ..renderer import Renderer

    o = scene.objects[0]
    s = replace(scene, render=replace(scene.render, supersample=SUPERSAMPLE))
    with Renderer(s, context=context, float_output=True) as r:
        img = r.render()[..., :3]
        times = []
        for _ in range(3):
            r.render()
            times.append(r.times.total_ms)
        r.set_materials(replace(o.material, multiscatter=False))
        single = r.render()[..., :3]
    return img, single, statistics.median(times)


def traced_scene(scene: Scene) -> Scene:
    """`sphere_scene`'s sphere traced: its BRDF sampled with the environment's light
    (a lone glTF sphere traces: `vkenv.trace.traced_objects`), single scattering."""
    o = scene.objects[0]
    render = replace(scene.render, reflections="traced", bounces=2, trace_samples=TRACED_PATHS,
                     accumulate=TRACED_PASSES)  # fmt: skip
    obj = replace(o, material=replace(o.material, multiscatter=False))
    return replace(scene, render=render, objects=(obj,))


def _render_traced(scene: Scene, context: Any) -> tuple[np.ndarray, float]:
    """`traced_scene`'s picture and its time (ms, every pass: the second still's, the
    first's holding the driver's compile)."""
    import time

    from ..renderer import Renderer

    with Renderer(traced_scene(scene), context=context, float_output=True) as r:
        if 0 not in r.prepared.traced.traced:
            raise RuntimeError(f"the pbr sphere does not trace: {r.prepared.traced.why}")
        img = r.render()[..., :3]
        t = time.perf_counter()
        r.render()
        return img, (time.perf_counter() - t) * 1e3


def _error(image: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> float:
    return float(np.abs(image[mask] - truth[mask]).sum() / max(truth[mask].sum(), 1e-30))


def _bias(image: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> float:
    """The picture's light over the truth's, less 1: what noise averages away leaves."""
    return float((image[mask] - truth[mask]).sum() / max(truth[mask].sum(), 1e-30))


def pbr_sweep(
    env: str = "studio",
    *,
    size: int = 64,
    paths: int = 1024,
    roughness: tuple[float, ...] = ROUGHNESS,
    context: Any = None,
    progress: Any = None,
    truth_brdf: str = "principled",
) -> list[PbrRow]:
    """Every surface of `SURFACES` at every ``roughness`` against the path tracer
    (``paths`` a pixel, the environment reached after one bounce: max_depth 2, its BSDF
    Mitsuba's principled or, ``truth_brdf`` "own", the metal-rough BRDF itself:
    `vkenv.truth_pbr.own_bsdf`), drawn by the raster and traced (`traced_scene`)."""
    from ..truth import path_trace

    say = progress or (lambda m: None)
    rows = []
    for name, metallic, base in SURFACES:
        for r in roughness:
            say(f"{name}, roughness {r:g}")
            scene = sphere_scene(env, metallic, base, r, size)
            truth = path_trace(scene, samples=paths, max_depth=2, brdf=truth_brdf)
            again = path_trace(scene, samples=paths, max_depth=2, seed=1, brdf=truth_brdf)
            mask = truth.sum(-1) > 0  # the sphere (no background)
            img, single, ms = _render(scene, context)
            traced, traced_ms = _render_traced(scene, context)
            rows.append(
                PbrRow(
                    name,
                    metallic,
                    r,
                    _error(img, truth, mask),
                    _error(single, truth, mask),
                    _error(again, truth, mask),
                    ms,
                    _error(traced, truth, mask),
                    traced_ms,
                    _bias(traced, truth, mask),
                )
            )
    return rows


def pbr_table(rows: list[PbrRow]) -> str:
    head = (
        "| surface | roughness | error | single scattering | traced | traced's bias "
        "| path tracer's noise | frame ms | traced ms |\n|---|---|---|---|---|---|---|---|---|\n"
    )
    body = "".join(
        f"| {r.surface} | {r.roughness:g} | {100 * r.error:.1f}% | {100 * r.single:.1f}% | "
        f"{100 * r.traced:.1f}% | {100 * r.traced_bias:+.1f}% | {100 * r.noise:.1f}% | "
        f"{r.frame_ms:.1f} | {r.traced_ms:.0f} |\n"
        for r in rows
    )
    return head + body


def write_pbr_csv(rows: list[PbrRow], path: Path, into: Any = None) -> Path:
    from ..images import write_file

    def save(p: Path) -> None:
        lines = ["surface,metallic,roughness,error,error_single_scattering,error_traced,"
                 "bias_traced,truth_noise,frame_ms,traced_ms"]  # fmt: skip
        lines += [
            f'"{r.surface}",{r.metallic:g},{r.roughness:g},{r.error:.6f},{r.single:.6f},'
            f"{r.traced:.6f},{r.traced_bias:.6f},{r.noise:.6f},{r.frame_ms:.3f},"
            f"{r.traced_ms:.3f}"
            for r in rows
        ]
        p.write_text("\n".join(lines) + "\n")

    return write_file(path, save, into)


def plot_pbr(rows: list[PbrRow], path: Path, title: str, into: Any = None) -> Path:
    """Error against roughness, a line a surface (solid: as rendered; dotted: single
    scattering), the path tracer's noise dashed."""
    from .report import _pyplot, _save_figure

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for name in dict.fromkeys(r.surface for r in rows):
        mine = [r for r in rows if r.surface == name]
        x = [r.roughness for r in mine]
        (line,) = ax.plot(x, [100 * r.error for r in mine], "o-", label=name)
        c = line.get_color()
        single = [100 * r.single for r in mine]
        ax.plot(x, single, "o:", color=c, label=f"{name}, single scattering")
        traced = [100 * r.traced for r in mine]
        ax.plot(x, traced, "s-.", color=c, label=f"{name}, traced")
        noise = [100 * r.noise for r in mine]
        ax.plot(x, noise, "--", color=c, lw=0.8, label=f"{name}, path tracer's noise")
    ax.set_xlabel("roughness")
    ax.set_ylabel("error against the path tracer, %")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save_figure(fig, path, into)
