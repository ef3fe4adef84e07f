"""The GGX ground truth and the methods measured against it (docs/accuracy.md)."""

import numpy as np
import pytest
from helpers import run_vkenv

from vkenv import Renderer, scene_from_dict
from vkenv.accuracy import accuracy_scene, direction_pass, measure, references
from vkenv.colour import srgb_to_linear
from vkenv.envdata import host_environment
from vkenv.environment import CubeFaces, generate_faces
from vkenv.ggx import level_roughness, lobe_cpu, texel_solid_angles
from vkenv.gpu.cube import CubeMap
from vkenv.gpu.prefilter import PrefilteredCube
from vkenv.gpu.reference import ReferenceIntegrator
from vkenv.materials import Material

pytestmark = pytest.mark.vulkan


def sphere(source="sky", size=64):
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2]},
            "environment": {"source": source, "size": size},
            "objects": [{"shape": "sphere"}],
        }
    )


def constant_faces(n, value):
    faces = np.full((6, n, n, 4), value, np.float32)
    faces[..., 3] = 1
    return CubeFaces(faces, "constant")


def test_texel_solid_angles_cover_the_sphere():
    assert texel_solid_angles(7).sum() == pytest.approx(4 * np.pi, rel=1e-12)


@pytest.mark.slow
def test_mc_error_falls_as_one_over_sqrt_n(ctx):
    """Per-pixel Monte Carlo without filtering is unbiased but for the ratio estimator's
    O(1/N): its relative RMSE times sqrt(N) must stay constant. Measured from N = 4 to 256
    at roughness 0.3 and 0.7: constant to 5% and 9%; bound: within a factor 1.25."""
    with Renderer(accuracy_scene(sphere(), 48), float_output=True, context=ctx) as r:
        dirs, mask = direction_pass(r)
        for rough in (0.3, 0.7):
            (ref,) = references(r, dirs, mask, (rough,), 65536)
            scaled = []
            for n in (4, 16, 64, 256):
                r.set_materials(Material(model="mc", roughness=rough, samples=n, filtered=False))
                err = measure(r.render()[..., :3].astype(float), ref, mask, hdr=False)
                scaled.append(err["rel_rmse"] * np.sqrt(n))
            assert max(scaled) / min(scaled) < 1.25, (rough, scaled)
            assert ref.noise < 0.01  # the reference is far better than what it judges


@pytest.fixture
def sky_cube(ctx):
    cube = CubeMap(ctx, host_environment(generate_faces("sky", 32)))
    yield cube
    cube.destroy()


