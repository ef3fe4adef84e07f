"""Threads: two renderers in two threads, on one shared Context and on two, render the
bytes each renders alone (the context serialises submissions; before it did, two threads
on one context crashed the process)."""

import threading
from dataclasses import replace

import numpy as np
import pytest

from vkenv import Renderer
from vkenv.gpu import Context
from vkenv.scenefile import default_scene

pytestmark = pytest.mark.vulkan

FRAMES = 6


def _scenes():
    base = default_scene()
    small = replace(base.render, width=64, height=48, samples=1)
    a = replace(base, render=small)
    b = replace(a, environment=replace(a.environment, source="sky-hdr", size=32))
    return a, b


def _in_threads(jobs):
    """Run each job in its own thread, started together; re-raise the first failure."""
    results, errors = [None] * len(jobs), []
    start = threading.Barrier(len(jobs))

    def run(i, job):
        try:
            start.wait()
            results[i] = job()
        except BaseException as exc:  # handed to the main thread
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i, j)) for i, j in enumerate(jobs)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not any(t.is_alive() for t in threads), "a render thread hung"
    if errors:
        raise errors[0]
    return results


def _frames(renderer):
    return [renderer.render(replace(renderer.scene.camera, fov_y=30 + i)) for i in range(FRAMES)]


def _alone(ctx, scene):
    with Renderer(scene, context=ctx) as r:
        return _frames(r)


def test_two_renderers_share_one_context(ctx):
    scenes = _scenes()
    expected = [_alone(ctx, s) for s in scenes]
    renderers = [Renderer(s, context=ctx) for s in scenes]
    try:
        got = _in_threads([lambda r=r: _frames(r) for r in renderers])
    finally:
        for r in renderers:
            r.close()
    for want, have in zip(expected, got, strict=True):
        for w, h in zip(want, have, strict=True):
            np.testing.assert_array_equal(w, h)


def test_two_renderers_on_two_contexts(ctx):
    scenes = _scenes()
    expected = [_alone(ctx, s) for s in scenes]

    def job(scene):
        with Context(validation=True) as own:
            frames = _alone(own, scene)
            assert not own.messages, own.messages
            return frames

    got = _in_threads([lambda s=s: job(s) for s in scenes])
    for want, have in zip(expected, got, strict=True):
        for w, h in zip(want, have, strict=True):
            np.testing.assert_array_equal(w, h)


def test_one_renderer_from_two_threads(ctx):
    scene = _scenes()[0]
    with Renderer(scene, context=ctx) as r:
        want = _frames(r)
        got = _in_threads([lambda: _frames(r), lambda: _frames(r)])
    for have in got:
        for w, h in zip(want, have, strict=True):
            np.testing.assert_array_equal(w, h)


def test_closed_contexts_leave_no_message_collector():
    """Each context's validation messages are collected per context; a closed one's
    collector goes (it used to stay for the life of the process)."""
    from vkenv.gpu.instance import _collectors

    before = len(_collectors)
    for _ in range(3):
        with Context(validation=True) as c:
            assert c._key in _collectors
        assert c._key not in _collectors and c.messages == []
    assert len(_collectors) == before


