#!/usr/bin/env python3
"""Render the pictures in docs/: the default scene, the seam comparison, the LOD row, the
metals, the room with and without box projection, dynamic maps and traced reflections
beside the path tracer, the glTF asset beside the path tracer.

.venv/bin/python tools/make_docs_images.py          # every picture
.venv/bin/python tools/make_docs_images.py gltf     # docs/gltf.png alone
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Renderer, default_scene, load_scene, scene_from_dict  # noqa: E402
from vkenv.images import write_png  # noqa: E402

DOCS = ROOT / "docs"


def sphere(material: dict, env: dict | None = None, size: int = 256) -> np.ndarray:
    scene = scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2], "target": [0, 0, 0], "fov_y": 45},
            "environment": {"source": "sky", **(env or {})},
            "render": {"width": size, "height": size, "samples": 4},
            "objects": [{"shape": "sphere", "material": material}],
        }
    )
    with Renderer(scene) as r:
        return r.render()[..., :3]


def analytic_rim() -> np.ndarray:
    """The default sphere's rim (1x, the checkerboard reflected at grazing angles), as the
    128-segment mesh draws it and ray-cast (render.spheres = analytic), magnified 4x,
    with their difference x8 between them."""
    sc = scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2], "target": [0, 0, 0], "fov_y": 45},
            "render": {"width": 256, "height": 256, "samples": 1},
            "objects": [{"shape": "sphere"}],
        }
    )
    crops = []
    for spheres in ("mesh", "analytic"):
        with Renderer(replace(sc, render=replace(sc.render, spheres=spheres))) as r:
            crops.append(r.render()[150:214, 150:214, :3].astype(np.int32))
    diff = np.clip(np.abs(crops[0] - crops[1]) * 8, 0, 255)
    tiles = [crops[0], diff, crops[1]]
    big = [np.repeat(np.repeat(t, 4, axis=0), 4, axis=1) for t in tiles]
    return np.ascontiguousarray(np.concatenate(big, axis=1).astype(np.uint8))


def gltf_row(paths: int = 1024) -> None:
    """docs/gltf.png: the glTF scene (assets/scenes/gltf.toml) at 320x240 as vkenv's
    raster draws it (the pbr model's split-sum), as its traced rays do (64 paths x 16
    passes, 4 bounces: the objects in the tiles and in each other) and as the path tracer
    does (16 bounces), all through the same ACES tone map. The path tracer's BSDF is the
    materials' own metal-rough BRDF (`vkenv.truth_pbr.own_bsdf`: what docs/scene-gltf.md
    measures against), so all three scatter once (multiscatter off): the differences are
    the techniques', not the models'."""
    from vkenv.colour import to_srgb8, tonemap
    from vkenv.truth import path_trace, single_scattering

    scene = single_scattering(load_scene(ROOT / "assets" / "scenes" / "gltf.toml"))
    scene = replace(scene, render=replace(scene.render, width=320, height=240))
    traced = replace(scene.render, reflections="traced", bounces=4, trace_samples=64,
                     accumulate=16)  # fmt: skip
    row = []
    for s in (scene, replace(scene, render=traced)):
        with Renderer(s, float_output=True) as r:
            row.append(r.render()[..., :3])
    row.append(path_trace(scene, samples=paths, max_depth=16, brdf="own"))
    picture = [to_srgb8(tonemap(x, "aces"))[..., :3] for x in row]
    write_png(DOCS / "gltf.png", np.concatenate(picture, axis=1))


def sun_row(truth_paths: int = 1024) -> None:
    """docs/light-sampling.png: assets/scenes/sun-spheres.toml at 320x240 traced with the
    lobe's draws alone, with the light's too (both 64 paths x 16 passes), and the path
    tracer; the same exposure, ACES."""
    from vkenv.colour import to_srgb8, tonemap
    from vkenv.truth import path_trace

    scene = load_scene(ROOT / "assets" / "scenes" / "sun-spheres.toml")
    row = []
    for how in ("lobe", "mis"):
        s = replace(scene, render=replace(scene.render, light_sampling=how))
        with Renderer(s, float_output=True) as r:
            row.append(r.render()[..., :3])
    row.append(path_trace(scene, samples=truth_paths, max_depth=16))
    picture = to_srgb8(tonemap(np.concatenate(row, axis=1), "aces"))
    write_png(DOCS / "light-sampling.png", picture[..., :3])


def main() -> int:
    DOCS.mkdir(exist_ok=True)
    if sys.argv[1:] == ["gltf"]:
        gltf_row()
        print("wrote docs/gltf.png")
        return 0
    if sys.argv[1:] == ["sun"]:
        sun_row()
        print("wrote docs/light-sampling.png")
        return 0
    with Renderer(default_scene()) as r:
        write_png(DOCS / "default.png", r.render())
    hdr = replace(
        default_scene(), environment=replace(default_scene().environment, source="sky-hdr")
    )
    with Renderer(hdr) as r:
        write_png(DOCS / "default-hdr.png", r.render())
    # The lecture's "reflections using level-of-detail 0, 3, 6, 9" (a 256² cube ends at 8).
    row = [sphere({"model": "lod", "lod": lod}) for lod in (0, 3, 6, 8)]
    write_png(DOCS / "lod-row.png", np.concatenate(row, axis=1))
    # Seamless (left) and per-face (right) filtering of blurred levels: six solid faces show
    # which face each lookup reads; the sky shows the lecture's seam lines.
    grid = [
        np.concatenate([sphere(mat, {**env, "seamless": s}) for s in (True, False)], axis=1)
        for mat, env in (
            ({"model": "lod", "lod": 5}, {"source": "axes", "size": 64}),
            ({"model": "lod", "lod": 5.5}, {"source": "sky"}),
        )
    ]
    write_png(DOCS / "seams.png", np.concatenate(grid, axis=0))
    kr = [
        sphere({"model": "blend", "kr": k, "roughness": 0.3, "lod": 5}, size=192)
        for k in ("silver", "gold", "copper", "chrome", "titanium")
    ]
    write_png(DOCS / "metals.png", np.concatenate(kr, axis=1))
    # The room: box-projected (left) and read as infinitely far away (right)
    room = load_scene(ROOT / "assets" / "scenes" / "room.toml")
    distant = replace(
        room, environment=replace(room.environment, box_min=None, box_max=None, capture=None)
    )
    pair = []
    for scene in (room, distant):
        with Renderer(scene) as r:
            pair.append(r.render()[..., :3])
    write_png(DOCS / "room.png", np.concatenate(pair, axis=1))
    # Dynamic cube maps: the default scene as the lecture renders it, with 1 and 2 rounds,
    # and path-traced; the facing mirrors with 0 to 3 rounds
    small = replace(default_scene(), render=replace(default_scene().render, width=320, height=240))
    row = []
    for bounces in (0, 1, 2):
        with Renderer(replace(small, render=replace(small.render, bounces=bounces))) as r:
            row.append(r.render()[..., :3])
    from vkenv.colour import to_srgb8
    from vkenv.truth import path_trace

    row.append(to_srgb8(path_trace(small, samples=256, max_depth=16))[..., :3])
    write_png(DOCS / "bounces.png", np.concatenate(row, axis=1))
    # Traced reflections: the environment alone, dynamic maps (2 rounds), traced (4
    # bounces, 64 paths x 4 passes) and the path tracer, side by side (the README's figures
    # under each are docs/scene-default.md's)
    traced = replace(
        small,
        render=replace(
            small.render, reflections="traced", bounces=4, trace_samples=64, accumulate=4
        ),
    )
    with Renderer(traced) as r:
        side = [row[0], row[2], r.render()[..., :3], row[3]]
    write_png(DOCS / "traced.png", np.concatenate(side, axis=1))
    mirrors = load_scene(ROOT / "assets" / "scenes" / "facing-mirrors.toml")
    row = []
    for bounces in (0, 1, 2, 3):
        m = replace(mirrors, render=replace(mirrors.render, bounces=bounces, width=320, height=240))
        with Renderer(m) as r:
            row.append(r.render()[..., :3])
    write_png(DOCS / "facing-mirrors.png", np.concatenate(row, axis=1))
    write_png(DOCS / "analytic.png", analytic_rim())
    gltf_row()
    sun_row()
    print(
        "wrote docs/default.png, default-hdr.png, lod-row.png, seams.png, metals.png, room.png, "
        "bounces.png, traced.png, facing-mirrors.png, analytic.png, gltf.png, light-sampling.png"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