@pytest.mark.slow
def test_gpu_and_cpu_references_converge_to_each_other(ctx, sky_cube):
    rng = np.random.default_rng(11)
    dirs = rng.normal(size=(48, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    level0 = srgb_to_linear(sky_cube.read_level(0)[..., :3] / 255.0)
    integ = ReferenceIntegrator(ctx, sky_cube)
    try:
        for rough in (0.5, 1.0):
            cpu = lobe_cpu(level0, dirs, rough, grid=128)
            scale = np.abs(cpu).mean()
            errs = {}
            for n in (256, 65536):
                a = integ.integrate(dirs, rough, n, seed=1)
                b = integ.integrate(dirs, rough, n, seed=2)
                noise = np.sqrt(np.mean((a - b) ** 2) / 2) / scale
                errs[n] = np.sqrt(np.mean((a - cpu) ** 2)) / scale
            # The gap is the GPU's own noise plus a floor: the CPU quadrature grid and
            # lavapipe's 8-bit-weight sRGB filtering. Measured at 65536 samples: gap
            # 0.22-0.29% with noise 0.19-0.29%. Bound: twice the noise plus 0.2%.
            assert errs[65536] < 2 * noise + 2e-3, (rough, errs, noise)
            # ... and it closes at least as fast as 1/sqrt(N) (16x for 256x the samples;
            # the reference's randomised quasi-Monte Carlo converges faster still).
            assert errs[256] / errs[65536] > 6, (rough, errs)
    finally:
        integ.destroy()


@pytest.mark.parametrize("hdr", [True, False])
def test_prefiltered_map_at_roughness_zero_is_the_source(ctx, hdr):
    from vkenv.colour import linear_to_srgb

    rng = np.random.default_rng(5)
    if hdr:
        src = CubeFaces(rng.random((6, 32, 32, 4)).astype(np.float32) * 8, "random")
    else:
        src = generate_faces("sky", 32)
    cube = CubeMap(ctx, host_environment(src))
    pre = PrefilteredCube(ctx, cube, samples=64)
    try:
        assert level_roughness(0, pre.levels) == 0.0
        source = cube.read_level(0)[..., :3]
        level0 = pre.read_level(0)[..., :3]
        if hdr:
            # Level 0 copies the texels (texelFetch), half float to half float: exact.
            assert np.array_equal(level0, source)
        else:
            # sRGB texels decoded to half float: encoding them again gives the bytes back.
            back = np.round(linear_to_srgb(level0.astype(np.float64)) * 255)
            assert np.array_equal(back.astype(np.uint8), source)
    finally:
        pre.destroy()
        cube.destroy()


def test_white_furnace(ctx):
    """A constant environment stays constant through every method: no energy lost or made."""
    cube = CubeMap(ctx, host_environment(constant_faces(32, 0.5)))
    pre = PrefilteredCube(ctx, cube, samples=256)
    integ = ReferenceIntegrator(ctx, cube)
    try:
        for level in range(pre.levels):
            lv = pre.read_level(level)[..., :3].astype(np.float64)
            # Half-float storage of 0.5 is exact; sums of 0.5 * w / sum(w) round in fp32.
            np.testing.assert_allclose(lv, 0.5, rtol=1e-3, err_msg=f"level {level}")
        rng = np.random.default_rng(2)
        dirs = rng.normal(size=(64, 3))
        np.testing.assert_allclose(integ.integrate(dirs, 0.8, 1024), 0.5, rtol=1e-4)
    finally:
        integ.destroy()
        pre.destroy()
        cube.destroy()


def test_white_furnace_renders(render, tmp_path):
    from vkenv.images import write_float

    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_float(tmp_path / f"{name}.exr", np.full((16, 16, 3), 0.5, np.float32))
    src = str(tmp_path / "{face}.exr")
    for mat in (
        {"model": "mc", "roughness": 0.6, "samples": 32},
        {"model": "mc", "roughness": 0.6, "samples": 32, "filtered": False},
        {"model": "prefiltered", "roughness": 0.6},
        {"model": "blend", "roughness": 0.6, "lod": 3},
    ):
        scene = scene_from_dict(
            {
                "environment": {"source": src, "background": False},
                "render": {"width": 48, "height": 48, "samples": 1},
                "objects": [{"material": mat}],
            }
        )
        img = render(scene, float_output=True)[..., :3]
        covered = img.max(axis=-1) > 0
        assert covered.sum() > 500
        np.testing.assert_allclose(img[covered], 0.5, rtol=1e-3, err_msg=str(mat))


def test_stiff_sun_prefilter_stays_finite_and_conserves_energy(ctx):
    """A sun 10^4 times the sky: the prefilter must not overflow half floats or lose the
    sun's energy. A normalised zonal lobe keeps the sphere's mean radiance; filtered
    importance sampling reads blurred source levels, which brightens a sun that small.
    Measured at 64² and 512 samples: +0.0% to +4.4% per level (+5.3% at 256²; at 64 samples
    up to +46%, see docs/accuracy.md). Bound: 6%."""
    cube = CubeMap(ctx, host_environment(generate_faces("sky-hdr", 64)))
    pre = PrefilteredCube(ctx, cube, samples=512)
    try:
        w = texel_solid_angles(64)
        base = (cube.read_level(0)[..., :3].astype(np.float64) * w[..., None]).sum((0, 1, 2))
        for level in range(pre.levels):
            lv = pre.read_level(level)[..., :3].astype(np.float64)
            assert np.all(np.isfinite(lv)) and lv.max() < 65504
            wl = texel_solid_angles(lv.shape[1])
            mean = (lv * wl[..., None]).sum((0, 1, 2))
            np.testing.assert_allclose(mean, base, rtol=0.06, err_msg=f"level {level}")
    finally:
        pre.destroy()
        cube.destroy()


@pytest.mark.slow
def test_accuracy_command_writes_table_csv_and_plot(tmp_path):
    res = run_vkenv(
        "accuracy",
        "--size",
        "24",
        "--roughness",
        "0.3:0.5:0.2",
        "--methods",
        "lod,mc,prefiltered",
        "--mc-samples",
        "1,8",
        "--prefilter-samples",
        "16",
        "--reference-samples",
        "256",
        "--frames",
        "1",
        "-q",
        "-o",
        str(tmp_path / "acc"),
    )
    assert res.returncode == 0, res.stderr
    csv_text = (tmp_path / "acc.csv").read_text().splitlines()
    assert csv_text[0].startswith("method,parameter,value,roughness,rmse,rel_rmse")
    # (6 lod levels + 2 mc sample counts + 1 prefilter) methods at 2 roughness values.
    assert len(csv_text) == 1 + 2 * (6 + 2 + 1)
    md = (tmp_path / "acc.md").read_text()
    assert "## Worst case over the sweep" in md and "| prefiltered |" in md
    assert "over 2 roughness values from 0.3 to 0.5" in md
    for png in ("acc.png", "acc-roughness.png"):
        assert (tmp_path / png).stat().st_size > 10000


@pytest.mark.slow
def test_sun_split_prefilter_conserves_the_suns_energy(ctx):
    """With the sun split off, the levels hold the smooth rest and the light list the sun's
    excess: together they keep the source's energy (each level's solid-angle-weighted sum
    plus the sum of excess x omega). Bound 1% (3% on a 64² source, whose smooth rest is
    coarser); filtered importance sampling of the unsplit sun gains up to +46%."""
    for n, samples, rtol in ((256, 64, 1e-2), (64, 512, 3e-2)):
        cube = CubeMap(ctx, host_environment(generate_faces("sky-hdr", n)))
        pre = PrefilteredCube(ctx, cube, samples=samples, split_sun=True)
        try:
            assert pre.sun_texels > 0 and len(pre.sun_rows) == pre.sun_texels
            w = texel_solid_angles(n)
            base = (cube.read_level(0)[..., :3].astype(np.float64) * w[..., None]).sum((0, 1, 2))
            rows = pre.sun_rows.astype(np.float64)
            sun = (rows[:, 4:7] * rows[:, 7:8]).sum(axis=0)
            for level in range(pre.levels):
                lv = pre.read_level(level)[..., :3].astype(np.float64)
                assert np.all(np.isfinite(lv))
                mean = (lv * texel_solid_angles(lv.shape[1])[..., None]).sum((0, 1, 2))
                np.testing.assert_allclose(
                    mean + sun, base, rtol=rtol, err_msg=f"{n} level {level}"
                )
        finally:
            pre.destroy()
            cube.destroy()


def test_the_stored_normaliser_table_is_the_computed_one_bit_for_bit():
    """The table is stored (vkenv/tables.py: every render made it, 0.37 s); it must be
    what `make_normaliser_table` computes, to the last bit."""
    from vkenv.lights import make_normaliser_table, normaliser_table

    stored, made = normaliser_table(), make_normaliser_table()
    assert stored.dtype == made.dtype == np.float32
    assert stored.tobytes() == made.tobytes()


def test_light_list_normaliser_table_is_the_lobe_integral():
    from vkenv.ggx import lobe_normaliser
    from vkenv.lights import NORMALISER_STEPS, normaliser_table

    table = normaliser_table()
    assert len(table) == NORMALISER_STEPS and table[0] == 4.0
    rng = np.random.default_rng(4)
    for alpha in rng.uniform(0.01, 1.0, 12):
        x = alpha * (NORMALISER_STEPS - 1)
        i = int(x)
        interp = table[i] + (table[i + 1] - table[i]) * (x - i)
        assert interp == pytest.approx(lobe_normaliser(float(alpha)), rel=1e-3)


@pytest.mark.slow
def test_bright_sources_per_pixel_hold_over_the_whole_roughness_sweep(ctx):
    """The small-sun sky, the prefiltered map with the sun split off and added per pixel at
    the pixel's roughness, against the split-sum ground truth, swept from 0.02 to 0.5 with
    the narrow-lobe range (lobes 0.3 to 2 texels wide) every 0.005. When the levels held
    the sun it was 20% off at the stored level 0.253 and up to 1058% between levels; the
    first per-pixel version was 26% at 0.04 here and 260% on a 128² sphere. Measured now
    with this cheap run (256 prefilter and 8192 x 2 reference samples, 64²): at most 11.5%
    (at 0.05, where the near quadrature hands over to the light list) and at most 7.9% from
    0.055 up, where the reference's own noise reaches 12% by roughness 0.5."""
    from vkenv.accuracy import default_methods, run_accuracy

    sc = sphere("sky-hdr", 256)
    sweep = (0.02, 0.03, 0.04, 0.045, 0.05, 0.055, 0.06, 0.07, 0.08, 0.1, 0.15, 0.18, 0.22)
    sweep += (0.3, 0.36, 0.5)
    rows, _ = run_accuracy(
        sc,
        methods=default_methods(("prefiltered-sun",), prefilter_samples=(256,)),
        roughness=sweep,
        size=64,
        reference_samples=8192,
        frames=1,
        context=ctx,
    )
    worst = {r.roughness: r.rel_rmse for r in rows}
    assert max(worst.values()) < 0.2, worst
    assert max(v for k, v in worst.items() if k >= 0.055) < 0.12, worst


@pytest.mark.slow
def test_a_studio_hdri_with_large_bright_areas_is_bounded_and_holds(ctx):
    """The studio: three softboxes of thousands of texels and a bulb. Splitting every
    bright texel made 28,000 lights at 256² (a 320x180 frame: 17 minutes); now the compact
    sources (the bulb) are lights and the softboxes stay in the prefiltered map. Measured
    with this run (128² cube, 256 prefilter and 8192 x 2 reference samples, 64²): 29% and
    28% at roughness 0.05 and 0.1 (the softboxes' edges in the map's low levels; all
    texels split gave 1.5%, at 7.5 times the time and no bound), 7-10% from 0.2 up; the
    prefiltered map with nothing split: 99% and 141%, the bulb aliasing."""
    from vkenv.accuracy import default_methods, run_accuracy

    rows, _ = run_accuracy(
        sphere("studio", 128),
        methods=default_methods(("prefiltered-sun", "prefiltered"), prefilter_samples=(256,)),
        roughness=(0.05, 0.1, 0.2, 0.35, 0.5),
        size=64,
        reference_samples=8192,
        frames=1,
        context=ctx,
    )
    sun = {r.roughness: r.rel_rmse for r in rows if r.method == "prefiltered-sun"}
    fis = {r.roughness: r.rel_rmse for r in rows if r.method == "prefiltered"}
    assert max(sun.values()) < 0.4, sun
    assert max(v for k, v in sun.items() if k >= 0.2) < 0.15, sun
    assert all(sun[k] < fis[k] for k in sun), (sun, fis)


def test_lobe_normaliser_matches_a_quadrature():
    from vkenv.cubemap import face_texel_directions
    from vkenv.ggx import ggx_d, lobe_normaliser

    dirs = face_texel_directions(256).reshape(-1, 3)
    omega = texel_solid_angles(256).reshape(-1)
    c = dirs[:, 2]
    for alpha in (0.0625, 0.25, 1.0):
        w = np.where(c > 0, ggx_d(np.sqrt(np.clip((1 + c) / 2, 0, 1)), alpha) * c, 0)
        assert lobe_normaliser(alpha) == pytest.approx(float(np.sum(w * omega)), rel=1e-3)


def oriented_faces(n: int) -> CubeFaces:
    """A smooth HDR environment with no symmetry: every axis and sign, and each face's
    own (s, t) orientation, give a different value; a mirrored or swapped face is far off."""
    from vkenv.cubemap import face_texel_directions

    d = face_texel_directions(n)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    rgb = np.stack([2 + x + 0.4 * y * z, 2 + 0.8 * y - 0.3 * x * z, 2 + 0.6 * z + 0.5 * x * y], -1)
    return CubeFaces(np.concatenate([rgb, np.ones_like(x)[..., None]], -1).astype(np.float32), "o")


@pytest.mark.slow
def test_every_prefiltered_level_is_the_lobe_integral_in_its_own_orientation(ctx):
    """Level k, texel by texel, against the CPU quadrature of the GGX lobe of the roughness
    level k holds (`level_roughness`), around that texel's own direction: catches a level
    stored for the wrong roughness, a flipped or swapped face, or a transposed texel grid."""
    from vkenv.cubemap import face_texel_directions

    src = oriented_faces(32)
    cube = CubeMap(ctx, host_environment(src))
    pre = PrefilteredCube(ctx, cube, samples=1024)
    try:
        worst = []
        for level in range(pre.levels):
            got = pre.read_level(level)[..., :3].astype(np.float64)
            n = got.shape[1]
            dirs = face_texel_directions(n).reshape(-1, 3)
            want = lobe_cpu(src.faces[..., :3], dirs, level_roughness(level, pre.levels), grid=96)
            rel = np.abs(got.reshape(-1, 3) - want).max() / np.abs(want).mean()
            worst.append(rel)
        # Measured: at most 0.6% (level 1, the narrowest lobe: filtered importance sampling
        # against the 96² quadrature). A mirrored face or a level one step off is > 5%.
        assert max(worst) < 0.015, worst
    finally:
        pre.destroy()
        cube.destroy()


def test_prefiltered_lookup_at_and_between_levels(ctx):
    """reflect.frag reads level (L - 1) roughness^(1/p) trilinearly: every pixel of a
    rendered sphere, swept over roughness at and between the stored levels, equals the
    blend of the two nearest levels (read back from the GPU) at that fraction. The renderer
    is made with everything on, so every level exists from the start."""
    from vkenv.cubemap import sample_cube_bilinear
    from vkenv.prepare import prepare

    src = oriented_faces(128)
    sc = scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2]},
            "environment": {"source": "sky", "background": False, "prefilter_samples": 64},
            "render": {"width": 48, "height": 48},
            "objects": [{"shape": "sphere", "material": {"model": "prefiltered"}}],
        }
    )
    # The scene's own environment replaced by the oriented one, through the host stage.
    env = host_environment(src)
    prepared = prepare(sc, float_output=True, everything=True, environment=env)
    with Renderer(sc, context=ctx, float_output=True, prepared=prepared, everything=True) as r:
        layout = r.prefiltered.layout
        assert (layout.first, layout.stored) == (0, layout.levels)
        levels = [
            r.prefiltered.read_level(k)[..., :3].astype(np.float64) for k in range(layout.levels)
        ]
        directions, mask = direction_pass(r)
        d = directions[mask]
        last = len(levels) - 1
        pre = r.prefiltered
        worst, small = {}, {}
        for rough in np.round(np.arange(0.0, 1.0001, 0.05), 2):
            r.set_materials(Material(model="prefiltered", roughness=float(rough)))
            assert r.prefiltered is pre  # every level was there: nothing is remade
            got = r.render()[..., :3].astype(np.float64)[mask]
            lod = layout.lod(float(rough))
            lo = int(np.floor(lod))
            hi, f = min(lo + 1, last), lod - lo
            want = (1 - f) * sample_cube_bilinear(levels[lo], d) + f * sample_cube_bilinear(
                levels[hi], d
            )
            worst[float(rough)] = float(np.abs(got - want).max() / np.abs(want).mean())
            small[float(rough)] = src.faces.shape[1] >> hi < 32
    # Measured on a 128² source (7 levels, the last 2²): 1.7e-7 while both levels read have
    # faces of 32² or more, then growing as the faces shrink (0.1% reading 16², 1.35% at
    # roughness 1 on 2²), where more lookups fall on seamless edge and corner taps that
    # differ from the CPU's. The same comparison with a lookup at
    # roughness^0.6 is off by more than 1% on the large faces too.
    assert max(v for k, v in worst.items() if not small[k]) < 1e-5, worst
    assert max(worst.values()) < 0.02, worst


