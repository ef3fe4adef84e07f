"""A traced still that stops by its estimated error (render.target_error) or a clock
(render.time_limit): the estimate from two halves of the passes (vkenv/convergence.py)
against noise of a known size, and against the true error of a traced still; the stopped
still the same picture as one asked for that many passes."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import run_vkenv
from test_traced import small_default, traced

from vkenv.convergence import ALL, Watch, classes_of, half_of, object_names
from vkenv.errors import SceneError
from vkenv.renderer import Renderer
from vkenv.scene import Scene
from vkenv.scenefile import scene_from_dict

SHAPE = (48, 64)


def _classes() -> dict:
    objects = np.full(SHAPE, -1.0)
    objects[8:40, 8:30] = 0
    objects[8:40, 34:60] = 1
    return classes_of(objects, {0, 1}, {0: "left", 1: "right"})


def _watch(pictures: list[np.ndarray]) -> Watch:
    w = Watch(0.01, 0.0, _classes())
    for j, p in enumerate(pictures):
        w.add(p, j)
    return w


def _known_noise(kind: str, passes: int, rng: np.random.Generator) -> tuple[float, dict]:
    """The mean's true error over all classes and the estimate, for ``passes`` pictures
    of a known level with independent noise of ``kind``."""
    level = np.ones((*SHAPE, 4))
    level[..., :3] = rng.uniform(0.2, 2.0, (*SHAPE, 3))
    pics = []
    for _ in range(passes):
        if kind == "gauss":
            pic = level * (1 + rng.normal(0, 0.3, level.shape))
        else:  # mean the level: a sample 20x it one time in 20, else none
            pic = level * np.where(rng.random(level.shape) < 0.05, 20.0, 0.0)
        pics.append(pic.astype(np.float32))
    w = _watch(pics)
    err = np.abs(np.mean(pics, 0)[..., :3] - level[..., :3]).sum(-1)
    total = level[..., :3].sum(-1)
    return {k: err[m].sum() / total[m].sum() for k, m in w.classes.items()}, w.spread()


@pytest.mark.parametrize(
    ("kind", "passes"),
    [("gauss", 4), ("gauss", 16), ("gauss", 64), ("spikes", 64), ("spikes", 256)],
)
def test_the_estimate_is_the_size_of_the_means_error(kind, passes):
    """Pictures of a known level with independent noise, Gaussian or a rare bright
    sample (a firefly 20x the level one pass in 20): the estimate within 10% of the
    mean's own error, computed the same way against the level (`vkenv accuracy`'s
    measure), in every class. Measured, the fireflies' at fewer passes reads low (0.57
    of the error at 4 passes, 0.80 at 16: a firefly no half has drawn yet shows in
    neither), so the estimate holds once a pixel has drawn a few of its rarest light."""
    rng = np.random.default_rng(passes)
    runs = [_known_noise(kind, passes, rng) for _ in range(4)]
    for k in runs[0][0]:
        true = np.mean([e[k] for e, _ in runs])
        est = np.mean([s[k] for _, s in runs])
        assert abs(est / true - 1) <= 0.10, f"{k}: {est:.4f} for {true:.4f}"


def test_a_pattern_that_alternates_pass_by_pass_is_not_noise():
    """Halton's first axis alternates between the pixel's halves pass by pass: a picture
    that alternates so converges at once, and halves of odd against even passes would
    take the alternation for noise. Dealt two passes at a time, the halves see none."""
    base = np.ones((*SHAPE, 4), np.float32)
    pics = [base * (1.5 if j % 2 else 0.5) for j in range(16)]
    assert [half_of(j) for j in range(8)] == [0, 0, 1, 1, 0, 0, 1, 1]
    est = _watch(pics).spread()
    assert max(est.values()) <= 1e-6, est


def test_unequal_halves_are_scaled():
    """Halves of 3 and 2 passes (a still stopped by the clock): the estimate still the
    size of the mean's error (sqrt(n_a n_b) / (n_a + n_b), not a half)."""
    rng = np.random.default_rng(5)
    level = np.ones((*SHAPE, 4))
    ratios = []
    for _ in range(20):
        pics = [level + rng.normal(0, 0.2, level.shape) for _ in range(5)]
        w = _watch(pics)
        assert w.counts == [3, 2]
        err = np.abs(np.mean(pics, 0)[..., :3] - 1).sum(-1)
        ratios.append(w.spread()[ALL] / (err[w.classes[ALL]].sum() / (3 * w.classes[ALL].sum())))
    assert abs(np.mean(ratios) - 1) <= 0.05, np.mean(ratios)


