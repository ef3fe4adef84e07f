"""The GGX reflection lobe and its float64 CPU integrator (the CPU ground truth).

The lobe of roughness rho (alpha = rho^2) around a direction R, under the split-sum
assumption n = v = R of Karis 2013, weighs incoming light by D(h) (R.l):

    L_ref(R) = integral of L(l) D(h) (R.l) dl / integral of D(h) (R.l) dl,
    over the hemisphere R.l > 0, with h = (R + l) / |R + l|,

and D the Trowbridge-Reitz (GGX) distribution D(h) = alpha^2 / (pi ((R.h)^2 (alpha^2 - 1) + 1)^2).
Here the integral is a quadrature over the texels of a fine cube grid, each weighted by its
exact solid angle, with L read by the same seamless bilinear lookup as the GPU.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from .cubemap import face_texel_directions, sample_cube_bilinear

# The GGX-prefiltered map (vkenv/gpu/prefilter.py): level k of L holds roughness
# (k / (L - 1))^PREFILTER_EXPONENT, its face the cube's halved k times, and reflect.frag
# reads level (L - 1) roughness^(1 / PREFILTER_EXPONENT). L is one level per mip of the
# cube's chain down to 2 x 2 faces (8 for a 256² cube, 6 for 64²): chosen, with the
# exponent, from the measured worst case over the roughness sweep (tools/prefilter_layout.py;
# docs/accuracy.md "Levels where the error is"). PREFILTER_LEVELS set to a number forces
# that many (the measuring tool does).
PREFILTER_LEVELS: int | None = None
PREFILTER_EXPONENT = 1.5
DEFAULT_LEVELS = 8  # a 256² cube's


def prefilter_levels(chain: int) -> int:
    """Levels of the mapping for a cube whose mip chain has ``chain`` levels."""
    if PREFILTER_LEVELS is not None:
        return max(1, min(PREFILTER_LEVELS, chain))
    return max(1, chain - 1)


def level_roughness(level: int, levels: int, exponent: float | None = None) -> float:
    """The roughness level ``level`` of ``levels`` holds: (level / (levels - 1))^exponent.

    A linear mapping put roughness 0.1 halfway between the mirror level and a 0.2 lobe, and
    blending two lobes does not make the lobe between them: 6.1% error at roughness 0.1 on
    the smooth sky against 1.0% with the exponent 1.5 (docs/accuracy.md)."""
    p = PREFILTER_EXPONENT if exponent is None else exponent
    return (level / (levels - 1)) ** p if levels > 1 else 0.0


@dataclass(frozen=True)
class PrefilterLayout:
    """Which levels of the prefiltered map exist. The mapping has ``levels`` levels (level k
    holds `level_roughness`); only ``first`` .. ``last`` are stored, in an image whose face
    is the cube's halved ``first`` times: levels no material reads are never made."""

    levels: int = DEFAULT_LEVELS
    exponent: float = PREFILTER_EXPONENT
    first: int = 0
    last: int = DEFAULT_LEVELS - 1

    def __post_init__(self) -> None:
        if not 0 <= self.first <= self.last < self.levels:
            raise ValueError(f"prefilter layout: levels {self.first}..{self.last} of {self.levels}")

    @property
    def stored(self) -> int:
        return self.last - self.first + 1

    def roughness(self, level: int) -> float:
        """The roughness of level ``level`` of the whole mapping."""
        return level_roughness(level, self.levels, self.exponent)

    def lod(self, roughness: float) -> float:
        """The level of the whole mapping a material of ``roughness`` reads."""
        return (max(roughness, 0.0) ** (1.0 / self.exponent)) * (self.levels - 1)

    def reads(self, roughness: float) -> tuple[int, int]:
        """The two levels trilinear filtering blends at ``roughness``."""
        lod = min(self.lod(roughness), self.levels - 1)
        return math.floor(lod), math.ceil(lod)

    def holds(self, other: PrefilterLayout) -> bool:
        """Whether this map has every level ``other`` needs (the same mapping)."""
        same = (self.levels, self.exponent) == (other.levels, other.exponent)
        return same and self.first <= other.first and other.last <= self.last

    def full(self) -> PrefilterLayout:
        """Every level of the same mapping."""
        return replace(self, first=0, last=self.levels - 1)

    def uniforms(self) -> tuple[float, float, float, float]:
        """reflect.frag's frame.prefilter: lod = roughness^y * x - z."""
        return (float(self.levels - 1), 1.0 / self.exponent, float(self.first), 0.0)