def test_supersampling_averages_the_finer_render_in_linear_light(ctx):
    """render.supersample = 2 is the 2x render, averaged in 2x2 blocks: exactly for float
    output, and for PNG output the average encoded once (to within the float32 mean)."""
    from vkenv.colour import to_srgb8

    base = sphere("sky", 64)
    base = base.with_overrides(render={"width": 40, "height": 32})
    fine = base.with_overrides(render={"width": 80, "height": 64})
    two = base.with_overrides(render={"supersample": 2})
    with Renderer(fine, context=ctx, float_output=True) as r:
        f = r.render().astype(np.float64)
    mean = f.reshape(32, 2, 40, 2, 4).mean(axis=(1, 3))
    with Renderer(two, context=ctx, float_output=True) as r:
        got = r.render()
    assert got.shape == (32, 40, 4) and np.allclose(got, mean, atol=1e-6)
    with Renderer(two, context=ctx) as r:
        png = r.render()
    # The LDR sky lies in [0, 1]: the float render is the PNG's tone map ("none") unclamped.
    assert np.abs(png.astype(int) - to_srgb8(mean).astype(int)).max() <= 1


def test_a_supersampled_mirror_is_the_reference_mirror(ctx):
    """Against the pixel-area average (8x8 sub-samples), on the sky at 64²: the lecture's
    automatic level of detail and the point-sampled mirror are 10% and 15% off, the 4x4
    supersampled mirror 3.5% (measured 0.099, 0.150, 0.035)."""
    from vkenv.accuracy.mirror import mirror_study

    rows = {r.method: r for r in mirror_study(sphere("sky", 256), size=64, factor=8, context=ctx)}
    auto = rows["mirror (texture, automatic lod)"].rel_rmse
    point = rows["point-sampled (textureLod 0)"].rel_rmse
    ss = rows["mirror, render.supersample = 4"].rel_rmse
    assert ss < 0.5 * min(auto, point), rows
    assert auto < 0.13 and point < 0.2 and ss < 0.05, rows
    assert all(abs(r.energy - 1) < 0.01 for r in rows.values()), rows


