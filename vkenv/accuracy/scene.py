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
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..materials import Material
from ..scene import Scene

# (name, bounces, how rough materials read: "lecture" as the scene says, "prefiltered",
# whether a local environment's box is used, render.probe_box: the box the dynamic maps are
# read as)
APPROXIMATIONS = (
    ("environment only (the lecture)", 0, "lecture", False, "auto"),
    ("environment only, prefiltered", 0, "prefiltered", False, "auto"),
    ("dynamic maps, 1 bounce", 1, "lecture", False, "auto"),
    ("dynamic maps, 2 bounces", 2, "lecture", False, "auto"),
    ("dynamic maps, 3 bounces", 3, "lecture", False, "auto"),
    ("dynamic maps, 1 bounce, prefiltered", 1, "prefiltered", False, "auto"),
    ("dynamic maps, 2 bounces, prefiltered", 2, "prefiltered", False, "auto"),
    ("dynamic maps, 3 bounces, prefiltered", 3, "prefiltered", False, "auto"),
    ("dynamic maps, 1 bounce, in the objects' bounds", 1, "lecture", False, "bounds"),
    ("dynamic maps, 2 bounces, in the objects' bounds", 2, "lecture", False, "bounds"),
)
# a scene with a local environment: read as distant (the lecture) and box-projected; its
# dynamic maps read in the room's box, and as distant
BOX_APPROXIMATIONS = (
    ("environment read as distant (the lecture)", 0, "lecture", False, "auto"),
    ("box-projected", 0, "lecture", True, "auto"),
    ("box-projected, prefiltered", 0, "prefiltered", True, "auto"),
    ("dynamic maps, 1 bounce, box-projected", 1, "lecture", True, "auto"),
    ("dynamic maps, 2 bounces, box-projected", 2, "lecture", True, "auto"),
    ("dynamic maps, 1 bounce, distant", 1, "lecture", False, "auto"),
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
    description, if it is made already)."""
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


def scene_accuracy(
    scene: Scene, *, paths: int = 256, frames: int = 3, context: Any = None, progress: Any = None
) -> tuple[list[SceneRow], dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Every approximation of `APPROXIMATIONS` against the path-traced ``scene``: the
    rows, the masks, and the pictures (linear float: each approximation's, ``truth``)."""
    from ..renderer import Renderer
    from ..truth import mitsuba_scene, render_description

    base = replace(scene, render=replace(scene.render, samples=1, supersample=1))
    say = progress or (lambda m: None)
    say(f"path tracing {base.render.width}x{base.render.height}, {paths} paths a pixel")
    boxed = base.environment.box is not None
    with tempfile.TemporaryDirectory(prefix="vkenv-truth-") as tmp:
        # one description (meshes, walls) for the path tracer and the ray caster
        desc = mitsuba_scene(base, Path(tmp), samples=paths, max_depth=16)
        truth = render_description(desc, samples=paths)
        with Renderer(base, context=context, float_output=True) as r:
            m = masks(*seen_objects(base, r, desc))
    if boxed:  # the room's walls are in the picture too: what the box projection models
        m["background"] = ~m["all"]
    rows, pictures = [], {"truth": truth}
    distant = replace(
        base, environment=replace(base.environment, box_min=None, box_max=None, capture=None)
    )
    for name, bounces, rough, box, probe_box in BOX_APPROXIMATIONS if boxed else APPROXIMATIONS:
        say(name)
        s = base if box else distant
        s = prefiltered_materials(s) if rough == "prefiltered" else s
        s = replace(s, render=replace(s.render, bounces=bounces, probe_box=probe_box))
        with Renderer(s, context=context, float_output=True) as r:
            img = r.render()[..., :3]
            times = []
            for _ in range(frames):
                r.render()
                times.append(r.times.total_ms)
        pictures[name] = img
        errors = {k: relative_error(img, truth, v) for k, v in m.items()}
        rows.append(SceneRow(name, bounces, rough, statistics.median(times), errors))
    return rows, m, pictures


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

    body = "".join(
        f"| {r.name} | {r.frame_ms:.1f} | " + " | ".join(cell(r.errors[k]) for k in keys) + " |\n"
        for r in rows
    )
    return head + body


def write_scene_csv(rows: list[SceneRow], path: Path, into: Any = None) -> Path:
    from ..images import write_file

    keys = [k for k in BOX_MASKS if k in rows[0].errors]

    def save(p: Path) -> None:
        lines = ["approximation,bounces,rough,frame_ms," + ",".join(f"error_{k}" for k in keys)]
        for r in rows:
            errs = ",".join(f"{r.errors[k]:.6f}" for k in keys)
            lines.append(f'"{r.name}",{r.bounces},{r.rough},{r.frame_ms:.3f},{errs}')
        p.write_text("\n".join(lines) + "\n")

    return write_file(path, save, into)


def plot_scene(rows: list[SceneRow], path: Path, title: str, into: Any = None) -> Path:
    """Error against frame time, overall and where objects see each other; each
    approximation is numbered at its point (points that fall together share one label)
    and named in the key beside the plot."""
    from .report import _pyplot, _save_figure

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9.5, 4.5))
    xs = [r.frame_ms for r in rows]
    for key, marker, label in (
        ("all", "o", "all covered pixels"),
        ("other", "s", "reflecting another object"),
    ):
        ys = [100 * r.errors[key] for r in rows]
        ax.scatter(xs, ys, marker=marker, label=label)
        # points closer than 3% of either axis' span share a label
        spans = (max(xs) - min(xs) or 1.0, max(ys) - min(ys) or 1.0)
        groups: list[list[int]] = []
        for i, (x, y) in enumerate(zip(xs, ys, strict=True)):
            for g in groups:
                gx, gy = xs[g[0]], ys[g[0]]
                if abs(x - gx) < 0.03 * spans[0] and abs(y - gy) < 0.03 * spans[1]:
                    g.append(i)
                    break
            else:
                groups.append([i])
        for g in groups:
            ax.annotate(
                ",".join(str(i + 1) for i in g),
                (xs[g[0]], ys[g[0]]),
                fontsize=7,
                xytext=(4, 3),
                textcoords="offset points",
            )
    key = "\n".join(f"{i + 1}  {r.name}" for i, r in enumerate(rows))
    ax.text(1.03, 1.0, key, transform=ax.transAxes, fontsize=7, va="top", family="monospace")
    ax.set_xlabel("frame time, ms (lavapipe)")
    ax.set_ylabel("error against the path tracer, %")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save_figure(fig, path, into)