def test_the_classes_are_the_traced_objects_with_pixels_enough():
    objects = np.full(SHAPE, -1.0)
    objects[:10, :10] = 0  # 100 pixels
    objects[20, 20:23] = 1  # 3: in "all" only
    objects[30:40, 30:40] = 2  # not traced
    c = classes_of(objects, {0, 1}, {0: "a", 1: "b"})
    assert set(c) == {ALL, "a"}
    assert c[ALL].sum() == 103 and c["a"].sum() == 100


def _rough_small() -> Scene:
    sc = traced(small_default(64, 48), bounces=2, trace_samples=4, accumulate=64)
    return sc


def test_a_still_stops_at_its_target_and_is_the_still_of_that_many_passes(ctx):
    """The small default scene (rough knot, mirror sphere), 4 paths a pass, a target of
    5%: it stops before render.accumulate's 64 with its estimate at most the target, and
    the picture is byte for byte the still asked for that many passes.

    Its estimate against its true error, from a still of 128 passes: that one shares the
    stopped still's first passes, so the stopped still's error is the difference between
    the two and the long still's own error added in quadrature (the long one's from its
    estimate). Measured (it stops at 20 passes): the knot's estimate 1.00 of its error,
    all traced pixels' 1.09, the mirror sphere's 1.32 (at targets of 8% and 4% against a
    still of 256 passes: 1.02-1.06, 1.13-1.15, 1.4-1.5). The sphere's pixels' points are
    a stratified sequence, which converges faster than independent draws, and its
    silhouettes' coverage is jittered by a sequence too: the halves' spread reads both as
    noise, so the estimate errs on the safe side."""
    sc = _rough_small()
    watched = replace(sc, render=replace(sc.render, target_error=0.05))
    with Renderer(watched, context=ctx, float_output=True) as r:
        picture = np.asarray(r.render())
        done = r.converged
    assert done is not None and done.reason == "target", done
    assert done.passes < 64 and done.passes % 4 == 0
    assert max(done.estimate.values()) <= 0.05
    same = replace(sc, render=replace(sc.render, accumulate=done.passes))
    with Renderer(same, context=ctx, float_output=True) as r:
        assert np.array_equal(np.asarray(r.render()), picture)
        assert r.converged is None
    once = replace(sc, render=replace(sc.render, accumulate=1))
    with Renderer(once, context=ctx, float_output=True, surfaces=True) as r:
        names = object_names(sc.objects)
        classes = classes_of(r.surfaces()["object"], {0, 1}, names)
    long = replace(sc, render=replace(sc.render, accumulate=128, time_limit=1e6))
    with Renderer(long, context=ctx, float_output=True) as r:
        converged = np.asarray(r.render())[..., :3].astype(np.float64)
        floor = r.converged.estimate
    assert r.converged.passes == 128 and r.converged.reason == "most passes"
    err = np.abs(picture[..., :3] - converged).sum(-1)
    level = converged.sum(-1)
    for name, mask in classes.items():
        true = math.hypot(err[mask].sum() / level[mask].sum(), floor[name])
        ratio = done.estimate[name] / true
        high = 1.7 if "sphere" in name else 1.3
        assert 0.8 <= ratio <= high, f"{name}: estimate {done.estimate[name]:.4f}, error {true:.4f}"


def test_a_time_limit_stops_after_a_pass(ctx):
    sc = _rough_small()
    sc = replace(sc, render=replace(sc.render, time_limit=1e-6))
    with Renderer(sc, context=ctx, float_output=True) as r:
        picture = np.asarray(r.render())
        done = r.converged
    assert done.passes == 1 and done.reason == "time" and done.estimate == {}
    assert np.isfinite(picture).all()
    assert "1 passes" in done.describe() and "time limit" in done.describe()


@pytest.mark.parametrize("field", ["target_error", "time_limit"])
def test_a_stopping_rule_needs_passes_to_stop(field):
    with pytest.raises(SceneError, match=f"render.{field}: .*accumulate >= "):
        scene_from_dict({"render": {"reflections": "traced", "bounces": 1, field: 0.05}})


def test_the_command_line_says_where_it_stopped(tmp_path):
    out = tmp_path / "still.png"
    res = run_vkenv(
        "render", "--size", "32x24", "--reflections", "traced", "--bounces", "1",
        "--trace-samples", "2", "--accumulate", "64", "--target-error", "0.2", "-o", out,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    line = next(x for x in res.stdout.splitlines() if x.startswith("traced: "))
    assert "passes in" in line and "reached the target error" in line, line
    assert "estimated error" in line and out.exists()
    before = out.read_bytes()
    bad = run_vkenv(
        "render", "--reflections", "traced", "--bounces", "1", "--target-error", "0.02",
        "-o", out,
    )  # fmt: skip
    assert bad.returncode != 0 and out.read_bytes() == before
    assert "target_error" in bad.stderr and "accumulate >= 4" in bad.stderr, bad.stderr
