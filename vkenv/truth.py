"""A path-traced ground truth of a whole scene, by Mitsuba 3 (the ``truth`` extra).

The same scene as vkenv renders — its meshes and transforms, its camera, its environment
as an infinitely distant emitter — with every object a conductor whose specular
reflectance is ``Kr`` and whose Fresnel term is 1 (Mitsuba's ``material = "none"``): a
perfect mirror where the roughness is 0, rough GGX with alpha = roughness² elsewhere. The
path tracer follows rays between objects and back into themselves, which no cube map
does: the difference to a vkenv render is what the lecture's two assumptions cost.

Conventions (docs/conventions.md; `tests/test_truth.py` checks them on a mirror sphere):
Mitsuba's ``look_at`` camera with the vertical field of view; its ``envmap`` reads
direction d at u = atan2(d.x, -d.z) / 2π, v = acos(d.y) / π, so the emitter's image is
made here by reading vkenv's own cube map (level 0, bilinear, through the environment's
lookup matrix) at the direction of each of its pixels; radiance is linear Rec. 709 RGB in
both. Mitsuba's scalar variant needs no LLVM; ``VKENV_TRUTH_VARIANT`` picks another
(``llvm_ad_rgb``, many times faster, needs LLVM >= 16: Debian's libllvm19, found here).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from . import geometry
from .errors import optional
from .prepare import Prepared, prepare
from .scene import Scene

VARIANT = "scalar_rgb"
# where Debian puts the LLVM libraries Dr.Jit's llvm variants can use (>= 16), newest first
LLVM_LIBRARIES = tuple(
    f"/usr/lib/{where}" for v in (19, 18, 17, 16)
    for where in (f"x86_64-linux-gnu/libLLVM-{v}.so", f"aarch64-linux-gnu/libLLVM-{v}.so",
                  f"llvm-{v}/lib/libLLVM.so")
)  # fmt: skip
# the truth's BSDF for a model whose Mitsuba match is loose (`MaterialModel.own_bsdf`)
TRUTH_BRDFS = ("principled", "own")
# Mitsuba's variants that run the own plugin fast (JIT-compiled: ~100x the scalar one)
JIT_VARIANTS = ("llvm", "cuda")


def auto_brdf(has_own: bool, environ: dict | None = None) -> tuple[str, str | None]:
    """``--truth-brdf auto``: the truth's BSDF, and the Mitsuba variant to take for it
    (None: ``VKENV_TRUTH_VARIANT``'s or the default). The materials' own ("own") where some
    object's model has one (``has_own``: glTF's metal-rough, `MaterialModel.own_bsdf`) and
    Mitsuba runs JIT-compiled: ``VKENV_TRUTH_VARIANT`` an llvm or cuda variant, or unset
    with an LLVM >= 16 found (the llvm variant is then taken); Mitsuba's "principled"
    elsewhere (the own plugin in the scalar variant takes about 50 us a sample)."""
    import os

    env = os.environ if environ is None else environ
    chosen = env.get("VKENV_TRUTH_VARIANT")
    if not has_own:
        return "principled", None
    if chosen is not None:
        return ("own" if chosen.startswith(JIT_VARIANTS) else "principled"), None
    return ("own", "llvm_ad_rgb") if llvm_library(env) else ("principled", None)


def llvm_library(environ: Any = None) -> str | None:
    """The LLVM >= 16 Dr.Jit's llvm variants would load: ``DRJIT_LIBLLVM_PATH`` where set,
    else the newest of `LLVM_LIBRARIES` found; None: none."""
    import os

    env = os.environ if environ is None else environ
    if "DRJIT_LIBLLVM_PATH" in env:
        return env["DRJIT_LIBLLVM_PATH"]
    return next((p for p in LLVM_LIBRARIES if os.path.exists(p)), None)


def mitsuba_variant(variant: str, who: str = "the truth") -> Any:
    """Mitsuba in ``variant``; an llvm variant's Dr.Jit is told of an LLVM >= 16
    (DRJIT_LIBLLVM_PATH, unless set already), or a one-line refusal naming ``who``."""
    import os

    if variant.startswith("llvm") and "DRJIT_LIBLLVM_PATH" not in os.environ:
        found = llvm_library()
        if found is None:
            raise SystemExit(
                f"{who}: Mitsuba's {variant} needs LLVM >= 16 (Debian: apt-get install "
                "libllvm19; tools/install.sh --all does), or scalar_rgb"
            )
        os.environ["DRJIT_LIBLLVM_PATH"] = found
    mi = optional("mitsuba", "truth", "the path-traced ground truth")
    mi.set_variant(variant)
    return mi


def _mitsuba() -> Any:
    """Mitsuba in the variant already set, else ``VKENV_TRUTH_VARIANT`` (scalar_rgb by
    default), with vkenv's own plugins registered (`vkenv.truth_pbr.register`)."""
    import os

    from .truth_pbr import register

    mi = optional("mitsuba", "truth", "the path-traced ground truth")
    if mi.variant() is None:
        mi = mitsuba_variant(os.environ.get("VKENV_TRUTH_VARIANT", VARIANT))
    register(mi)
    return mi


