"""Vulkan against OpenGL: the same scene through both backends, and the figures that say
how far apart the pictures and the mip chains are.

Figures are in 8-bit units of the sRGB-encoded (or, in the lecture's mode, UNORM) output:
max and mean absolute difference, the share of pixels that differ, PSNR, FLIP mean.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .scene import Scene


@dataclass
class ImageDifference:
    """How two (H, W, 3+) uint8 images differ; ``diff`` is the (H, W) max over channels."""

    max_abs: int
    mean_abs: float
    share_differing: float
    psnr_db: float
    flip_mean: float
    diff: np.ndarray = field(repr=False)


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """Peak signal-to-noise ratio of 8-bit images in dB; inf when identical."""
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else float(10 * np.log10(255.0**2 / mse))


def flip_mean(reference: np.ndarray, test: np.ndarray) -> float:
    """Mean LDR-FLIP error (NVIDIA's flip-evaluator) of two sRGB 8-bit images."""
    from .errors import optional

    flip_evaluator = optional("flip_evaluator", "gl", "the FLIP figure of compare-gl")

    ref = np.ascontiguousarray(reference[..., :3], dtype=np.float32) / 255.0
    tst = np.ascontiguousarray(test[..., :3], dtype=np.float32) / 255.0
    _, mean, _ = flip_evaluator.evaluate(ref, tst, "LDR", applyMagma=False)
    return float(mean)


def difference(reference: np.ndarray, test: np.ndarray, *, flip: bool = True) -> ImageDifference:
    """Compare two (H, W, 3 or 4) uint8 images on their RGB channels."""
    a = reference[..., :3].astype(np.int32)
    b = test[..., :3].astype(np.int32)
    d = np.abs(a - b)
    per_pixel = d.max(axis=-1)
    return ImageDifference(
        max_abs=int(d.max()),
        mean_abs=float(d.mean()),
        share_differing=float((per_pixel > 0).mean()),
        psnr_db=psnr(a, b),
        flip_mean=flip_mean(reference, test) if flip else float("nan"),
        diff=per_pixel,
    )


# Anchor colours of a magma-like ramp (black, purple, red, orange, pale yellow).
_RAMP = np.array(
    [
        [0, 0, 4],
        [40, 11, 84],
        [101, 21, 110],
        [159, 42, 99],
        [212, 72, 66],
        [245, 125, 21],
        [250, 193, 39],
        [252, 253, 191],
    ],
    np.float64,
)


def colour_ramp(t: np.ndarray) -> np.ndarray:
    """t in [0, 1] -> (..., 3) uint8 along the ramp."""
    x = np.clip(t, 0, 1) * (len(_RAMP) - 1)
    i = np.minimum(np.floor(x).astype(int), len(_RAMP) - 2)
    f = (x - i)[..., None]
    return np.round(_RAMP[i] * (1 - f) + _RAMP[i + 1] * f).astype(np.uint8)


def heatmap(diff: np.ndarray, vmax: int | None = None, title: str = "") -> np.ndarray:
    """A readable picture of an (H, W) difference in 8-bit units: the ramp, a colour bar
    with its scale, and a title line. Returns (H', W', 3) uint8."""
    from PIL import Image, ImageDraw, ImageFont

    vmax = max(1, int(vmax if vmax is not None else diff.max()))
    h, w = diff.shape
    body = colour_ramp(diff / vmax)
    bar_w, pad, text_h = 16, 8, 14
    canvas = Image.new("RGB", (w + bar_w + 64, h + text_h + 2 * pad), (255, 255, 255))
    canvas.paste(Image.fromarray(body), (0, text_h + pad))
    ramp = colour_ramp(np.linspace(1, 0, h))[:, None, :].repeat(bar_w, axis=1)
    canvas.paste(Image.fromarray(ramp), (w + pad, text_h + pad))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    for value, y in ((vmax, 0), (vmax / 2, h // 2), (0, h - 1)):
        label = f"{value:g}/255" if value else "0"
        draw.text((w + pad + bar_w + 4, text_h + pad + y - 5), label, fill=(0, 0, 0), font=font)
    draw.text(
        (2, 2), title or f"|Vulkan - OpenGL|, max {int(diff.max())}/255", fill=(0, 0, 0), font=font
    )
    return np.asarray(canvas)


@dataclass
class Comparison:
    """The two renders of one scene, their difference, and both frame times (median ms)."""

    vulkan: np.ndarray = field(repr=False)
    opengl: np.ndarray = field(repr=False)
    difference: ImageDifference
    vulkan_ms: float
    opengl_ms: float


def same_faces(host: Any, lecture: bool = False) -> Any:
    """The environment both backends are given: an equirect image converted to cube faces
    once, on the CPU (`vkenv.envdata.equirect_faces`), so that the comparison measures the
    renderers and not two conversions; cube faces as they are."""
    from .envdata import Equirect, equirect_faces, host_environment

    if not isinstance(host.data, Equirect):
        return host
    return host_environment(equirect_faces(host.data, host.size), size=host.size, lecture=lecture)


def _median_frame(renderer: Any, frames: int) -> tuple[np.ndarray, float]:
    img = renderer.render()  # first frame: shader compilation, not timed
    times = []
    for _ in range(frames):
        img = renderer.render()
        times.append(renderer.times.total_ms)
    return img, statistics.median(times) if times else float("nan")


def compare_gl(
    scene: Scene,
    *,
    frames: int = 5,
    vk_context: Any = None,
    gl_context: Any = None,
    flip: bool = True,
    device: int | str | None = None,
) -> Comparison:
    """Render ``scene`` through Vulkan and OpenGL and compare the pictures.

    ``frames`` timed frames each (after one untimed); contexts may be shared (tests);
    ``device`` picks the Vulkan device when no context is given.
    """
    from .gl import GLRenderer
    from .prepare import prepare
    from .renderer import Renderer

    lecture = scene.render.color == "lecture"
    host = same_faces(prepare(scene, everything=True).environment, lecture)
    gl_prep = prepare(scene, everything=True, environment=host)
    with GLRenderer(scene, context=gl_context, prepared=gl_prep) as g:
        gl_img, gl_ms = _median_frame(g, frames)
    vk_prep = prepare(scene, environment=host)
    with Renderer(scene, context=vk_context, device=device, prepared=vk_prep) as r:
        vk_img, vk_ms = _median_frame(r, frames)
    return Comparison(vk_img, gl_img, difference(vk_img, gl_img, flip=flip), vk_ms, gl_ms)


def chain_difference(vk_levels: list[np.ndarray], gl_levels: list[np.ndarray]) -> list[dict]:
    """Per mip level: max and mean |Vulkan - OpenGL| of the stored texels (8-bit units for
    8-bit formats, raw values for half float) and the share of texels that differ."""
    out = []
    for level, (a, b) in enumerate(zip(vk_levels, gl_levels, strict=True)):
        d = np.abs(a[..., :3].astype(np.float64) - b[..., :3].astype(np.float64))
        out.append(
            {
                "level": level,
                "size": a.shape[1],
                "max_abs": float(d.max()),
                "mean_abs": float(d.mean()),
                "share_differing": float((d > 0).mean()),
            }
        )
    return out


def _case(
    name: str,
    *,
    material: dict | None = None,
    env: dict | None = None,
    render: dict | None = None,
    shape: dict | None = None,
) -> tuple[str, Scene]:
    from .scenefile import scene_from_dict

    obj = {**(shape or {"shape": "sphere"}), "material": material or {"model": "mirror"}}
    return name, scene_from_dict(
        {
            "camera": {"eye": [0.0, 0.35, 3.3], "target": [0, 0, 0], "fov_y": 45},
            "environment": {"source": "sky", **(env or {})},
            "render": {"width": 128, "height": 128, "samples": 1, **(render or {})},
            "objects": [obj],
        }
    )


def comparison_matrix(
    mesh_file: str | None = None, equirects: dict[str, str] | None = None
) -> list[tuple[str, Scene]]:
    """The Vulkan/OpenGL comparison cases: every material model and its parameters, Kr
    presets, seams on and off, the lecture's UNORM mode and the sRGB mode, HDR, two
    sizes, non-convex shapes (and a mesh file when one is given; equirect sources when
    ``equirects`` maps "ldr" and "hdr" to files), all single-sampled; `msaa_case` is the
    one multisampled scene, measured apart."""
    cases = [_case("mirror")]
    cases += [_case(f"lod {lod}", material={"model": "lod", "lod": lod}) for lod in (0, 3, 6, 9)]
    cases += [
        _case(f"blend r={r:g}", material={"model": "blend", "roughness": r, "lod": 6})
        for r in (0.0, 0.5, 1.0)
    ]
    cases += [
        _case(f"kr {k}", material={"model": "blend", "kr": k, "roughness": 0.3, "lod": 5})
        for k in ("gold", "copper", "chrome")
    ]
    cases += [
        _case("non-seamless lod 5", material={"model": "lod", "lod": 5}, env={"seamless": False}),
        _case("seamless lod 5", material={"model": "lod", "lod": 5}),
        _case("lecture UNORM mirror", render={"color": "lecture"}),
        _case(
            "lecture UNORM lod 6", material={"model": "lod", "lod": 6}, render={"color": "lecture"}
        ),
        _case(
            "HDR sky, aces",
            material={"model": "blend", "roughness": 0.5, "lod": 4},
            env={"source": "sky-hdr"},
        ),
        _case("mirror 320x240", render={"width": 320, "height": 240}),
        _case(
            "knot blend",
            material={"model": "blend", "kr": "gold", "roughness": 0.25, "lod": 5},
            shape={"shape": "knot", "scale": 0.75, "rotation": [70, 0, 15]},
        ),
        _case("torus mirror", shape={"shape": "torus", "rotation": [60, 0, 0]}),
    ]
    if mesh_file:
        cases.append(
            _case("mesh file (two-sided)", shape={"mesh": mesh_file, "rotation": [70, 0, 15]})
        )
    if equirects:
        cases += [
            _case("equirect PNG mirror", env={"source": equirects["ldr"], "size": 128}),
            _case(
                "equirect HDR blend",
                material={"model": "blend", "roughness": 0.5, "lod": 4},
                env={"source": equirects["hdr"], "size": 128},
            ),
        ]
    return cases


def write_equirects(folder: Path) -> dict[str, str]:
    """Two equirect sources made from the procedural skies (an LDR PNG, an HDR EXR), for
    the comparison matrix's equirect cases."""
    from .colour import linear_to_srgb
    from .cubemap import equirect_uv_to_direction
    from .environment import procedural_radiance
    from .images import write_float, write_png

    h, w = 128, 256
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    d = equirect_uv_to_direction(u, v)
    ldr = np.round(linear_to_srgb(procedural_radiance("sky", d)) * 255).astype(np.uint8)
    out = {"ldr": folder / "sky-equirect.png", "hdr": folder / "sky-hdr-equirect.exr"}
    write_png(out["ldr"], ldr)
    write_float(out["hdr"], procedural_radiance("sky-hdr", d).astype(np.float32))
    return {k: str(p) for k, p in out.items()}


def msaa_case() -> tuple[str, Scene]:
    return _case("mirror MSAA 4x", render={"samples": 4})