@pytest.mark.slow
def test_full_brdf_ground_truth_gpu_against_cpu_quadrature(ctx):
    """The full-BRDF reference (normal and view apart, Smith shadowing, F = 1) computed two
    independent ways: randomised quasi-Monte Carlo on the GPU and a float64 quadrature on
    the CPU. Measured: within 0.4% on the sky, 0.04% on a constant environment."""
    from vkenv.ggx import brdf_cpu
    from vkenv.gpu.reference import BrdfIntegrator

    rng = np.random.default_rng(1)
    n = rng.normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = rng.normal(size=(40, 3))
    t -= (t * n).sum(1, keepdims=True) * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    angle = np.radians(rng.uniform(0, 80, 40))[:, None]
    v = np.cos(angle) * n + np.sin(angle) * t
    cube = CubeMap(ctx, host_environment(generate_faces("sky", 32)))
    integ = BrdfIntegrator(ctx, cube)
    try:
        faces = srgb_to_linear(cube.read_level(0)[..., :3] / 255.0)
        for rough in (0.3, 0.7, 1.0):
            gpu = integ.integrate(n, v, rough, 16384).astype(np.float64)
            cpu = brdf_cpu(faces, n, v, rough, grid=128)
            assert np.abs(gpu - cpu).max() / np.abs(cpu).mean() < 0.01, rough
    finally:
        integ.destroy()
        cube.destroy()


