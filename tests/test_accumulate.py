"""An averaged picture's passes summed on the device (vkenv/passes/accumulate.py,
shaders/glsl/accumulate.comp): the sum against float64 where float32 would lose what
small passes add to a large one, HDR values over eight decades, infinities; the pass
kept only where a picture is averaged, with its buffer in the plan, its barriers derived
from the uses around it, started afresh for every picture, and left out of an AOV's
frame."""

from __future__ import annotations

import struct
from dataclasses import replace

import numpy as np
import pytest

from vkenv import Renderer
from vkenv.passes.accumulate import BINDINGS
from vkenv.passes.resources import ACCUMULATED_PIXEL_BYTES
from vkenv.scenefile import default_scene
from vkenv.uniforms import FRAME_BYTES, frame_uniforms


def _passes(n, w, h, rng):
    """n pictures (h, w, 4) float32: column 0 a large first pass then small ones (float32
    alone keeps none of them), column 1 lognormal HDR values over eight decades, column 2
    zeros with one infinite pass in row 0, column 3 values near 1."""
    out = np.empty((n, h, w, 4), np.float32)
    out[:, :, 0] = 0.3
    out[0, :, 0] = 1e7
    out[:, :, 1] = np.exp(rng.normal(0, 4.5, (n, h, 4)))
    out[:, :, 2] = 0.0
    out[n // 2, 0, 2] = np.inf
    out[:, :, 3:] = 1.0 + rng.uniform(-1e-3, 1e-3, (n, h, w - 3, 4))
    return out


def _sum_on_device(ctx, pictures):
    """The accumulate program run once a picture, as the frame runs it: the Frame block's
    sample index the pass's, the barriers between passes the graph's."""
    from vkenv.gpu import sync
    from vkenv.gpu.compute import ComputeProgram
    from vkenv.gpu.resources import Buffer

    n, h, w, _ = pictures.shape
    scene = default_scene()
    made = []
    try:
        program = ComputeProgram(ctx, "accumulate.comp", BINDINGS, 8)
        made.append(program)
        block = Buffer(ctx, "frame", FRAME_BYTES, ("uniform",), host=True)
        picture = Buffer(ctx, "picture", pictures[0].nbytes, ("storage",), host=True)
        total = Buffer(ctx, "sum", ACCUMULATED_PIXEL_BYTES * w * h, ("storage",), host=True)
        made += [block, picture, total]
        d = program.descriptor_set("sum")
        d.write_uniform(0, block, block.size)
        d.write_uniform(6, picture, picture.size, "storage-buffer")
        d.write_uniform(7, total, total.size, "storage-buffer")
        push = struct.pack("<2i", w, h)

        def record(cb):
            sync.buffer(cb, total, "storage-write", "storage-write")
            program.record(cb, d, push, ((w + 7) // 8, (h + 7) // 8, 1))
            sync.buffer(cb, total, "storage-write", "host-read")

        for k in range(n):
            block.write(frame_uniforms(scene, sample_pass=k))
            picture.write(pictures[k])
            ctx.submit(f"sum pass {k}", record)
        raw = total.read(np.float32, total.size // 4).reshape(h, w, 2, 4)
        return raw[:, :, 0].astype(np.float64) + raw[:, :, 1]
    finally:
        for obj in reversed(made):
            obj.destroy()


def test_the_device_sum_is_float64s_where_float32_alone_loses_the_small_passes(ctx):
    n, w, h = 1024, 6, 5
    pictures = _passes(n, w, h, np.random.default_rng(7))
    got = (_sum_on_device(ctx, pictures) / n).astype(np.float32)
    want = (pictures.astype(np.float64).sum(0) / n).astype(np.float32)
    finite = np.isfinite(want)
    assert np.isinf(got[0, 2]).all() and np.isinf(want[0, 2]).all()
    ulps = np.abs(got[finite].astype(np.float64) - want[finite]) / np.spacing(want[finite])
    assert ulps.max() <= 1.0 and (ulps == 0).mean() > 0.99, (ulps.max(), (ulps == 0).mean())
    # the data is the worst case it says: a float32 running sum is far off
    naive = np.zeros((h, w, 4), np.float32)
    for p in pictures:
        naive += p
    naive_ulps = np.abs(naive[:, 0] / np.float32(n) - want[:, 0]) / np.spacing(want[:, 0])
    assert naive_ulps.min() > 100


def _traced(accumulate, size=(48, 32)):
    sc = default_scene()
    render = replace(sc.render, width=size[0], height=size[1], reflections="traced",
                     trace_samples=2, bounces=1, accumulate=accumulate)  # fmt: skip
    return replace(sc, render=render)


def test_the_sum_is_planned_kept_only_for_an_averaged_picture_and_not_in_an_aovs_frame(ctx):
    with Renderer(_traced(4), context=ctx, float_output=True) as r:
        names = [p.name for p in r.plan.passes]
        assert names.index("readback") < names.index("accumulate")
        (item,) = [i for i in r.plan.items if i.name.startswith("accumulated sum")]
        assert item.present and item.bytes == 48 * 32 * ACCUMULATED_PIXEL_BYTES
        first = np.asarray(r.render())
        assert np.array_equal(np.asarray(r.render()), first)  # each picture's sum afresh
        lines = r.info.passes
        assert "use readback as storage-read after transfer-write" in lines
        assert "use accumulated as storage-write after storage-write" in lines
        assert lines.index("copy colour -> readback") < lines.index(
            "use readback as storage-read after transfer-write"
        )
        assert r._frame.res.peek("accumulated").size == item.bytes
        aov = [p.name for p in r._frame._frame_passes("depth")]
        assert "accumulate" not in aov and "readback" in aov
        r.aovs(("depth",))
    with Renderer(_traced(1), context=ctx) as r:
        assert "accumulate" not in [p.name for p in r.plan.passes]
        (item,) = [i for i in r.plan.items if i.name.startswith("accumulated sum")]
        assert not item.present


@pytest.mark.slow
def test_an_averaged_picture_is_the_mean_of_its_passes_drawn_alone(ctx):
    """Each of 3 accumulated passes rendered alone (a picture of one pass whose sample
    index and jitter are the pass's) and averaged on the host: the device's mean is the
    same to float32 rounding."""
    sc = _traced(3)
    with Renderer(sc, context=ctx, float_output=True) as r:
        mean = np.asarray(r.render(), np.float64)
    one = []
    with Renderer(_traced(1), context=ctx, float_output=True) as r:
        frame = r._frame
        for k in range(3):
            frame.sample_pass, frame.jitter_pass = k, k
            frame.per_frame(sc.camera, None, None)
            for commands in frame.commands(None):
                commands.submit()
            one.append(frame.target.pixels().astype(np.float64))
        frame.sample_pass = frame.jitter_pass = None
    want = (sum(one) / 3).astype(np.float32)
    assert np.all(np.abs(mean - want) <= np.spacing(np.abs(want)))
    assert np.abs(one[0] - one[1]).max() > 0.05  # the passes differ: their mean is a test
