"""One accuracy run: the direction pass, the ground truth, and every method's error.

A direction pass writes every pixel's world-space reflected vector; the GPU reference
integrator (brute-force Monte Carlo, two independent seeds, so its own noise is known)
gives the true lobe radiance there; then every method renders the same scene in linear
float, and its error is taken over the pixels the objects cover.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..materials import Material
from ..scene import Scene
from .methods import Method, default_methods


def roughness_sweep(step: float = 0.02, face_size: int = 256) -> tuple[float, ...]:
    """Every ``step`` from ``step`` to 1, and the roughness each prefiltered level of a
    ``face_size`` cube holds: a figure that holds only at the stored levels is not a figure
    for the method."""
    from ..formats import mip_levels
    from ..ggx import level_roughness, prefilter_levels

    n = round(1 / step)
    dense = {round(step * i, 6) for i in range(1, n + 1)}
    count = prefilter_levels(mip_levels(face_size))
    levels = {round(level_roughness(k, count), 6) for k in range(1, count)}
    return tuple(sorted(dense | levels))


ROUGHNESS = roughness_sweep()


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
    # Against the full-BRDF ground truth (n and v apart, Smith shadowing, F = 1).
    rel_rmse_brdf: float = math.nan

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
        "rel_rmse_brdf",
    )


@dataclass
class Reference:
    """The ground truth of one roughness: (H, W, 3) linear radiance, and its own noise
    (RMS of the two seeds' difference over sqrt(2), relative to the mean radiance)."""

    roughness: float
    radiance: np.ndarray
    noise: float
    # The full-BRDF ground truth of the same pixels, and how far the split-sum lobe
    # (``radiance``) is from it: what the split-sum model itself costs.
    brdf: np.ndarray | None = None
    brdf_noise: float = math.nan
    model_cost: float = math.nan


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


def view_rays(scene: Scene) -> np.ndarray:
    """(H, W, 3) unit world-space directions from the eye through each pixel's centre
    (Vulkan's clip space: row 0 at ndc y = -1)."""
    from ..uniforms import frame_matrices

    r = scene.render
    m = frame_matrices(scene)
    y, x = np.meshgrid(
        (np.arange(r.height) + 0.5) / r.height * 2 - 1,
        (np.arange(r.width) + 0.5) / r.width * 2 - 1,
        indexing="ij",
    )
    ndc = np.stack([x, y, np.ones_like(x), np.ones_like(x)], axis=-1)
    eye = ndc @ m.inv_proj.T
    d = eye[..., :3] / eye[..., 3:4]
    world = d @ m.inv_view[:3, :3].T
    return world / np.linalg.norm(world, axis=-1, keepdims=True)


def normals_and_views(scene: Scene, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's normal and direction to the eye, from its reflected vector R and the
    view ray d: R = d - 2 (d.n) n, so n is along R - d."""
    d = view_rays(scene)
    n = directions - d
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    return n, -d


def _two_seeds(integrate: Callable[[int], np.ndarray], m: np.ndarray) -> tuple[np.ndarray, float]:
    """The mean of two independent estimates and their relative noise on ``m``."""
    a = integrate(1).astype(np.float64)
    b = integrate(2).astype(np.float64)
    scale = max(float(np.abs(a[m] + b[m]).mean() / 2), 1e-30)
    return (a + b) / 2, float(np.sqrt(np.mean((a[m] - b[m]) ** 2) / 2) / scale)


def references(
    renderer: Any,
    directions: np.ndarray,
    mask: np.ndarray,
    roughness: tuple[float, ...],
    samples: int,
    brdf: bool = True,
) -> list[Reference]:
    """The split-sum ground truth per roughness, and with ``brdf`` the full-BRDF one."""
    from ..gpu.reference import BrdfIntegrator, ReferenceIntegrator

    ctx, cube = renderer.ctx, renderer.cube
    lobe = ReferenceIntegrator(ctx, cube)
    full = BrdfIntegrator(ctx, cube) if brdf else None
    from ..transforms import environment_matrix

    # The integrators read the environment data: world directions go through its lookup.
    env = renderer.scene.environment
    lookup = environment_matrix(env).T
    flat = np.where(mask[..., None], directions, 0.0).reshape(-1, 3) @ lookup
    normals, views = normals_and_views(renderer.scene, directions)
    normals = np.where(mask[..., None], normals, 0.0).reshape(-1, 3) @ lookup
    views = views.reshape(-1, 3) @ lookup
    m = mask.reshape(-1)
    shape = (*mask.shape, 3)
    out = []
    from ..progress import progress

    bar = progress(len(roughness), "ground truth", "roughness")
    try:
        for rough in roughness:
            bar.update(1)
            split, noise = _two_seeds(lambda s, r=rough: lobe.integrate(flat, r, samples, s), m)
            split *= env.intensity
            ref = Reference(rough, split.reshape(shape), noise)
            if full is not None:
                b, b_noise = _two_seeds(
                    lambda s, r=rough: full.integrate(normals, views, r, samples, s), m
                )
                b *= env.intensity
                ref.brdf, ref.brdf_noise = b.reshape(shape), b_noise
                err = split[m] - b[m]
                ref.model_cost = float(np.sqrt(np.mean(err**2)) / max(np.abs(b[m]).mean(), 1e-30))
            out.append(ref)
    finally:
        bar.close()
        lobe.destroy()
        if full is not None:
            full.destroy()
    return out


def _flip(reference: np.ndarray, test: np.ndarray, hdr: bool) -> float:
    from ..errors import optional

    flip_evaluator = optional("flip_evaluator", "report", "the accuracy report's FLIP figure")

    if hdr:
        ref = np.ascontiguousarray(np.maximum(reference, 0), np.float32)
        tst = np.ascontiguousarray(np.nan_to_num(np.maximum(test, 0), posinf=65504), np.float32)
        return float(flip_evaluator.evaluate(ref, tst, "HDR", applyMagma=False)[1])
    from ..colour import linear_to_srgb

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


def _rel_rmse(image: np.ndarray, ref: Reference, mask: np.ndarray) -> float:
    x, y = image[mask], ref.radiance[mask]
    x = np.where(np.isfinite(x), x, 0.0)
    return float(np.sqrt(np.mean((x - y) ** 2)) / max(float(np.abs(y).mean()), 1e-30))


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
    from ..renderer import Renderer

    methods = methods if methods is not None else default_methods()
    sc = accuracy_scene(scene, size)
    say = progress or (lambda _msg: None)
    with Renderer(sc, float_output=True, context=context) as base:
        hdr = base.env_hdr
        directions, mask = direction_pass(base)
        if not mask.any():
            from ..errors import SceneError

            raise SceneError("accuracy: no object covers any pixel of the image")
        say(f"reference: {len(roughness)} roughness values x {reference_samples} samples x 2")
        refs = references(base, directions, mask, roughness, reference_samples)
        rows: list[Row] = []
        total = len(methods) * len(roughness)
        from ..progress import progress

        with progress(total, "accuracy", "render") as bar:
            for method in methods:
                rows += _measure_method(base, method, refs, mask, hdr, frames)
                bar.update(len(refs))
                say(f"{len(rows)}/{total} {method.label}")
    return rows, refs


def _measure_method(
    renderer: Any, method: Method, refs: list[Reference], mask: np.ndarray, hdr: bool, frames: int
) -> list[Row]:
    rows = []
    for ref in refs:
        mode = method.spec.prefilter
        prefiltered = mode is not None
        pre_n = int(method.value) if prefiltered else None
        renderer.set_materials(
            method.material(ref.roughness), prefilter_samples=pre_n, prefilter=mode
        )
        img = renderer.render()  # compiles a new pipeline: not timed
        times = []
        for _ in range(frames):
            img = renderer.render()
            times.append(renderer.times.total_ms)
        image = img[..., :3].astype(np.float64)
        figures = measure(image, ref, mask, hdr)
        if ref.brdf is not None:
            full = Reference(ref.roughness, ref.brdf, ref.brdf_noise)
            figures["rel_rmse_brdf"] = _rel_rmse(image, full, mask)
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