def test_full_brdf_keeps_a_white_furnace_at_low_roughness_and_loses_energy_when_rough(ctx):
    """Seen head-on, a white metal under a constant sky reflects all of it when smooth and
    loses some to Smith shadowing when rough (single scattering: no energy comes back)."""
    from vkenv.gpu.reference import BrdfIntegrator

    cube = CubeMap(ctx, host_environment(constant_faces(16, 1.0)))
    integ = BrdfIntegrator(ctx, cube)
    try:
        n = np.tile([0.0, 0.0, 1.0], (8, 1))
        smooth = integ.integrate(n, n, 0.1, 4096)
        rough = integ.integrate(n, n, 1.0, 4096)
        assert np.allclose(smooth, 1.0, atol=2e-3)
        assert 0.3 < rough.mean() < 0.9
    finally:
        integ.destroy()
        cube.destroy()


def test_normals_from_the_reflected_vector_are_the_spheres(ctx):
    """n is along R - d: on the accuracy sphere (radius 1 at the origin) it matches the
    ray-traced normal to within 0.25 degree away from the rim (measured 0.11: the mesh's
    interpolated normals on 128 segments against the analytic sphere)."""
    from vkenv.accuracy.measure import normals_and_views, view_rays

    sc = accuracy_scene(sphere("sky", 64), 48)
    with Renderer(sc, context=ctx, float_output=True) as r:
        directions, mask = direction_pass(r)
        n, v = normals_and_views(r.scene, directions)
    d = view_rays(sc)
    eye = np.asarray(sc.camera.eye)
    b = d @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc > 0.05  # away from the rim
    t = -b - np.sqrt(np.maximum(disc, 0))
    p = eye + t[..., None] * d
    sel = mask & hit
    cos = np.sum(n[sel] * p[sel], axis=-1)
    assert sel.sum() > 500 and np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.25
    assert np.allclose(v, -d)


