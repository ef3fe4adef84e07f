"""Traced paths that draw directions by the environment's light (render.light_sampling =
mis, vkenv/envlight.py, shaders/glsl/env_sampling.glsl): the table's draws on the host,
and the traced picture against an independent quadrature of the full GGX BRDF under a
sky with two small suns, turned and dimmed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import interior

from vkenv import envlight
from vkenv.cubemap import sample_cube_bilinear
from vkenv.ggx import face_texel_directions, texel_solid_angles
from vkenv.materials import Material
from vkenv.renderer import Renderer
from vkenv.scene import Camera, Environment, RenderSettings, Scene, SceneObject


def _lum(seed: int = 0, size: int = 16) -> np.ndarray:
    """A cube's luminance with a black face, runs of black texels and a bright spot."""
    rng = np.random.default_rng(seed)
    lum = rng.random((6, size, size)) ** 4
    lum[2] = 0.0
    lum[4, 3 : size - 3] = 0.0
    lum[5, size // 2, size - 5] = 5000.0
    return lum


def test_the_table_shares_light_by_blurred_luminance_times_solid_angle():
    lum = _lum()
    words = envlight.build_table(lum)
    shares = envlight.texel_shares(words)
    # the tent each texel's bilinear footprint is, summed on its own face (edges repeated)
    p = np.pad(lum, ((0, 0), (1, 1), (1, 1)), mode="edge")
    k = np.array([1.0, 6.0, 1.0]) / 8.0
    blurred = sum(k[i] * k[j] * p[:, i : i + 16, j : j + 16] for i in range(3) for j in range(3))
    want = (blurred * texel_solid_angles(16)).reshape(-1)
    want /= want.sum()
    assert np.allclose(shares, want, rtol=1e-4, atol=1e-7)
    assert words[0] == 16 and words[1] == 6 * 16 * 16
    assert shares.min() >= 0.0 and abs(shares.sum() - 1.0) < 1e-6
    # a texel beside the spot is drawn by the spot's share of its footprint
    beside = np.ravel_multi_index((5, 8, 12), lum.shape)
    spot = np.ravel_multi_index((5, 8, 11), lum.shape)
    assert shares[beside] > 0.1 * shares[spot]


def test_the_guide_walk_draws_the_first_texel_past_u():
    words = envlight.build_table(_lum(1))
    n = int(words[1])
    cdf = words[4 : 4 + n].view(np.float32)
    rng = np.random.default_rng(2)
    # uniform draws, every cumulative value itself and its neighbours, the ends
    u = np.concatenate(
        [
            rng.random(20000).astype(np.float32),
            cdf,
            np.nextafter(cdf, np.float32(0)),
            np.nextafter(cdf, np.float32(2)),
            np.float32([0.0, 1.0, 0.99999994, 1e-30]),
        ]
    )
    u = np.clip(u, 0, 1).astype(np.float32)
    got = envlight.draw(words, u)
    clipped = np.minimum(u, np.float32(0.99999994))
    want = np.minimum(np.searchsorted(cdf, clipped, side="right"), n - 1)
    assert np.array_equal(got, want)
    shares = envlight.texel_shares(words)
    assert shares[got].min() > 0.0  # a texel of no light is never drawn


def test_draws_follow_the_shares():
    words = envlight.build_table(_lum(3, 8))
    shares = envlight.texel_shares(words)
    draws = 400_000
    u = np.random.default_rng(4).random(draws).astype(np.float32)
    counts = np.bincount(envlight.draw(words, u), minlength=len(shares))
    expect = shares * draws
    big = expect > 50
    z = (counts[big] - expect[big]) / np.sqrt(expect[big])
    assert np.abs(z).max() < 5.5, np.abs(z).max()
    assert counts[~big].sum() < 3 * expect[~big].sum() + 50


def test_a_black_environment_has_nothing_to_draw():
    words = envlight.build_table(np.zeros((6, 4, 4)))
    assert list(words) == [4, 0, 0, 0]


def test_the_table_level_is_at_most_the_table_face():
    assert envlight.table_level(256) == 0 and envlight.table_level(64) == 0
    assert envlight.table_level(1024) == 2 and envlight.table_level(300) == 1
    assert envlight.table_bytes(256) == 16 + 8 * 6 * 256 * 256


def two_suns(tmp_path, size: int = 64) -> str:
    """Faces of a dim gradient sky with two small suns of different brightness and
    colour: the HDR a user brings, several bright areas."""
    from vkenv.cubemap import face_st_to_direction
    from vkenv.images import write_float

    st = (np.arange(size) + 0.5) / size
    s, t = np.meshgrid(st, st, indexing="xy")
    suns = ((np.array([0.5, 0.75, 0.43]), (2000.0, 1800.0, 1500.0)),
            (np.array([-0.6, 0.3, 0.74]), (300.0, 400.0, 900.0)))  # fmt: skip
    for f, name in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
        d = face_st_to_direction(f, s, t)
        face = np.empty((size, size, 3), np.float32)
        face[...] = (0.25 + 0.2 * d[..., 1:2]) * np.array([0.6, 0.8, 1.0])
        for axis, colour in suns:
            near = d @ (axis / np.linalg.norm(axis)) > np.cos(np.radians(1.6))
            face[near] = colour
        write_float(tmp_path / f"{name}.exr", face)
    return str(tmp_path / "{face}.exr")


def sun_scene(source: str, roughness: float, how: str, paths: int) -> Scene:
    return Scene(
        camera=Camera(eye=(0.0, 0.3, 3.2), target=(0.0, 0.0, 0.0), fov_y=45.0),
        environment=Environment(source=source, rotation=(40.0, -25.0, 10.0), intensity=0.5),
        objects=(
            SceneObject(
                shape="sphere", material=Material(model="prefiltered", roughness=roughness)
            ),
            # a speck far behind the eye: the sphere can see another object, so it traces
            SceneObject(shape="sphere", position=(0.0, 0.0, 40.0), scale=(0.01, 0.01, 0.01)),
        ),
        render=RenderSettings(width=40, height=40, samples=1, reflections="traced", bounces=1,
                              trace_samples=paths, light_sampling=how),
    )  # fmt: skip


def full_brdf(prepared, normals, views, roughness, grid: int = 128) -> np.ndarray:
    """The reflected radiance sum L(l) D(h) G1(v) G1(l) / (4 n.v) omega over a fine grid of
    the environment's bilinear field (Fresnel 1: the conductor traced lobes are), in the
    world: written from the formula, not from the shaders."""
    from vkenv.transforms import environment_matrix

    env = prepared.scene.environment
    faces = prepared.environment.linear_faces()[..., :3].astype(np.float64)
    l_env = face_texel_directions(grid).reshape(-1, 3)
    omega = texel_solid_angles(grid).reshape(-1)
    radiance = sample_cube_bilinear(faces, l_env) * env.intensity
    world = l_env @ environment_matrix(env)  # (the matrix is orthogonal)
    a = roughness**2

    def g1(c):
        c = np.clip(c, 1e-12, 1.0)
        return 2.0 / (1.0 + np.sqrt(1.0 + a * a * (1.0 - c * c) / (c * c)))

    out = np.empty((len(normals), 3))
    for i, (n, v) in enumerate(zip(normals, views, strict=True)):
        nl, nv = world @ n, float(v @ n)
        h = world + v
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        nh = h @ n
        d = a * a / (np.pi * (nh * nh * (a * a - 1.0) + 1.0) ** 2)
        f = np.where(nl > 0, d * g1(nv) * g1(nl) / (4.0 * nv), 0.0)
        out[i] = (radiance * (f * omega)[:, None]).sum(axis=0)
    return out


@pytest.mark.parametrize(
    "roughness",
    [pytest.param(0.15, marks=pytest.mark.slow), 0.3, pytest.param(0.6, marks=pytest.mark.slow)],
)
def test_light_sampling_under_two_suns_matches_the_full_brdf(ctx, tmp_path, roughness):
    """A rough sphere under a turned, dimmed sky with two small suns, 256 paths a pixel,
    against the quadrature, on 400 interior pixels: with the light's draws the sum of the
    pixels below the 95th percentile (the sun's highlight left out: a few pixels whose
    noise would lead) is within 2% (measured +0.7, +1.7, +1.1% at roughness 0.15, 0.3,
    0.6), the median pixel within 1% (+0.3 to +0.5%: each path starts from its own point
    of the pixel, the reference from its centre, and on a convex sphere away from the
    highlight a pixel's mean is a little above its centre's; before the paths had their
    own points +0.02 to +0.07%), and no pixel is over 5x its own value or under 1/5 (the
    worst 0.70x and 2.4x); the lobe's draws alone are at least 4x as noisy there
    (measured 11-19x: they find the suns by chance, their median pixel 0.61-0.92 of the
    truth). A wrong density, rotation or weight moves the sums."""
    from vkenv.accuracy.measure import view_rays

    source = two_suns(tmp_path)
    picked = None
    rms = {}
    for how in ("mis", "lobe"):
        sc = sun_scene(source, roughness, how, 256)
        with Renderer(sc, context=ctx, float_output=True) as r:
            img = r.render()[..., :3].astype(np.float64)
            if picked is None:
                a = r.aovs(("normal", "object"))
                rng = np.random.default_rng(5)
                ys, xs = np.nonzero(interior(a["object"] == 0))
                keep = rng.choice(len(ys), size=min(400, len(ys)), replace=False)
                picked = (ys[keep], xs[keep])
                normals = a["normal"][picked].astype(np.float64)
                normals /= np.linalg.norm(normals, axis=1, keepdims=True)
                views = -view_rays(sc)[picked].astype(np.float64)
                ref = full_brdf(r.prepared, normals, views, roughness)
        got = img[picked]
        body = ref.mean(axis=1) < np.percentile(ref.mean(axis=1), 95)
        rms[how] = float(np.sqrt(((got - ref)[body] ** 2).mean()) / ref[body].mean())
        if how == "mis":
            ratio = got.mean(axis=1) / ref.mean(axis=1)
            bias = got[body].sum() / ref[body].sum() - 1.0
            assert abs(bias) < 0.02, (roughness, bias)
            assert abs(np.median(ratio) - 1.0) < 0.01, (roughness, np.median(ratio))
            assert ratio.min() > 0.2 and ratio.max() < 5.0, (roughness, ratio.min(), ratio.max())
    assert rms["mis"] < 0.25 * rms["lobe"], rms


def test_the_plan_counts_the_table_only_where_a_rough_lobe_is_traced(tmp_path):
    from vkenv.prepare import prepare

    sc = sun_scene("sky", 0.3, "mis", 4)
    plan = prepare(sc).plan
    item = next(i for i in plan.items if i.name.startswith("environment light table"))
    assert item.present and item.bytes == envlight.table_bytes(plan.light_table)
    assert plan.light_table == min(plan.cube_size, envlight.TABLE_FACE)
    assert plan.cube_levels > envlight.table_level(plan.cube_size)
    for other in (replace(sc, render=replace(sc.render, light_sampling="lobe")),
                  replace(sc, objects=tuple(replace(o, material=Material(model="mirror"))
                                            for o in sc.objects))):  # fmt: skip
        plan = prepare(other).plan
        assert plan.light_table == 0
        assert not any(i.present and i.name.startswith("environment light") for i in plan.items)


def test_light_samples_are_shadowed_by_the_objects_between(ctx):
    """Two rough spheres almost touching under the smooth sky, two bounces: where each
    sees the other, light samples must be blocked by it; the lobe's draws alone converge
    there (no small source), and both strategies' means over each sphere agree within
    0.9% (measured -0.26% and +0.43%; with the shadow rays left out +1.5%, the sky behind
    the other sphere added)."""
    objects = (
        SceneObject(shape="sphere", position=(-0.52, 0.0, 0.0), scale=(0.5, 0.5, 0.5),
                    material=Material(model="prefiltered", roughness=0.8)),
        SceneObject(shape="sphere", position=(0.52, 0.0, 0.0), scale=(0.5, 0.5, 0.5),
                    material=Material(model="prefiltered", roughness=0.6, kr="gold")),
    )  # fmt: skip
    base = Scene(
        camera=Camera(eye=(0.0, 0.6, 2.6), target=(0.0, 0.0, 0.0), fov_y=45.0),
        environment=Environment(source="sky", size=64),
        objects=objects,
        render=RenderSettings(width=48, height=32, samples=1, reflections="traced", bounces=2,
                              trace_samples=512),
    )  # fmt: skip
    means = {}
    for how in ("mis", "lobe"):
        sc = replace(base, render=replace(base.render, light_sampling=how))
        with Renderer(sc, context=ctx, float_output=True) as r:
            img = r.render()[..., :3].astype(np.float64)
            shown = r.aovs(("object",))["object"]
        means[how] = [img[interior(shown == i)].mean() for i in (0, 1)]
    for a, b in zip(means["mis"], means["lobe"], strict=True):
        assert abs(a / b - 1.0) < 0.009, means


# -- the points of a pixel traced paths start from (vkenv/samples.py, samples.glsl) --------

KEYS = ((0, 0), (17, 3), (639, 479), (123456, 7))


@pytest.mark.parametrize("dim", (0, 1, 2, 5))
@pytest.mark.parametrize("key", KEYS)
def test_every_power_of_two_prefix_of_a_pixels_points_is_stratified(key, dim):
    """The first 2^k points of a pixel's pattern (0: where paths start; 1, 2, ...: the
    bounces' lobe and light draws) put one point in each of the 2^k cells of every shape
    2^a x 2^(k-a): a repeated index, a point shared by two paths or one axis a function
    of the other (the same dimension twice) breaks it."""
    from vkenv.samples import sobol_pairs

    for k in (2, 4, 6, 8, 10):
        p = sobol_pairs(key, np.arange(2**k), dim)
        assert len(np.unique(p, axis=0)) == 2**k
        for a in range(k + 1):
            cells = np.floor(p[:, 0] * 2**a).astype(int) * 2 ** (k - a) + np.floor(
                p[:, 1] * 2 ** (k - a)
            ).astype(int)
            assert np.array_equal(np.sort(cells), np.arange(2**k)), (key, k, a)


def test_the_patterns_of_one_pixel_are_independent_of_each_other():
    """The start point and each bounce's draws use patterns with their own shuffle and
    scramble: over a pixel's 1024 paths no axis of one pattern is correlated with an
    axis of another, and no two patterns pair the same paths (had two patterns shared a
    seed, or a pattern been the start point's, they would be equal)."""
    from vkenv.samples import sobol_pairs

    for key in KEYS:
        pats = [sobol_pairs(key, np.arange(1024), d) for d in range(6)]
        for a in range(6):
            for b in range(a + 1, 6):
                for i in (0, 1):
                    for j in (0, 1):
                        r = np.corrcoef(pats[a][:, i], pats[b][:, j])[0, 1]
                        # independent draws: |r| about 0.03; measured at most 0.18
                        # over 864 pairs of axes (36 pixels); a shared seed gives 1
                        assert abs(r) < 0.25, (key, a, b, i, j, r)
                # the pair of patterns as one 2D point set is not a stratified net
                # (independent draws fill cells unevenly; a copy fills them all once)
                cells = np.floor(pats[a][:, 0] * 32).astype(int) * 32 + np.floor(
                    pats[b][:, 0] * 32
                ).astype(int)
                assert len(np.unique(cells)) < 1000, (key, a, b)


def test_neighbouring_pixels_draw_independent_points():
    """Each pixel's points are scrambled by its own seed: neighbours' first points are
    uncorrelated (a shared seed would make every pixel's first point the same)."""
    from vkenv.samples import pixel_points

    first = np.array([pixel_points((x, y), np.array([0]))[0] for x in range(32) for y in range(32)])
    assert len(np.unique(first, axis=0)) == len(first)
    for axis in (0, 1):
        assert abs(first[:, axis].mean() - 0.5) < 0.05
    assert abs(np.corrcoef(first[:, 0], first[:, 1])[0, 1]) < 0.1


def test_the_shaders_points_are_the_hosts(ctx):
    """samples.glsl through a compute shader, bit for bit against vkenv/samples.py."""
    import itertools
    import struct

    from vkenv.gpu.compute import ComputeProgram
    from vkenv.gpu.resources import Buffer
    from vkenv.samples import sobol_pairs

    n = 1024
    program = ComputeProgram(ctx, "sample_points.comp", ((0, "storage-buffer", ("comp",)),), 16)
    out = Buffer(ctx, "sample-points", 8 * n, ("storage",), host=True)
    try:
        for key, dim in itertools.product(KEYS, (0, 1, 4)):
            dset = program.descriptor_set("sample-points", owned=False)
            try:
                dset.write_uniform(0, out, out.size, "storage-buffer")
                push = struct.pack("<4I", *key, n, dim)
                program.run("sample points", dset, push, (n // 64, 1, 1), 64)
                got = out.read(np.uint32, 2 * n).reshape(n, 2)
            finally:
                dset.destroy()
            want = np.round(sobol_pairs(key, np.arange(n), dim) * 16777216.0).astype(np.uint32)
            assert np.array_equal(got, want), (key, dim)
    finally:
        out.destroy()
        program.destroy()


def rough_face(source: str, size: int, roughness: float, **render) -> Scene:
    """A rough flat face (a cube's, seen face on) beside a mirror sphere it reflects, one
    traced bounce, 48x36 at one raster sample."""
    return Scene(
        camera=Camera(eye=(0.3, 0.4, 3.0), target=(0.0, 0.0, 0.0), fov_y=45.0),
        environment=Environment(source=source, size=size),
        objects=(
            SceneObject(shape="cube", scale=(1.0, 1.0, 0.2), position=(0.0, 0.0, -0.5),
                        material=Material(model="prefiltered", roughness=roughness)),
            SceneObject(shape="sphere", scale=(0.3, 0.3, 0.3), position=(0.5, 0.0, 0.3),
                        material=Material(model="mirror")),
        ),
        render=RenderSettings(width=48, height=36, samples=1, reflections="traced",
                              bounces=1, **render),
    )  # fmt: skip


def test_passes_of_paths_start_where_one_pass_of_them_would(ctx):
    """4 passes of 16 paths against one pass of 64 on a rough flat face (a cube's, seen
    beside a sphere it reflects): each path starts from its own point of the pixel
    whatever pass draws it (a pass's jitter moves the picture; its paths take it back),
    with the same random numbers, and on a plane a point moved along the screen
    derivatives is exact, so away from the edges the pixels are the same to float
    rounding (had the jitter not been taken back, or been added twice, they move). On a
    curved mesh a jittered pass's fragment may lie on another triangle, whose plane the
    point is moved along: there the same paths differ (the knot's median pixel 6%)."""
    sc = rough_face("checker", 128, 0.3)
    pictures = []
    for paths, passes in ((64, 1), (16, 4)):
        s = replace(sc, render=replace(sc.render, trace_samples=paths, accumulate=passes))
        with Renderer(s, context=ctx, float_output=True) as r:
            pictures.append(r.render()[..., :3].astype(np.float64))
            shown = r.aovs(("object",))["object"]
    face = interior(interior(shown == 0))
    a, b = (p[face] for p in pictures)
    rel = np.abs(a - b).max(axis=1) / np.maximum(a.max(axis=1), 1e-6)
    # measured: the median pixel 1e-4 (float rounding through the lobe's draws); without
    # the jitter taken back 0.020, with it added twice 0.037
    assert np.median(rel) < 1e-3, np.median(rel)


@pytest.mark.slow
def test_a_rough_lobes_error_falls_faster_than_independent_draws_would(ctx):
    """A rough face (roughness 0.4, one bounce, the lobe's draws alone) under the smooth
    `sky`: its lobe draws are a stratified sequence over the pixel's paths, so from 4 to
    64 paths its error against 4096 paths falls by more than the sqrt(16) = 4 of
    independent draws (measured 5.0; with the lobe drawn by a hash, as before, 3.7: the
    start points alone stratified): lobe draws by a hash break it. (Which pattern the
    lobe takes is not seen here: the start point's own, as a mutant, still passes; the
    patterns' independence is held by the host tests above.)"""
    from vkenv.accuracy.scene import relative_error

    sc = rough_face("sky", 64, 0.4, light_sampling="lobe")

    def picture(paths: int, passes: int) -> tuple[np.ndarray, np.ndarray]:
        s = replace(sc, render=replace(sc.render, trace_samples=paths, accumulate=passes))
        with Renderer(s, context=ctx, float_output=True) as r:
            return np.asarray(r.render())[..., :3], r.aovs(("object",))["object"]

    ref, shown = picture(256, 16)
    face = np.rint(shown) == 0
    e4, e64 = (relative_error(picture(n, 1)[0], ref, face) for n in (4, 64))
    assert e4 / e64 > 4.4, (e4, e64)
