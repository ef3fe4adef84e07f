"""A whole scene against its path-traced truth (`vkenv.truth`): each approximation —
the environment alone (the lecture), with the lecture's mips or the GGX-prefiltered map,
and dynamic cube maps with 1, 2, 3 bounces — rendered, timed, and its error measured
overall and on the pixels where the lecture's two assumptions fail: where a pixel's
reflected ray meets another object, or the object itself. `vkenv accuracy --scene`
writes the table, a CSV and the error-against-time plot.
"""

from __future__ import annotations

import statistics
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..materials import Material
from ..scene import Scene


@dataclass(frozen=True)
class Approximation:
    """One row of the report: ``bounces`` (dynamic-map rounds, or rays in turn where
    ``reflections`` is "traced"); ``rough``: how rough materials read, "lecture" as the
    scene says or "prefiltered"; ``box``: a local environment is box-projected (else read
    as distant); ``probe_box``: render.probe_box, the box dynamic maps are read in;
    ``samples`` and ``passes``: traced paths a pixel and passes accumulated."""

    name: str
    bounces: int
    rough: str = "lecture"
    box: bool = False
    probe_box: str = "auto"
    reflections: str = "maps"
    samples: int = 1
    passes: int = 1

    @property
    def paths(self) -> int:
        """Traced paths a pixel (0: none traced)."""
        return self.samples * self.passes if self.reflections == "traced" else 0


def _traced_rows(box: bool) -> tuple[Approximation, ...]:
    """Traced reflections: 1, 2, 4 rays in turn at one path a pixel, then 4 bounces with
    4, 16, 64 paths, and 64 paths x 16 passes accumulated (1024 paths, each pass at its
    own point of the pixel: the box filter of the path tracer's film)."""
    rows = [(1, 1, 1), (2, 1, 1), (4, 1, 1), (4, 4, 1), (4, 16, 1), (4, 64, 1), (4, 64, 16)]
    out = []
    for bounces, samples, passes in rows:
        name = f"traced, {bounces} bounce{'s' if bounces > 1 else ''}, {samples} sample"
        name += "s" if samples > 1 else ""
        name += f" x {passes} passes" if passes > 1 else ""
        out.append(Approximation(name, bounces, box=box, reflections="traced", samples=samples,
                                 passes=passes))  # fmt: skip
    return tuple(out)


APPROXIMATIONS = (
    Approximation("environment only (the lecture)", 0),
    Approximation("environment only, prefiltered", 0, "prefiltered"),
    Approximation("dynamic maps, 1 bounce", 1),
    Approximation("dynamic maps, 2 bounces", 2),
    Approximation("dynamic maps, 3 bounces", 3),
    Approximation("dynamic maps, 1 bounce, prefiltered", 1, "prefiltered"),
    Approximation("dynamic maps, 2 bounces, prefiltered", 2, "prefiltered"),
    Approximation("dynamic maps, 3 bounces, prefiltered", 3, "prefiltered"),
    Approximation("dynamic maps, 1 bounce, in the objects' bounds", 1, probe_box="bounds"),
    Approximation("dynamic maps, 2 bounces, in the objects' bounds", 2, probe_box="bounds"),
    *_traced_rows(False),
)
# a scene with a local environment: read as distant (the lecture) and box-projected; its
# dynamic maps read in the room's box, and as distant; traced rays that meet nothing read
# it box-projected
BOX_APPROXIMATIONS = (
    Approximation("environment read as distant (the lecture)", 0),
    Approximation("box-projected", 0, box=True),
    Approximation("box-projected, prefiltered", 0, "prefiltered", box=True),
    Approximation("dynamic maps, 1 bounce, box-projected", 1, box=True),
    Approximation("dynamic maps, 2 bounces, box-projected", 2, box=True),
    Approximation("dynamic maps, 1 bounce, distant", 1),
    *_traced_rows(True),
)
MASKS = ("all", "other", "self", "environment")
BOX_MASKS = (*MASKS, "background")


@dataclass
class SceneRow:
    name: str
    bounces: int
    rough: str
    frame_ms: float
    errors: dict[str, float]  # mask -> sum |vkenv - truth| / sum truth
    paths: int = 0  # traced paths a pixel (0: none traced)
    # mask -> sum (vkenv - truth) / sum truth: the signed part of the error, which noise
    # averages out of (a converging row's error falls to its bias, never below)
    biases: dict[str, float] = field(default_factory=dict)


