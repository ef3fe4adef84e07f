"""Back faces of closed meshes culled, whatever file they come from: a mesh is closed where,
welded, every edge is crossed once each way by two triangles and the volume it encloses is
positive (`vkenv.trace.mesh_closed`). Each rule made to fail: open, inside-out, one
triangle turned, one triangle twice. A closed mesh from a file is culled as a built-in
shape is (the same picture but for a few silhouette samples where a back face won a depth
tie), and drawn whole where the eye is inside it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vkenv import Renderer, geometry
from vkenv.scenefile import scene_from_dict
from vkenv.trace import mesh_closed

SHAPES = {
    "sphere": lambda: geometry.sphere(24, 12),
    "cube": geometry.cube,
    "torus": geometry.torus,
    "knot": geometry.torus_knot,
}


@pytest.mark.parametrize("name", SHAPES)
def test_the_built_in_shapes_are_closed_and_stay_so_through_a_file(name, tmp_path):
    mesh = SHAPES[name]()
    assert mesh_closed(mesh)
    path = geometry.write_obj(mesh, tmp_path / f"{name}.obj")
    assert mesh_closed(geometry.load_mesh(path))


def test_what_is_not_closed_is_not():
    s = geometry.sphere(24, 12)
    cases = {
        "open (half the triangles)": s.indices[: len(s.indices) // 2],
        "inside out": s.indices[:, ::-1],
        "one triangle turned": np.concatenate([s.indices[:1, ::-1], s.indices[1:]]),
        "one triangle twice": np.concatenate([s.indices, s.indices[:1]]),
        "no triangle": s.indices[:0],
    }
    for why, idx in cases.items():
        assert not mesh_closed(replace(s, indices=np.ascontiguousarray(idx))), why


def _scene(path, eye=(0.4, 0.6, 3.4), scale=1.0, background=True):
    return scene_from_dict(
        {
            "camera": {"eye": list(eye), "target": [0, 0, 0]},
            "render": {"width": 96, "height": 72, "samples": 4},
            "environment": {"source": "sky", "size": 64, "background": background},
            "objects": [{"shape": "mesh", "mesh": str(path), "scale": scale,
                         "material": {"model": "blend", "roughness": 0.3}}],
        }
    )  # fmt: skip


def test_a_closed_mesh_from_a_file_is_culled_with_the_same_picture(ctx, tmp_path, monkeypatch):
    import vkenv.prepare as prepare

    path = geometry.write_obj(geometry.torus_knot(segments=128, sides=16), tmp_path / "k.obj")
    with Renderer(_scene(path), context=ctx) as r:
        assert r.prepared.objects[0].closed
        culled = np.asarray(r.render(), np.int64)
    monkeypatch.setattr(prepare, "closed_mesh", lambda mesh: False)
    with Renderer(_scene(path), context=ctx) as r:
        assert not r.prepared.objects[0].closed
        whole = np.asarray(r.render(), np.int64)
    d = np.abs(culled - whole)[..., :3].max(-1)
    assert (d > 0).mean() < 0.002 and d.max() < 40, ((d > 0).sum(), d.max())


def test_a_closed_mesh_seen_from_inside_is_drawn_whole(ctx, tmp_path):
    """No background: a pixel the sphere around the eye did not cover stays black."""
    path = geometry.write_obj(geometry.sphere(32, 16), tmp_path / "ball.obj")
    sc = _scene(path, eye=(0.2, 0.1, 0.3), scale=5.0, background=False)
    with Renderer(sc, context=ctx) as r:
        assert r.prepared.objects[0].closed
        picture = np.asarray(r.render())
        assert r._frame.uncull == frozenset({0})
    assert (picture[..., :3].max(-1) > 0).all()


def test_an_open_mesh_from_a_file_is_drawn_two_sided(ctx, tmp_path):
    """A bowl (half a sphere) seen into its opening: its inside shows; culled, the pixels
    inside its rim would be the (absent) background."""
    s = geometry.sphere(32, 16)
    top = s.positions[s.indices].mean(axis=1)[:, 1] > 0
    bowl = replace(s, indices=np.ascontiguousarray(s.indices[~top]))
    path = geometry.write_obj(bowl, tmp_path / "bowl.obj")
    sc = _scene(path, eye=(0.0, 3.0, 0.3), background=False)
    with Renderer(sc, context=ctx) as r:
        assert not r.prepared.objects[0].closed
        picture = np.asarray(r.render())
    h, w = picture.shape[:2]
    assert (picture[h // 2 - 4 : h // 2 + 4, w // 2 - 4 : w // 2 + 4, :3].max(-1) > 0).all()
