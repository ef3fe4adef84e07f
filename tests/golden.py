"""The picture matrix whose bytes a redesign must not change.

Every case is a scene plus renderer options; `tools/record_golden.py` renders each on the
current build and writes the SHA-256 of its pixel bytes to ``tests/golden-hashes.json``,
and ``test_golden.py`` renders them again and compares. The matrix covers every material
model, every cube and target format, the plan's shortcuts (smaller cube, no depth, skybox
first), MSAA, the lecture's UNORM mode, equirect sources (LDR and HDR), float output and
the docs' pictures. Cases whose picture is *meant* to change (a bug fix) stay out of it and
get their own test.
"""

from __future__ import annotations

import hashlib
import json
import platform
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from vkenv import default_scene, scene_from_dict
from vkenv.compare import comparison_matrix, msaa_case
from vkenv.scene import Scene

HASHES = Path(__file__).resolve().parent / "golden-hashes.json"


def _sphere(name: str, material: dict, env: dict | None = None, **render: Any):
    return name, scene_from_dict(
        {
            "camera": {"eye": [0.0, 0.35, 3.3], "target": [0, 0, 0], "fov_y": 45},
            "environment": {"source": "sky", **(env or {})},
            "render": {"width": 96, "height": 96, "samples": 1, **render},
            "objects": [{"shape": "sphere", "material": material}],
        }
    )


def write_equirects(folder: Path) -> dict[str, Path]:
    """Deterministic equirect sources (an LDR PNG and an HDR EXR) made from the procedural
    skies, so the matrix covers the GPU's equirect conversion without shipping files."""
    from vkenv.colour import linear_to_srgb
    from vkenv.cubemap import equirect_uv_to_direction
    from vkenv.environment import procedural_radiance
    from vkenv.images import write_float, write_png

    h, w = 64, 128
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    d = equirect_uv_to_direction(u, v)
    ldr = np.round(linear_to_srgb(procedural_radiance("sky", d)) * 255).astype(np.uint8)
    hdr = procedural_radiance("sky-hdr", d).astype(np.float32)
    folder.mkdir(parents=True, exist_ok=True)
    out = {"png": folder / "sky-equirect.png", "exr": folder / "sky-hdr-equirect.exr"}
    write_png(out["png"], ldr)
    write_float(out["exr"], hdr)
    return out


def cases(equirects: dict[str, Path]) -> list[tuple[str, Scene, dict[str, Any]]]:
    """(name, scene, Renderer options) for every picture in the matrix."""
    out: list[tuple[str, Scene, dict[str, Any]]] = [
        (f"gl-matrix {n}", s, {}) for n, s in [*comparison_matrix(), msaa_case()]
    ]
    singles = [
        _sphere("mc 16 filtered", {"model": "mc", "roughness": 0.4, "samples": 16}),
        _sphere(
            "mc 8 unfiltered",
            {"model": "mc", "roughness": 0.3, "samples": 8, "filtered": False},
        ),
        _sphere(
            "prefiltered 0.3",
            {"model": "prefiltered", "roughness": 0.3},
            {"prefilter_samples": 32},
        ),
        _sphere(
            "prefiltered sun 0.5 hdr",
            {"model": "prefiltered", "roughness": 0.5, "kr": "gold"},
            {"source": "sky-hdr", "prefilter": "sun", "prefilter_samples": 32},
        ),
        _sphere("direction", {"model": "direction"}),
        _sphere("no background lod 4", {"model": "lod", "lod": 4}, {"background": False}),
        _sphere("big source, small image", {"model": "mirror"}, {"size": 512}),
        _sphere("equirect png mirror", {"model": "mirror"}, {"source": str(equirects["png"])}),
        _sphere(
            "equirect exr blend",
            {"model": "blend", "roughness": 0.5, "lod": 3},
            {"source": str(equirects["exr"]), "size": 64},
        ),
        _sphere(
            "reinhard exposure",
            {"model": "mirror"},
            {"source": "sky-hdr"},
            tonemap="reinhard",
            exposure=2.0,
        ),
    ]
    out += [(n, s, {}) for n, s in singles]
    two = scene_from_dict(
        {
            "camera": {"eye": [0.0, 1.0, 4.0], "target": [0, 0, 0], "fov_y": 50},
            "environment": {"source": "sky"},
            "render": {"width": 96, "height": 72, "samples": 1},
            "objects": [
                {"shape": "cube", "position": [-1, 0, 0], "material": {"model": "mirror"}},
                {
                    "shape": "torus",
                    "position": [1, 0, 0],
                    "rotation": [60, 0, 0],
                    "scale": 0.6,
                    "material": {"model": "lod", "lod": 3, "kr": "copper"},
                },
            ],
        }
    )
    out.append(("two objects, depth", two, {}))
    _, blend = _sphere("x", {"model": "blend", "roughness": 0.4, "lod": 5})
    out.append(("everything on", blend, {"everything": True}))
    _, hdr_blend = _sphere(
        "x", {"model": "blend", "roughness": 0.4, "lod": 4}, {"source": "sky-hdr"}
    )
    out.append(("float output hdr blend", hdr_blend, {"float_output": True}))
    default = default_scene()
    out.append(("docs default", default, {}))
    hdr = replace(default, environment=replace(default.environment, source="sky-hdr"))
    out.append(("docs default-hdr", hdr, {}))
    return out


def reference_output(ctx) -> np.ndarray:
    """The ground-truth integrator's radiance for fixed directions (a compute result the
    pictures do not show): 512 directions, roughness 0.3, 256 samples, on the HDR sky."""
    from vkenv.envdata import host_environment
    from vkenv.environment import generate_faces
    from vkenv.gpu.cube import CubeMap
    from vkenv.gpu.reference import ReferenceIntegrator

    rng = np.random.default_rng(7)
    d = rng.normal(size=(512, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    cube = CubeMap(ctx, host_environment(generate_faces("sky-hdr", 32)))
    integ = ReferenceIntegrator(ctx, cube)
    try:
        return integ.integrate(d, 0.3, 256, seed=1)
    finally:
        integ.destroy()
        cube.destroy()


def digest(pixels: np.ndarray) -> str:
    a = np.ascontiguousarray(pixels)
    return hashlib.sha256(f"{a.dtype}{a.shape}".encode() + a.tobytes()).hexdigest()


def device_name(info) -> str:
    """The device the hashes hold for: its name and its driver's version (lavapipe 22.3
    and 25.0 share a name and round some pixels apart)."""
    return f"{info.name}, driver {info.driver}"


def machine() -> dict[str, str]:
    """What the bytes depend on besides vkenv: llvmpipe's code depends on the CPU's
    vector features (AVX2 against SSE4.1 moves a few pixels by 1/255)."""
    flags = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                have = set(line.split(":", 1)[1].split())
                wanted = ("avx512f", "avx2", "avx", "sse4_1", "fma")
                flags = " ".join(f for f in wanted if f in have)
                break
    except OSError:
        pass
    return {"machine": platform.machine(), "cpu_flags": flags}


def load() -> dict:
    return json.loads(HASHES.read_text())