@pytest.mark.parametrize(
    ("render_settings", "float_output"),
    [
        ({"samples": 1}, True),
        ({"samples": 4}, True),
        ({"samples": 4, "supersample": 2}, True),
        ({"samples": 4}, False),  # sRGB samples kept encoded, resolved band by band
    ],
)
def test_a_frame_drawn_in_bands_is_the_frame_drawn_whole(
    ctx, monkeypatch, render_settings, float_output
):
    """Heavy frames (mc with many samples) are drawn in bands of rows, one bounded
    submission each (vkenv.budget.frame_bands): the bytes are those of the whole frame,
    multisampled, supersampled and with a transparent background alike. On Mesa 22.3's
    lavapipe a multisampled float frame drawn in bands differs from the whole in one value
    of thousands by one float ulp (measured: 1 of 7104, a covered pixel inside the knot's
    silhouette, the float 4x case alone, as a resolve that adds a pixel's differing
    samples in another order would); Mesa 25 gives the same bytes."""
    from vkenv import budget
    from vkenv.scenefile import scene_from_dict

    scene = scene_from_dict(
        {
            "render": {"width": 48, "height": 37, **render_settings},
            "environment": {"source": "sky-hdr", "size": 32, "background": False},
            "objects": [
                {"shape": "sphere", "material": {"model": "mc", "roughness": 0.3, "samples": 8}},
                {"shape": "knot", "position": [0.5, 0, 0.5], "scale": 0.4},
            ],
        }
    )
    with Renderer(scene, context=ctx, float_output=float_output) as r:
        whole = r.render()
        assert len([p for p in r.info.passes if p.startswith("render pass")]) == 1
    monkeypatch.setattr(budget, "SUBMIT_WORK", 48 * 2 * 8 * 5)  # five rows a band
    monkeypatch.setattr(budget, "BAND_TARGET_S", 0.0)  # no band joined from its time
    with Renderer(scene, context=ctx, float_output=float_output) as r:
        banded = r.render()
        assert len([p for p in r.info.passes if p.startswith("render pass")]) > 3
        assert any("rows 0-" in p for p in r.info.passes)
    old_resolve = "Mesa 22." in ctx.info.driver and float_output and scene.render.samples > 1
    if old_resolve:
        np.testing.assert_array_max_ulp(np.asarray(whole), np.asarray(banded), maxulp=1)
        assert (np.asarray(whole) != np.asarray(banded)).mean() < 1e-3
    else:
        np.testing.assert_array_equal(whole, banded)


def test_bands_that_took_little_are_joined_for_the_next_frame_with_the_same_bytes(ctx, monkeypatch):
    """Bands sized for the worst case (every path taking every bounce) that took far less
    than `BAND_TARGET_S` are joined for the next frame of the same picture (or the next
    chunk of its paths): fewer submissions, the same bytes."""
    from vkenv import budget
    from vkenv.scenefile import scene_from_dict

    scene = scene_from_dict(
        {
            "render": {"width": 48, "height": 40, "samples": 1},
            "environment": {"source": "sky", "size": 32},
            "objects": [{"shape": "sphere", "material": {"model": "mc", "samples": 8}}],
        }
    )
    monkeypatch.setattr(budget, "SUBMIT_WORK", 48 * 2 * 8 * 2)  # two rows a band
    with Renderer(scene, context=ctx) as r:
        count = len(r._frame.commands())  # as recorded first
        first = r.render()
        joined = len(r._frame.commands())
        second = r.render()
    assert count >= 20 and joined * 4 <= count, (count, joined)
    np.testing.assert_array_equal(first, second)


@pytest.mark.slow
def test_four_threads_build_render_and_close_renderers_on_one_context(ctx):
    """Renderers made, drawn and closed from four threads at once on one shared context,
    under the validation layer (the ctx fixture fails on any message): nine messages
    before (vkQueueSubmit on one queue from two threads at once, vkDeviceWaitIdle during
    another's submit, vkAllocateCommandBuffers / vkFreeCommandBuffers on one pool). Each
    thread's frames are the bytes a renderer alone makes."""
    a, b = _scenes()
    want = {id(s): _alone(ctx, s)[:2] for s in (a, b)}

    def job(scene):
        def run():
            out = []
            for _ in range(3):
                with Renderer(scene, context=ctx) as r:
                    out.append(_frames(r)[:2])
            return out

        return run

    results = _in_threads([job(s) for s in (a, b, a, b)])
    for scene, got in zip((a, b, a, b), results, strict=True):
        for frames in got:
            for x, y in zip(frames, want[id(scene)], strict=True):
                assert np.array_equal(x, y)
