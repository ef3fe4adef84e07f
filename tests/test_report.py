"""The accuracy report's own figures, on cases computed by hand (no GPU)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from vkenv.accuracy import ACCURACY_METHODS, Reference, default_methods, measure, pareto


def test_error_figures_of_a_hand_computed_case():
    # Three covered pixels (the fourth is masked out and wildly wrong), grey radiance.
    ref = np.zeros((2, 2, 3))
    ref[0, 0], ref[0, 1], ref[1, 0], ref[1, 1] = 1.0, 2.0, 3.0, 100.0
    img = ref.copy()
    img[0, 0] = 1.5  # +0.5 on every channel
    img[0, 1] = 1.0  # -1.0
    img[1, 1] = -50.0  # outside the mask: must not count
    mask = np.array([[True, True], [True, False]])
    got = measure(img, Reference(0.5, ref, 0.0), mask, hdr=True)
    # errors per covered pixel: 0.5, -1, 0 (each on 3 channels): RMSE = sqrt((0.25+1)/3)
    rmse = math.sqrt((0.25 + 1.0) / 3)
    assert got["rmse"] == pytest.approx(rmse, rel=1e-12)
    assert got["rel_rmse"] == pytest.approx(rmse / 2.0, rel=1e-12)  # mean covered ref 2
    assert got["max_error"] == pytest.approx(1.0)
    assert got["energy"] == pytest.approx((1.5 + 1.0 + 3.0) / 6.0, rel=1e-12)
    assert got["nonfinite"] == 0


def test_relative_error_is_relative_to_the_mean_radiance_however_dim():
    # The same case a hundred times dimmer: the relative figures do not change.
    ref = np.full((1, 2, 3), 0.01)
    img = ref.copy()
    img[0, 0] = 0.02
    got = measure(img, Reference(0.5, ref, 0.0), np.ones((1, 2), bool), hdr=True)
    rmse = math.sqrt(0.01**2 / 2)
    assert got["rmse"] == pytest.approx(rmse, rel=1e-9)
    assert got["rel_rmse"] == pytest.approx(rmse / 0.01, rel=1e-9)
    assert got["energy"] == pytest.approx(1.5, rel=1e-9)


def test_non_finite_pixels_are_counted_and_not_averaged():
    ref = np.ones((1, 2, 3))
    img = ref.copy()
    img[0, 1] = np.nan
    got = measure(img, Reference(0.5, ref, 0.0), np.ones((1, 2), bool), hdr=True)
    assert got["nonfinite"] == 1
    # The NaN pixel counts as 0: error 1 on one of two pixels.
    assert got["rmse"] == pytest.approx(math.sqrt(0.5), rel=1e-12)


def test_identical_images_have_no_error_at_all():
    rng = np.random.default_rng(3)
    ref = rng.random((8, 8, 3))
    got = measure(ref.copy(), Reference(0.5, ref, 0.0), np.ones((8, 8), bool), hdr=False)
    assert got["rmse"] == 0 and got["max_error"] == 0 and got["flip"] == 0
    assert got["energy"] == pytest.approx(1.0)


def test_pareto_front():
    pts = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.1), (0.5, 0.9), (4.0, 0.1)]
    assert pareto(pts) == [(0.5, 0.9), (1.0, 0.5), (3.0, 0.1)]


def test_every_method_has_a_colour_and_a_sweep():
    methods = default_methods(mc_samples=(4,), prefilter_samples=(8,))
    assert {m.name for m in methods} == set(ACCURACY_METHODS)
    for m in methods:
        assert m.spec.colour and m.material(0.5).model in ("lod", "blend", "mc", "prefiltered")


def test_the_default_sweep_covers_every_level_and_the_space_between():
    from vkenv.accuracy import roughness_sweep
    from vkenv.ggx import DEFAULT_LEVELS, level_roughness

    sweep = roughness_sweep()
    assert sweep[0] == 0.02 and sweep[-1] == 1.0
    assert max(b - a for a, b in itertools.pairwise(sweep)) <= 0.02 + 1e-9
    for k in range(1, DEFAULT_LEVELS):
        assert round(level_roughness(k, DEFAULT_LEVELS), 6) in sweep


def test_the_headline_is_the_worst_case_over_the_sweep():
    from vkenv.accuracy import Row, headline_table, summarise

    def row(method, value, rough, rel):
        return Row(method, "N", value, rough, rel, rel, rel, 0, 1, 0, 2.0, None)

    rows = [
        row("mc", 4, 0.2, 0.1),
        row("mc", 4, 0.4, 0.5),
        row("mc", 16, 0.2, 0.2),
        row("mc", 16, 0.4, 0.3),
    ]
    s = summarise(rows)
    assert [(x.value, x.worst, x.worst_at) for x in s] == [(4, 0.5, 0.4), (16, 0.3, 0.4)]
    assert s[0].mean == pytest.approx(0.3)
    table = headline_table(s)
    # N=16 is the better by its worst case (0.3 < 0.5), though N=4 has the better point.
    assert "| **mc** | N=16 | **0.3000** | 0.4 |" in table


def test_a_scene_rows_bias_is_signed_where_its_error_is_not():
    """`vkenv accuracy --scene`'s bias: +0.5 on one pixel and -0.5 on another of a truth
    of 1 and 3 are an error of 1/4 and a bias of 0; all +0.5 is a bias of +1/4. The
    bias table prints each with its sign."""
    from vkenv.accuracy.scene import SceneRow, bias_table, relative_bias, relative_error

    truth = np.array([[[1.0] * 3, [3.0] * 3]])
    mask = np.ones((1, 2), bool)
    spread = truth + np.array([[[0.5] * 3, [-0.5] * 3]])
    assert relative_error(spread, truth, mask) == pytest.approx(0.25)
    assert relative_bias(spread, truth, mask) == pytest.approx(0.0)
    assert relative_bias(truth + 0.5, truth, mask) == pytest.approx(0.25)
    assert relative_bias(truth - 0.5, truth, mask) == pytest.approx(-0.25)
    assert math.isnan(relative_bias(truth, truth, ~mask))
    m = {"all": mask, "other": ~mask}
    row = SceneRow("r", 1, "lecture", 1.0, {"all": 0.25, "other": float("nan")}, 0,
                   {"all": -0.25, "other": float("nan")})  # fmt: skip
    assert "| r | -25.0% | – |" in bias_table([row], m)