def test_prefiltered_map_makes_only_the_levels_its_materials_read(ctx):
    """A rough sphere reads two neighbouring levels of the mapping: only those are made
    (the image's face halved to the first of them), the planned bytes are the allocation,
    and the picture is byte-identical to the one from the full map. A material set later
    that reads a level never made remakes the map with every level."""
    from vkenv.ggx import prefilter_layout

    sc = scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2]},
            "environment": {"source": "sky", "size": 64, "prefilter_samples": 32},
            "render": {"width": 40, "height": 40},
            "objects": [
                {"shape": "sphere", "material": {"model": "prefiltered", "roughness": 0.6}}
            ],
        }
    )
    with Renderer(sc, context=ctx) as few, Renderer(sc, context=ctx, everything=True) as full:
        layout = few.prefiltered.layout
        assert layout == few.plan.prefilter
        # a 64² cube: 7 mip levels, 6 prefiltered ones, roughness 0.6 between levels 3 and 4
        assert layout.levels == 6
        assert (layout.first, layout.last) == prefilter_layout([], chain=7).reads(0.6) == (3, 4)
        assert few.prefiltered.size == 64 >> 3 and few.prefiltered.levels == 2
        item = next(i for i in few.plan.items if i.name.startswith("GGX-prefiltered"))
        assert item.bytes == few.prefiltered.image.content_bytes
        assert "levels 3..4 of 6" in item.why
        assert full.prefiltered.layout.stored == 6
        assert np.array_equal(few.render(), full.render())
        few.set_materials(Material(model="prefiltered", roughness=0.1))
        assert few.prefiltered.layout == layout.full()
        full.set_materials(Material(model="prefiltered", roughness=0.1))
        assert np.array_equal(few.render(), full.render())