def _radiance(prepared: Prepared) -> Any:
    """``read(d)``: the linear radiance vkenv's cube holds in world directions ``d``
    (level 0, bilinear, through the environment's transform and intensity)."""
    from .cubemap import sample_cube_bilinear
    from .transforms import environment_matrix

    env = prepared.scene.environment
    lin = prepared.environment.linear_faces()
    m = environment_matrix(env)
    return lambda d: sample_cube_bilinear(lin, d @ m.T) * env.intensity


def environment_image(prepared: Prepared, width: int = 1024) -> np.ndarray:
    """The environment as Mitsuba's envmap reads it: (width / 2, width, 3) float32 linear
    radiance, each pixel the vkenv cube's value in the direction Mitsuba gives it."""
    h = width // 2
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(width) + 0.5) / width, indexing="ij")
    theta, phi = np.pi * v, 2 * np.pi * u
    d = np.stack([np.sin(phi) * np.sin(theta), np.cos(theta), -np.cos(phi) * np.sin(theta)], -1)
    return _radiance(prepared)(d).astype(np.float32)


def room_walls(prepared: Prepared, texels_per_unit: float = 64.0) -> dict[str, dict]:
    """A local environment as geometry: the six walls of its box as Mitsuba rectangles,
    facing in, black and emitting what the capture point sees of each wall point (the
    cube read in the direction from the capture point): what the box projection assumes
    the room is."""
    mi = _mitsuba()
    lo, hi, capture = (np.asarray(v, np.float64) for v in prepared.scene.environment.box)
    read = _radiance(prepared)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    walls = {}
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for side, plane, inward in (("lo", lo[axis], 1.0), ("hi", hi[axis], -1.0)):
            w = max(2, round(float(2 * half[a] * texels_per_unit)))
            h = max(2, round(float(2 * half[b] * texels_per_unit)))
            # texel (row r, column k): local x along axis a, local y along axis b (row 0
            # at local y = -1, as Mitsuba's rectangle reads a bitmap)
            y, x = np.meshgrid(
                -1 + (2 * np.arange(h) + 1) / h, -1 + (2 * np.arange(w) + 1) / w, indexing="ij"
            )
            q = np.empty((h, w, 3))
            q[..., axis] = plane
            q[..., a] = centre[a] + half[a] * x
            q[..., b] = centre[b] + half[b] * y
            rgb = read(q - capture)
            frame = np.eye(4)
            frame[:3, 0] = np.eye(3)[a] * half[a]
            frame[:3, 1] = np.eye(3)[b] * half[b]
            frame[:3, 2] = np.eye(3)[axis] * inward
            frame[:3, 3] = centre
            frame[axis, 3] = plane
            walls[f"wall{axis}{side}"] = {
                "type": "rectangle",
                "to_world": mi.ScalarTransform4f(frame.tolist()),
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}},
                "emitter": {
                    "type": "area",
                    "radiance": {
                        "type": "bitmap",
                        "bitmap": mi.Bitmap(rgb.astype(np.float32)),
                        "raw": True,
                    },
                },
            }
    return walls


