"""The cube map on the GPU: mip chain by blits, equirect conversion by compute."""

import numpy as np
import pytest

from vkenv.colour import linear_to_srgb, srgb_to_linear
from vkenv.cubemap import equirect_to_cube
from vkenv.envdata import host_environment
from vkenv.environment import CubeFaces, Equirect
from vkenv.formats import mip_levels
from vkenv.gpu.cube import CubeMap

pytestmark = pytest.mark.vulkan


def _faces(n, hdr, seed=0):
    rng = np.random.default_rng(seed)
    # A different brightness per face, so a face left empty or copied from another shows.
    scale = np.linspace(0.2, 1.0, 6)[:, None, None, None]
    if hdr:
        rgb = (rng.random((6, n, n, 3)) * scale * 50).astype(np.float32)
        return CubeFaces(np.concatenate([rgb, np.ones((6, n, n, 1), np.float32)], -1), "hdr")
    rgb = np.round(rng.random((6, n, n, 3)) * scale * 255).astype(np.uint8)
    return CubeFaces(np.concatenate([rgb, np.full((6, n, n, 1), 255, np.uint8)], -1), "ldr")


def _linear(level, fmt):
    return (
        srgb_to_linear(level[..., :3] / 255.0)
        if fmt == "rgba8-srgb"
        else level[..., :3].astype(np.float64)
    )


@pytest.mark.parametrize("hdr", [False, True])
def test_mip_chain_has_every_level_and_preserves_each_face_mean(ctx, hdr):
    n = 64
    cube = CubeMap(ctx, host_environment(_faces(n, hdr)))
    try:
        assert cube.levels == mip_levels(n) == 7
        base = _linear(cube.read_level(0), cube.format).mean(axis=(1, 2))
        for level in range(cube.levels):
            img = cube.read_level(level)
            assert img.shape == (6, n >> level, n >> level, 4)
            mean = _linear(img, cube.format).mean(axis=(1, 2))
            # A 2:1 linear blit is a 2x2 box filter, which keeps the mean exactly; what is
            # left is rounding each level to its format, and it accumulates down the chain.
            # Half float: measured 0.03% per level (the 2^-12 rounding bias), bound 0.05%.
            # 8-bit sRGB on lavapipe: its blit filters through low-precision linear values
            # and drifts 0.27-0.44 of an 8-bit step per level (measured, four seeds), so
            # the bound is 0.5 step per level on the encoded mean. A face left empty or
            # copied from face 0 (the known cube-blit driver bug) is off by 40 steps or more.
            if hdr:
                np.testing.assert_allclose(
                    mean, base, rtol=5e-4 * max(level, 1), err_msg=f"level {level} of {cube.levels}"
                )
            else:
                steps = np.abs(linear_to_srgb(mean) - linear_to_srgb(base)) * 255
                assert steps.max() <= 0.5 * level + 1e-9, (level, steps.max())
    finally:
        cube.destroy()


def test_one_texel_cube_has_one_level(ctx):
    cube = CubeMap(ctx, host_environment(_faces(1, False)))
    try:
        assert cube.levels == 1
        assert cube.read_level(0).shape == (6, 1, 1, 4)
    finally:
        cube.destroy()


def test_non_power_of_two_chain_sizes(ctx):
    cube = CubeMap(ctx, host_environment(_faces(48, True)))
    try:
        assert [cube.read_level(i).shape[1] for i in range(cube.levels)] == [48, 24, 12, 6, 3, 1]
    finally:
        cube.destroy()


@pytest.mark.parametrize("hdr", [False, True])
def test_equirect_conversion_matches_cpu_reference(ctx, hdr):
    rng = np.random.default_rng(3)
    h, w, n = 32, 64, 24
    coarse = rng.random((h, w, 3))
    if hdr:
        image = np.concatenate([coarse * 20, np.ones((h, w, 1))], -1).astype(np.float32)
        linear = image[..., :3].astype(np.float64)
    else:
        image = np.concatenate([np.round(coarse * 255), np.full((h, w, 1), 255)], -1)
        image = image.astype(np.uint8)
        linear = srgb_to_linear(image[..., :3] / 255.0)
    cube = CubeMap(ctx, host_environment(Equirect(image, "eq"), size=n))
    try:
        got = cube.read_level(0)[..., :3].astype(np.float64)
    finally:
        cube.destroy()
    ref = equirect_to_cube(linear, n)
    if hdr:
        # Half-float storage (2^-11 relative) plus lavapipe's 8-bit bilinear weights:
        # a 1/256 step of the difference between neighbours, here up to ~20 units.
        err = np.abs(got - ref)
        assert err.max() < 20 / 256 + 20 * 2**-11, err.max()
    else:
        # Compared as 8-bit sRGB, the unit the source has: one rounding step on each side.
        err = np.abs(linear_to_srgb(got) - linear_to_srgb(ref)) * 255
        assert err.max() <= 2, err.max()