def prefilter_layout(
    roughness: Iterable[float], *, chain: int, keep_level0: bool = False
) -> PrefilterLayout:
    """The levels materials of these roughness values read (all of them for none given),
    for a cube whose mip chain has ``chain`` levels. ``keep_level0`` keeps the base level
    (the per-pixel sources read the smooth remainder there)."""
    levels = prefilter_levels(chain)
    full = PrefilterLayout(levels, PREFILTER_EXPONENT, 0, levels - 1)
    values = list(roughness)
    if not values:
        return full
    reads = [full.reads(r) for r in values]
    first = 0 if keep_level0 else min(a for a, _ in reads)
    return replace(full, first=first, last=max(b for _, b in reads))


def ggx_d(cos_h: np.ndarray, alpha: float) -> np.ndarray:
    a2 = alpha * alpha
    d = cos_h * cos_h * (a2 - 1.0) + 1.0
    return a2 / (np.pi * d * d)


def texel_solid_angles(size: int) -> np.ndarray:
    """Exact solid angle of every texel of a cube of ``size``: (6, size, size) float64,
    summing to 4 pi."""
    edges = np.linspace(-1.0, 1.0, size + 1)

    def f(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.arctan2(u * v, np.sqrt(u * u + v * v + 1.0))

    v, u = np.meshgrid(edges, edges, indexing="ij")
    corner = f(u, v)
    face = corner[1:, 1:] - corner[:-1, 1:] - corner[1:, :-1] + corner[:-1, :-1]
    return np.broadcast_to(face, (6, size, size)).copy()


def _quadrature(faces: np.ndarray, grid: int | None) -> tuple[np.ndarray, ...]:
    """The quadrature grid of the CPU integrals: texel-centre directions (M, 3) of a cube of
    ``grid`` (default twice the faces'), their exact solid angles (M,), and the
    environment's bilinear radiance there (M, C)."""
    grid = grid or 2 * faces.shape[1]
    l_dirs = face_texel_directions(grid).reshape(-1, 3)
    omega = texel_solid_angles(grid).reshape(-1)
    return l_dirs, omega, sample_cube_bilinear(faces, l_dirs)


def lobe_cpu(
    faces: np.ndarray,
    directions: np.ndarray,
    roughness: float,
    grid: int | None = None,
    chunk: int = 64,
) -> np.ndarray:
    """The GGX lobe integral around each direction, by quadrature, in float64.

    Parameters
    ----------
    faces : (6, N, N, C) linear radiance of the environment's level 0.
    directions : (P, 3) lobe axes (need not be unit length).
    roughness : GGX roughness; 0 is the mirror lookup.
    grid : face size of the quadrature grid (default 2 N); it must resolve the lobe,
        whose width is about alpha radians: grid >> 2 / alpha.

    Returns
    -------
    (P, C) float64.
    """
    faces = np.asarray(faces, np.float64)
    d = np.asarray(directions, np.float64).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    if roughness == 0:
        return sample_cube_bilinear(faces, d)
    alpha = roughness * roughness
    l_dirs, omega, radiance = _quadrature(faces, grid)
    out = np.empty((len(d), faces.shape[3]))
    for start in range(0, len(d), chunk):
        c = d[start : start + chunk] @ l_dirs.T  # R.l
        cos_h = np.sqrt(np.clip((1.0 + c) * 0.5, 0.0, 1.0))  # R.h for h = (R + l) / |R + l|
        w = np.where(c > 0, ggx_d(cos_h, alpha) * c, 0.0) * omega
        out[start : start + chunk] = (w @ radiance) / w.sum(axis=1, keepdims=True)
    return out


def lobe_normaliser(alpha: float, steps: int = 20000) -> float:
    """W(alpha) = integral of D(h) (R.l) dl over R.l > 0, in steradians.

    Over the angle theta_l between R and l (h halfway, so cos theta_h = cos(theta_l / 2)):
    W = 2 pi * integral of D(cos(theta_l / 2)) cos(theta_l) sin(theta_l) dtheta_l, taken on
    a grid fine near 0, where the lobe of a small alpha lives.
    """
    t = (np.linspace(0.0, 1.0, steps + 1) ** 3) * (np.pi / 2)  # dense near theta = 0
    f = ggx_d(np.cos(t / 2), alpha) * np.cos(t) * np.sin(t)
    return float(2 * np.pi * np.sum((f[1:] + f[:-1]) / 2 * np.diff(t)))


# The bright sources split off as per-pixel lights are the compact ones: a region of
# bright texels (connected on its face) of at most SOURCE_SR steradians (a disc of about
# 5 degrees' radius), brightest first, at most SPLIT_SOURCES of them and SPLIT_TEXELS
# texels together. Larger bright areas (a studio's softboxes) stay in the prefiltered map,
# which filters wide sources well; a pixel then sums a light a cluster, or the texels of
# the few clusters near its lobe (a studio HDRI split every texel over the threshold,
# 65,536 lights summed by every pixel: a 320x180 frame ran for 17 minutes).
SOURCE_SR = 0.025
SPLIT_SOURCES = 64  # vkenv.lights.MAX_CLUSTERS: more and no cluster is made
SPLIT_TEXELS = 16384  # vkenv.lights.MAX_LIGHTS: the light list's rows


@dataclass(frozen=True)
class SunSplit:
    """What `split_sun` split off: ``rows`` the lights, ``sources`` how many compact
    sources they are, ``left`` the bright texels of larger areas left in the smooth part
    (in ``areas`` regions)."""

    rows: np.ndarray
    sources: int
    left: int
    areas: int

    def describe(self) -> str:
        what = f"{len(self.rows)} bright texels in {self.sources} compact sources as lights"
        if self.left:
            what += (
                f"; {self.left} texels of {self.areas} larger bright areas left in the "
                "prefiltered map"
            )
        return what


def _regions(mask: np.ndarray) -> np.ndarray:
    """Labels of ``mask``'s 4-connected regions on each face of (6, N, N): -1 off the
    mask, else the flat index of a texel of the region (the smallest)."""
    n = mask.shape[1]
    big = mask.size
    labels = np.where(mask.reshape(-1), np.arange(big), big)
    grid = labels.reshape(mask.shape)
    while True:
        best = grid.copy()
        for axis in (1, 2):
            for shift in (1, -1):
                moved = np.roll(grid, shift, axis=axis)
                edge = [slice(None)] * 3
                edge[axis] = 0 if shift == 1 else n - 1
                moved[tuple(edge)] = big  # no wrap across a face's edge
                best = np.minimum(best, np.where(mask, moved, big))
        flat = best.reshape(-1)
        on = flat < big
        flat[on] = flat[flat[on]]  # pointer jumping: a label to its label's label
        if np.array_equal(best, grid):
            break
        grid = best
    return np.where(mask, grid, -1)


def split_sun(
    faces: np.ndarray,
    factor: float = 16.0,
    limit: int = SPLIT_TEXELS,
    source_sr: float = SOURCE_SR,
) -> tuple[np.ndarray, SunSplit]:
    """Separate the compact sources far brighter than the sky (a sun, a bulb) from the rest.

    Parameters
    ----------
    faces : (6, N, N, 4) float linear radiance.
    factor : a texel is bright when its luminance exceeds ``factor`` times the median.
    limit : at most this many texels split off (whole sources, the brightest first, at
        most `SPLIT_SOURCES` of them).
    source_sr : a region of bright texels of a larger solid angle stays in the smooth part.

    Returns
    -------
    smooth : the faces with every split texel replaced by the threshold's radiance in the
        texel's own colour ratio (so the smooth part holds no stiff values);
    split : `SunSplit`, its ``rows`` (K, 8) float32: unit direction xyz, 0, the excess
        radiance rgb (texel minus its smooth replacement), its solid angle.
    """
    from .cubemap import face_texel_directions

    faces = np.asarray(faces, np.float64)
    n = faces.shape[1]
    lum = faces[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    threshold = factor * max(float(np.median(lum)), 1e-12)
    bright = lum > threshold
    omega_all = texel_solid_angles(n)
    regions = _regions(bright)
    ids, inverse, counts = np.unique(regions[bright], return_inverse=True, return_counts=True)
    energy = np.bincount(inverse, (lum * omega_all)[bright], minlength=len(ids))
    area = np.bincount(inverse, omega_all[bright], minlength=len(ids))
    keep = np.zeros(len(ids), bool)
    total = 0
    for r in np.argsort(-energy):
        if keep.sum() == SPLIT_SOURCES:
            break
        if area[r] <= source_sr and total + counts[r] <= limit:
            keep[r] = True
            total += int(counts[r])
    split = np.zeros_like(bright)
    split[bright] = keep[inverse]
    smooth = faces.copy()
    scale = np.where(split, threshold / np.maximum(lum, 1e-30), 1.0)
    smooth[..., :3] = faces[..., :3] * scale[..., None]
    dirs = face_texel_directions(n)[split]
    excess = (faces[..., :3] - smooth[..., :3])[split]
    omega = omega_all[split]
    sun = np.concatenate([dirs, np.zeros((len(dirs), 1)), excess, omega[:, None]], axis=1)
    rest = ~keep
    info = SunSplit(
        sun.astype(np.float32), int(keep.sum()), int(counts[rest].sum()), int(rest.sum())
    )
    return smooth.astype(np.float32), info


def smith_g1(c: np.ndarray, alpha: float) -> np.ndarray:
    """Smith's GGX masking of a direction at cosine ``c`` to the normal (separable form)."""
    a2 = alpha * alpha
    return 2.0 * c / (c + np.sqrt(a2 + (1.0 - a2) * c * c))


def brdf_cpu(
    faces: np.ndarray,
    normals: np.ndarray,
    views: np.ndarray,
    roughness: float,
    grid: int | None = None,
    chunk: int = 64,
) -> np.ndarray:
    """The full GGX BRDF's reflected radiance (Smith shadowing, F = 1) by quadrature:
    the integral of L(l) D(h) G(v, l) / (4 n.v) over n.l > 0, in float64.

    Parameters
    ----------
    faces : (6, N, N, C) linear radiance of the environment's level 0.
    normals, views : (P, 3) unit normals and unit directions to the eye.
    roughness : GGX roughness, alpha = roughness^2 (> 0).
    grid : face size of the quadrature grid (default 2 N).

    Returns
    -------
    (P, C) float64.
    """
    faces = np.asarray(faces, np.float64)
    n = np.asarray(normals, np.float64).reshape(-1, 3)
    v = np.asarray(views, np.float64).reshape(-1, 3)
    alpha = roughness * roughness
    l_dirs, omega, radiance = _quadrature(faces, grid)
    out = np.empty((len(n), faces.shape[3]))
    for start in range(0, len(n), chunk):
        nn, vv = n[start : start + chunk], v[start : start + chunk]
        nl = nn @ l_dirs.T
        nv = np.maximum(np.sum(nn * vv, axis=1, keepdims=True), 1e-4)
        h = vv[:, None, :] + l_dirs[None, :, :]
        h /= np.linalg.norm(h, axis=-1, keepdims=True)
        nh = np.einsum("pk,plk->pl", nn, h)
        g = smith_g1(nv, alpha) * smith_g1(np.maximum(nl, 0.0), alpha)
        w = np.where(nl > 0, ggx_d(nh, alpha) * g / (4 * nv), 0.0) * omega
        out[start : start + chunk] = w @ radiance
    return out