def _write_ply(
    path: Path,
    positions: np.ndarray,
    normals: np.ndarray,
    indices: np.ndarray,
    uv: np.ndarray | None = None,
) -> None:
    """A binary little-endian PLY of positions, vertex normals (and texture coordinates,
    glTF's: v down the image, as Mitsuba's bitmaps read them) and triangles."""
    v = len(positions)
    head = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {v}\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        + ("property float u\nproperty float v\n" if uv is not None else "")
        + f"element face {len(indices)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    columns = [positions, normals] + ([uv] if uv is not None else [])
    verts = np.concatenate(columns, axis=1).astype("<f4")
    faces = np.empty(len(indices), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"], faces["i"] = 3, indices.astype(np.int64)
    with open(path, "wb") as f:
        f.write(head.encode("ascii"))
        f.write(verts.tobytes())
        f.write(faces.tobytes())


def _bsdf(material: Any, at: str = "material", mesh: Any = None, brdf: str = "principled") -> dict:
    """The Mitsuba BSDF of ``material``, as its model's record says (`MaterialModel.bsdf`:
    a conductor with Fresnel 1 and reflectance Kr, smooth or rough GGX, unless the model
    maps itself: the glTF material to Mitsuba's principled BSDF, with ``mesh``'s
    textures; with ``brdf`` "own", `MaterialModel.own_bsdf` where the model has one);
    a diagnostic has none."""
    from .errors import SceneError

    truth = material.spec.truth
    if truth is None:
        raise SceneError(
            f"{at}.model = {material.model!r} is a diagnostic: the path tracer has no truth for it"
        )
    own = material.spec.own_bsdf if brdf == "own" else None
    return (own or material.spec.bsdf)(material, mesh)


def mitsuba_scene(
    scene: Scene,
    folder: Path,
    *,
    samples: int = 64,
    max_depth: int = 16,
    seed: int = 0,
    brdf: str = "principled",
) -> dict:
    """The Mitsuba 3 scene dictionary of ``scene`` (mesh files written into ``folder``):
    ``max_depth`` 2 follows each camera ray to one surface and on to the environment
    (what environment mapping computes), more lets objects reflect each other; ``brdf``:
    `TRUTH_BRDFS` (`_bsdf`)."""
    mi = _mitsuba()
    prepared = prepare(scene, float_output=True)
    cam, r = scene.camera, scene.render
    T = mi.ScalarTransform4f
    out: dict[str, Any] = {
        "type": "scene",
        "integrator": {
            "type": "path",
            "max_depth": max_depth,
            "hide_emitters": not scene.environment.background,
        },
        "sensor": {
            "type": "perspective",
            "fov": float(cam.fov_y),
            "fov_axis": "y",
            "near_clip": float(cam.near),
            "far_clip": float(min(cam.far, 1e7)),
            "to_world": T().look_at(
                origin=[float(x) for x in cam.eye],
                target=[float(x) for x in cam.target],
                up=[float(x) for x in cam.up],
            ),
            "film": {
                "type": "hdrfilm",
                "width": r.width,
                "height": r.height,
                "pixel_format": "rgb",
                "rfilter": {"type": "box"},
            },
            "sampler": {"type": "independent", "sample_count": samples, "seed": seed},
        },
    }
    if scene.environment.box is None:
        out["environment"] = {"type": "envmap", "bitmap": mi.Bitmap(environment_image(prepared))}
    else:  # a local environment is its box's walls
        out.update(room_walls(prepared))
    for i, p in enumerate(prepared.objects):
        out[f"object{i}"] = {
            **_shape(p, folder / f"object{i}.ply", prepared),
            "bsdf": _bsdf(
                p.obj.material, f"objects[{i}].material", prepared.meshes[p.mesh_key], brdf
            ),
        }
    return out


# An analytic sphere stretched unevenly (an ellipsoid) goes to Mitsuba as this fine a mesh:
# 0.5M triangles, within 5e-6 of its radius.
ELLIPSOID_SEGMENTS = 1024


def _shape(p: Any, path: Path, prepared: Prepared) -> dict:
    """The Mitsuba shape of one prepared object: its mesh as a PLY file, or, for an
    analytic sphere, Mitsuba's exact sphere where the scale is even (an ellipsoid, a fine
    mesh: Mitsuba's sphere takes no uneven scale)."""
    T = _mitsuba().ScalarTransform4f
    if p.variant.geometry == "analytic":
        scale = np.abs(np.asarray(p.obj.scale, float))
        if np.ptp(scale) <= 1e-9 * scale.max():
            centre = [float(x) for x in p.model[:3, 3]]
            return {"type": "sphere", "center": centre, "radius": float(scale[0])}
        mesh = geometry.sphere(ELLIPSOID_SEGMENTS, ELLIPSOID_SEGMENTS // 2)
    else:
        mesh = prepared.meshes[p.mesh_key]
    uv = mesh.uv if p.obj.material.spec.principled else None
    _write_ply(path, mesh.positions, mesh.normals, mesh.indices, uv)
    return {
        "type": "ply",
        "filename": str(path),
        "to_world": T(p.model.tolist()),
        "face_normals": False,
    }


# A vectorised variant (llvm) traces every path of a render at once, some hundreds of bytes
# each: at most this many a render, the paths split into renders of their own seeds.
WAVEFRONT = 1 << 23


def render_description(desc: dict, *, samples: int, seed: int = 0) -> np.ndarray:
    """A `mitsuba_scene` description path-traced: (height, width, 3) float32 linear
    radiance, row 0 at the top, as vkenv's float output. In a vectorised variant the
    paths are split into renders of at most `WAVEFRONT` paths (seeds seed x 4096 + k),
    averaged."""
    mi = _mitsuba()
    scene = mi.load_dict(desc)
    film = desc["sensor"]["film"]
    pixels = film["width"] * film["height"]
    each = samples if mi.variant().startswith("scalar") else max(1, WAVEFRONT // pixels)
    if each >= samples:
        return np.array(mi.render(scene, spp=samples, seed=seed), np.float32)[..., :3]
    total, done, k = None, 0, 0
    while done < samples:
        n = min(each, samples - done)
        image = np.array(mi.render(scene, spp=n, seed=seed * 4096 + k), np.float64)[..., :3]
        total = image * n if total is None else total + image * n
        done, k = done + n, k + 1
    return (total / samples).astype(np.float32)


def single_scattering(scene: Scene) -> Scene:
    """``scene`` as its own-BSDF truth (``brdf`` "own") renders it: every material whose
    model has its own truth (`MaterialModel.own_bsdf`) without multiple scattering, as
    that BSDF scatters; the others as they are."""
    from dataclasses import replace

    objs = tuple(
        replace(o, material=replace(o.material, multiscatter=False))
        if o.material.spec.own_bsdf is not None
        else o
        for o in scene.objects
    )
    return replace(scene, objects=objs)


def path_trace(
    scene: Scene,
    *,
    samples: int = 64,
    max_depth: int = 16,
    seed: int = 0,
    brdf: str = "principled",
) -> np.ndarray:
    """The scene path-traced by Mitsuba 3 (`render_description` of `mitsuba_scene`)."""
    with tempfile.TemporaryDirectory(prefix="vkenv-truth-") as tmp:
        desc = mitsuba_scene(scene, Path(tmp), samples=samples, max_depth=max_depth, seed=seed,
                             brdf=brdf)  # fmt: skip
        return render_description(desc, samples=samples, seed=seed)