@pytest.mark.slow
def test_a_frame_that_sums_many_lights_is_drawn_in_bands(ctx):
    """A prefiltered pixel also sums the split-off lights: the frame's work counts them,
    so a frame of the suns sky (652 lights at 256²) is drawn in bands of rows, each a
    submission, and a signal is answered between bands (before: one submission, however
    many lights)."""
    from dataclasses import replace

    from vkenv import Renderer, default_scene
    from vkenv.budget import SUBMIT_WORK

    sc = default_scene()
    env = replace(sc.environment, source="suns", prefilter="sun")
    rough = [replace(o.material, model="prefiltered", roughness=0.3) for o in sc.objects]
    objs = tuple(replace(o, material=m) for o, m in zip(sc.objects, rough, strict=True))
    with Renderer(replace(sc, environment=env, objects=objs), context=ctx) as r:
        lights = len(r.prefiltered.sun_rows)
        bands = [p for p in r.info.passes if p.startswith("render pass")]
    assert lights == 652
    per_band = SUBMIT_WORK // (sc.render.width * (1 + lights))
    assert len(bands) == -(-sc.render.height // per_band), (len(bands), per_band)


@pytest.mark.parametrize("source", ["sky-hdr", "suns", "studio"])
def test_a_mirror_with_the_suns_split_off_reads_the_environment_itself(ctx, source):
    """At roughness 0 the split-off suns come back as the bilinear field at R, so the
    picture is the environment's level 0, as the unsplit prefiltered map's level 0 gives
    it. At alpha 0 exactly the near quadrature divided 0 by 0: every sun's reflection was
    NaN (81 pixels of a sky-hdr sphere, 357 of the suns', drawn black)."""
    from dataclasses import replace

    from vkenv import Renderer

    sc = sphere(source, 128)
    sc = replace(sc, render=replace(sc.render, width=96, height=96, samples=1))
    pics = {}
    for split in ("sun", "fis"):
        mat = replace(sc.objects[0].material, model="prefiltered", roughness=0.0)
        s = replace(
            sc,
            environment=replace(sc.environment, prefilter=split),
            objects=(replace(sc.objects[0], material=mat),),
        )
        with Renderer(s, context=ctx, float_output=True) as r:
            pics[split] = r.render()[..., :3].astype(np.float64)
    assert not np.isnan(pics["sun"]).any()
    err = np.abs(pics["sun"] - pics["fis"]).sum() / pics["fis"].sum()
    # measured below 1e-3: the smooth part plus the field at R, in half floats
    assert err < 0.01, err