def prefiltered_materials(scene: Scene) -> Scene:
    """The scene with each rough material (blend, mc with roughness > 0) read from the
    GGX-prefiltered map at its roughness; mirrors and lod stay as they are."""
    objs = []
    for o in scene.objects:
        m = o.material
        if m.model in ("blend", "mc") and m.roughness > 0:
            m = Material(model="prefiltered", kr=m.kr, roughness=m.roughness)
        objs.append(replace(o, material=m))
    return replace(scene, objects=tuple(objs))


def seen_objects(
    scene: Scene, renderer: Any, desc: dict | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel: the object it shows (-1: none) and the object its reflected ray meets
    first (-1: the environment), from the depth and direction AOVs traced through the
    scene's meshes by Mitsuba's ray caster (``desc``: the scene's `mitsuba_scene`
    description, if it is made already). The rays are cast one by one in Mitsuba's scalar
    variant (a vectorised one is switched away from, and back, around them)."""
    from ..truth import _mitsuba

    mi = _mitsuba()
    variant = mi.variant()
    if variant.startswith("scalar"):
        return _seen_objects(scene, renderer, desc)
    mi.set_variant("scalar_rgb")
    try:
        return _seen_objects(scene, renderer, None)  # its objects are of the variant's types
    finally:
        mi.set_variant(variant)


def _seen_objects(scene: Scene, renderer: Any, desc: dict | None) -> tuple[np.ndarray, np.ndarray]:
    from ..truth import _mitsuba, mitsuba_scene
    from .measure import view_rays

    mi = _mitsuba()
    a = renderer.aovs(("depth", "object", "direction"))
    rays = view_rays(scene)
    cam = scene.camera
    forward = np.asarray(cam.target, float) - np.asarray(cam.eye, float)
    forward /= np.linalg.norm(forward)
    t = a["depth"] / np.maximum(rays @ forward, 1e-9)
    hit = np.full(a["object"].shape, -1)
    with tempfile.TemporaryDirectory() as tmp:
        desc = desc or mitsuba_scene(scene, Path(tmp), samples=1)
        # optimize=False: Mitsuba would merge meshes that share a BSDF into one shape
        mscene = mi.load_dict(desc, optimize=False)
        for y, x in zip(*np.nonzero(a["object"] >= 0), strict=True):
            p = np.asarray(cam.eye, float) + rays[y, x] * t[y, x]
            d = a["direction"][y, x].astype(float)
            si = mscene.ray_intersect(mi.Ray3f(mi.Point3f(*(p + d * 1e-3)), mi.Vector3f(*d)))
            if si.is_valid():
                name = si.shape.id()
                hit[y, x] = int(name[len("object") :]) if name.startswith("object") else -2
    return a["object"].astype(int), hit


def masks(shown: np.ndarray, hit: np.ndarray) -> dict[str, np.ndarray]:
    covered = shown >= 0
    return {
        "all": covered,
        "other": covered & (hit >= 0) & (hit != shown),
        "self": covered & (hit == shown),
        "environment": covered & (hit < 0),
    }


def relative_error(image: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> float:
    if not mask.any():
        return float("nan")
    return float(np.abs(image[mask] - truth[mask]).sum() / max(truth[mask].sum(), 1e-30))


def relative_bias(image: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> float:
    """The signed mean difference over ``mask`` relative to the truth's mean there."""
    if not mask.any():
        return float("nan")
    diff = image[mask].astype(np.float64) - truth[mask]
    return float(diff.sum() / max(float(truth[mask].sum()), 1e-30))


# a row whose first (untimed) frame is slower than this is timed by one more frame, not
# by ``frames`` more
SLOW_FRAME_MS = 1000.0
TRUTH_NOISE = "path tracer again, another seed (its own noise)"


def approximations_of(scene: Scene, rows: str = "all") -> tuple[Approximation, ...]:
    """The report's rows for ``scene`` (a local environment has its own): "all", "maps"
    (no traced row) or "traced" (the environment alone and the traced rows); a scene
    with the glTF material (pbr), the rows of maps it is drawn with."""
    table = BOX_APPROXIMATIONS if scene.environment.box is not None else APPROXIMATIONS
    if any(o.material.spec.principled for o in scene.objects):
        # the glTF material's roughness is its own (no prefiltered variant of it): the
        # rows that read the materials as the scene says
        table = tuple(a for a in table if a.rough == "lecture")
    if rows == "maps":
        return tuple(a for a in table if a.reflections == "maps")
    if rows == "traced":
        return (table[0], *(a for a in table if a.reflections == "traced"))
    return table


def _render_row(base: Scene, distant: Scene, a: Approximation, frames: int, context: Any) -> tuple:
    """The approximation's picture (linear float) and its median frame time, of ``base``
    or, where it is not box-projected, of ``distant`` (its environment read as distant)."""
    from ..renderer import Renderer

    s = base if a.box else distant
    s = prefiltered_materials(s) if a.rough == "prefiltered" else s
    settings = {"bounces": a.bounces, "probe_box": a.probe_box, "reflections": a.reflections,
                "accumulate": a.passes if a.reflections == "traced" else 1}  # fmt: skip
    if a.reflections == "traced":
        settings.update(trace_samples=a.samples)
    s = replace(s, render=replace(s.render, **settings))
    with Renderer(s, context=context, float_output=True) as r:
        img = r.render()[..., :3]
        # the first frame also compiles what llvmpipe compiles on first use: not timed
        first = r.times.total_ms
        times = []
        for _ in range(frames if first < SLOW_FRAME_MS else 1):
            r.render()
            times.append(r.times.total_ms)
    return img, statistics.median(times)


def scene_accuracy(
    scene: Scene,
    *,
    paths: int = 256,
    frames: int = 3,
    context: Any = None,
    progress: Any = None,
    rows: str = "all",
    truth_noise: bool = True,
    truth_brdf: str = "principled",
) -> tuple[list[SceneRow], dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Every approximation of ``rows`` (`approximations_of`) against the path-traced
    ``scene``: the rows, the masks, and the pictures (linear float: each approximation's,
    ``truth``). ``truth_noise``: a first row, a second truth with another seed against
    the first (the truth's own noise, the floor of every other row's error).
    ``truth_brdf`` "own": the glTF materials' truth is their own BRDF
    (`vkenv.truth_pbr.own_bsdf`), single scattering as it is, and so are they here."""
    from ..renderer import Renderer
    from ..truth import mitsuba_scene, render_description, single_scattering

    base = replace(scene, render=replace(scene.render, samples=1, supersample=1))
    if truth_brdf == "own":
        base = single_scattering(base)
    say = progress or (lambda m: None)
    say(f"path tracing {base.render.width}x{base.render.height}, {paths} paths a pixel")
    with tempfile.TemporaryDirectory(prefix="vkenv-truth-") as tmp:
        # one description (meshes, walls) for the path tracer and the ray caster
        desc = mitsuba_scene(base, Path(tmp), samples=paths, max_depth=16, brdf=truth_brdf)
        truth = render_description(desc, samples=paths)
        with Renderer(base, context=context, float_output=True) as r:
            m = masks(*seen_objects(base, r, desc))
        again = None
        if truth_noise:
            say(TRUTH_NOISE)
            other = mitsuba_scene(
                base, Path(tmp), samples=paths, max_depth=16, seed=1, brdf=truth_brdf
            )
            again = render_description(other, samples=paths, seed=1)
    if base.environment.box is not None:  # the room's walls: what box projection models
        m["background"] = ~m["all"]
    out, pictures = [], {"truth": truth}
    if again is not None:
        errors = {k: relative_error(again, truth, v) for k, v in m.items()}
        biases = {k: relative_bias(again, truth, v) for k, v in m.items()}
        out.append(SceneRow(TRUTH_NOISE, 16, "truth", float("nan"), errors, paths, biases))
    distant = replace(
        base, environment=replace(base.environment, box_min=None, box_max=None, capture=None)
    )
    for a in approximations_of(base, rows):
        say(a.name)
        img, ms = _render_row(base, distant, a, frames, context)
        pictures[a.name] = img
        errors = {k: relative_error(img, truth, v) for k, v in m.items()}
        biases = {k: relative_bias(img, truth, v) for k, v in m.items()}
        out.append(SceneRow(a.name, a.bounces, a.rough, ms, errors, a.paths, biases))
    return out, m, pictures


def scene_table(rows: list[SceneRow], m: dict[str, np.ndarray]) -> str:
    keys = [k for k in BOX_MASKS if k in m]
    titles = {
        "all": "all covered",
        "other": "reflecting another object",
        "self": "reflecting itself",
        "environment": "reflecting the environment",
        "background": "the room behind (no object)",
    }
    head = (
        "| approximation | frame ms | "
        + " | ".join(titles[k] for k in keys)
        + " |\n|---|---|"
        + "---|" * len(keys)
        + "\n| (share of the picture) | | "
        + " | ".join(f"{100 * float(m[k].mean()):.1f}%" for k in keys)
        + " |\n"
    )

    def cell(e: float) -> str:
        return "–" if e != e else f"{100 * e:.1f}%"

    def ms(t: float) -> str:
        return "–" if t != t else f"{t:.1f}"

    body = "".join(
        f"| {r.name} | {ms(r.frame_ms)} | " + " | ".join(cell(r.errors[k]) for k in keys) + " |\n"
        for r in rows
    )
    return head + body


def bias_table(rows: list[SceneRow], m: dict[str, np.ndarray]) -> str:
    """The rows' signed bias per class (sum (vkenv - truth) / sum truth): what is left of
    a row's error once its noise averages out."""
    keys = [k for k in BOX_MASKS if k in m]
    head = "| approximation | " + " | ".join(keys) + " |\n|---|" + "---|" * len(keys) + "\n"

    def cell(b: float) -> str:
        return "–" if b != b else f"{100 * b:+.1f}%"

    return head + "".join(
        f"| {r.name} | " + " | ".join(cell(r.biases.get(k, float("nan"))) for k in keys) + " |\n"
        for r in rows
    )


def write_scene_csv(rows: list[SceneRow], path: Path, into: Any = None) -> Path:
    from ..images import write_file

    keys = [k for k in BOX_MASKS if k in rows[0].errors]

    def save(p: Path) -> None:
        head = "approximation,bounces,rough,paths,frame_ms,"
        lines = [head + ",".join([f"error_{k}" for k in keys] + [f"bias_{k}" for k in keys])]
        for r in rows:
            errs = ",".join(f"{r.errors[k]:.6f}" for k in keys)
            bias = ",".join(f"{r.biases.get(k, float('nan')):.6f}" for k in keys)
            lines.append(
                f'"{r.name}",{r.bounces},{r.rough},{r.paths},{r.frame_ms:.3f},{errs},{bias}'
            )
        p.write_text("\n".join(lines) + "\n")

    return write_file(path, save, into)


def _label_groups(xs: list[float], ys: list[float]) -> list[list[int]]:
    """Points closer than 3% of either axis' span (x on a log scale) share a label."""
    lx = [float(np.log10(x)) for x in xs]
    spans = (max(lx) - min(lx) or 1.0, max(ys) - min(ys) or 1.0)
    groups: list[list[int]] = []
    for i, (x, y) in enumerate(zip(lx, ys, strict=True)):
        for g in groups:
            if abs(x - lx[g[0]]) < 0.03 * spans[0] and abs(y - ys[g[0]]) < 0.03 * spans[1]:
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def plot_scene(rows: list[SceneRow], path: Path, title: str, into: Any = None) -> Path:
    """Error against frame time (log), overall, where objects see each other and where
    they see themselves; each approximation is numbered at its point (points that fall
    together share one label) and named in the key beside the plot; the path tracer's
    own noise (a second truth against the first), where measured, as dashed lines."""
    from .report import _pyplot, _save_figure

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10.5, 5.0))
    timed = [r for r in rows if r.frame_ms == r.frame_ms]
    noise = [r for r in rows if r.frame_ms != r.frame_ms]
    xs = [r.frame_ms for r in timed]
    classes = (
        ("all", "o", "all covered pixels"),
        ("other", "s", "reflecting another object"),
        ("self", "^", "reflecting itself"),
    )
    for key, marker, label in classes:
        ys = [100 * r.errors[key] for r in timed]
        if not all(y == y for y in ys):
            continue
        dots = ax.scatter(xs, ys, marker=marker, label=label)
        for r in noise:
            ax.axhline(100 * r.errors[key], ls="--", lw=0.8, color=dots.get_facecolor()[0])
        for g in _label_groups(xs, ys):
            ax.annotate(
                ",".join(str(i + 1) for i in g),
                (xs[g[0]], ys[g[0]]),
                fontsize=7,
                xytext=(4, 3),
                textcoords="offset points",
            )
    key = "\n".join(f"{i + 1}  {r.name}" for i, r in enumerate(timed))
    if noise:
        key += "\n--  the path tracer's own noise"
    ax.text(1.02, 1.0, key, transform=ax.transAxes, fontsize=7, va="top", family="monospace")
    ax.set_xscale("log")
    ax.set_xlabel("frame time, ms (lavapipe, log scale)")
    ax.set_ylabel("error against the path tracer, %")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save_figure(fig, path, into)
