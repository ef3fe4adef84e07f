"""The sRGB transfer functions and the tone maps, against values the curves define, and
the shaders' tone maps against the CPU's on a constant environment."""

from __future__ import annotations

import numpy as np
import pytest

from vkenv.colour import linear_to_srgb, srgb_to_linear, to_srgb8, tonemap


@pytest.mark.parametrize(
    ("linear", "encoded"),
    [
        # IEC 61966-2-1: 12.92 x below 0.0031308, 1.055 x^(1/2.4) - 0.055 above.
        (0.0, 0.0),
        (0.001, 0.01292),
        (0.0031308, 0.0404499),
        (0.18, 0.4613561),
        (0.5, 0.7353570),
        (1.0, 1.0),
    ],
)
def test_srgb_encode_and_decode_at_defined_points(linear, encoded):
    assert linear_to_srgb(linear) == pytest.approx(encoded, abs=2e-7)
    assert srgb_to_linear(encoded) == pytest.approx(linear, abs=2e-7)


def test_srgb_round_trips_every_8_bit_code():
    codes = np.arange(256)
    assert np.array_equal(to_srgb8(srgb_to_linear(codes / 255.0)), codes)


def test_the_two_pieces_meet():
    below, above = 0.0031308 * (1 - 1e-9), 0.0031308 * (1 + 1e-9)
    assert linear_to_srgb(above) - linear_to_srgb(below) == pytest.approx(0, abs=1e-7)


@pytest.mark.parametrize(
    ("method", "x", "want"),
    [
        ("none", 0.25, 0.25),
        ("none", 3.0, 1.0),
        ("reinhard", 1.0, 0.5),
        ("reinhard", 3.0, 0.75),
        # Narkowicz 2015: x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14).
        ("aces", 1.0, 2.54 / 3.16),
        ("aces", 0.1, 0.1 * 0.281 / (0.1 * 0.833 + 0.14)),
    ],
)
def test_tone_maps_by_hand(method, x, want):
    assert float(tonemap(np.array(x), method)) == pytest.approx(want, rel=1e-12)


@pytest.mark.vulkan
@pytest.mark.parametrize(
    ("method", "exposure", "value"),
    [("none", 1.0, 0.3), ("none", 0.5, 1.2), ("reinhard", 2.0, 1.5), ("aces", 1.0, 0.8)],
)
def test_the_shaders_tone_map_is_the_cpus(ctx, method, exposure, value):
    """A constant HDR environment seen in a mirror: every pixel, object and sky, is the
    CPU's tone map of that radiance, sRGB-encoded, to within one 8-bit step (the GPU's
    float32 arithmetic and the sRGB store's rounding)."""
    from vkenv import Renderer, scene_from_dict
    from vkenv.envdata import CubeFaces, host_environment
    from vkenv.prepare import prepare

    faces = np.full((6, 8, 8, 4), value, np.float32)
    faces[..., 3] = 1
    sc = scene_from_dict(
        {
            "render": {"width": 32, "height": 32, "tonemap": method, "exposure": exposure},
            "objects": [{"shape": "sphere"}],
        }
    )
    prepared = prepare(sc, environment=host_environment(CubeFaces(faces, "constant")))
    with Renderer(sc, context=ctx, prepared=prepared) as r:
        img = r.render()[..., :3].astype(int)
    want = int(to_srgb8(tonemap(np.array(value), method, exposure)))
    assert np.abs(img - want).max() <= 1, (np.unique(img), want)
