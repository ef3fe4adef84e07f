"""Environment data on the host: six faces or an equirect image, and what sanitising HDR
data changed. Plain numpy records, shared by the loaders (`vkenv.environment`), the
prepare stage and the GPU layer, which uploads them and never loads or sanitises."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .formats import HALF_MAX


@dataclass(frozen=True, eq=False)
class CubeFaces:
    """Six square faces in layer order: (6, N, N, 4) uint8 sRGB or (6, N, N, 4) float32."""

    faces: np.ndarray
    name: str

    @property
    def hdr(self) -> bool:
        return self.faces.dtype != np.uint8

    @property
    def size(self) -> int:
        return self.faces.shape[1]


@dataclass(frozen=True, eq=False)
class Equirect:
    """A latitude-longitude image: (H, W, 4) uint8 sRGB or float32 linear. ``mended``:
    the NaN or Inf and the negative values already set to 0 (`shrink_equirect` did it on
    the way; `sanitize` counts them in)."""

    image: np.ndarray
    name: str
    mended: tuple[int, int] = (0, 0)

    @property
    def hdr(self) -> bool:
        return self.image.dtype != np.uint8


@dataclass(frozen=True)
class Sanitized:
    """What `sanitize` changed in an HDR source, and its largest finite value."""

    nonfinite: int
    negative: int
    peak: float

    def notes(self, name: str) -> list[str]:
        out = []
        if self.nonfinite:
            out.append(f"environment {name}: {self.nonfinite} NaN or Inf texel values set to 0")
        if self.negative:
            out.append(f"environment {name}: {self.negative} negative texel values set to 0")
        if self.peak > HALF_MAX:
            out.append(
                f"environment {name}: peak {self.peak:.4g} exceeds the half-float "
                f"limit {HALF_MAX:g}; the cube map is stored as full float"
            )
        return out


def sanitize(env: CubeFaces | Equirect) -> tuple[CubeFaces | Equirect, Sanitized]:
    """Make HDR data safe to filter: NaN and Inf values become 0 (one such texel would
    turn its whole filter footprint, and every mip level above it, into NaN), negative
    radiance becomes 0. LDR data cannot hold either and passes through."""
    data = env.faces if isinstance(env, CubeFaces) else env.image
    if data.dtype == np.uint8:
        return env, Sanitized(0, 0, 1.0)
    was_bad, was_neg = env.mended if isinstance(env, Equirect) else (0, 0)
    rgb = data[..., :3]
    bad = ~np.isfinite(rgb)
    neg = (rgb < 0) & ~bad
    n_bad, n_neg = int(bad.sum()), int(neg.sum())
    if n_bad or n_neg:
        rgb = np.where(bad | neg, 0.0, rgb).astype(np.float32)
        data = np.concatenate([rgb, np.ones_like(rgb[..., :1])], axis=-1)
        env = CubeFaces(data, env.name) if isinstance(env, CubeFaces) else Equirect(data, env.name)
    peak = float(rgb.max()) if rgb.size else 0.0
    return env, Sanitized(n_bad + was_bad, n_neg + was_neg, peak)


# An HDR equirect wider than this many times the cube's face is box-filtered down (by a
# whole factor) before anything else: a 16384x8192 image for a 256² cube becomes
# 4096x2048. A face texel spans 2/N radians at the face's centre and 2/(3N) at its
# corners; an equirect W wide has texels of 2π/W: at W = 16 N that is 5 equirect texels
# a face texel at the centres and 1.7 at the corners, so nothing the cube could hold is
# lost, and the cube's bilinear taps read area means instead of missing what lies
# between them. The upload's memory falls with the square of the factor.
EQUIRECT_OVERSAMPLE = 16


def shrink_factor(width: int, size: int) -> int:
    """The whole factor an equirect ``width`` wide is box-filtered by for a ``size``² cube
    (1: kept as it is)."""
    return max(1, width // (EQUIRECT_OVERSAMPLE * size))


def shrink_equirect(rgb: np.ndarray, k: int) -> tuple[np.ndarray, int, int]:
    """(H, W, 3) float radiance box-filtered by ``k`` (H and W cut to multiples of it), a
    band of rows at a time; NaN, Inf and negative values become 0 first (as `sanitize`
    does), and their counts are returned with the image."""
    h, w = (rgb.shape[0] // k) * k, (rgb.shape[1] // k) * k
    out = np.empty((h // k, w // k, 3), np.float32)
    bad = neg = 0
    step = max(k, (1 << 22) // (w * 3) // k * k)  # ~16 MiB of float32 a band
    for y in range(0, h, step):
        band = np.array(rgb[y : y + step, :w, :3], np.float32)
        nonfinite = ~np.isfinite(band)
        negative = band < 0
        bad += int(nonfinite.sum())
        neg += int((negative & ~nonfinite).sum())
        band[nonfinite | negative] = 0.0
        rows = band.shape[0] // k
        out[y // k : y // k + rows] = band.reshape(rows, k, w // k, k, 3).mean(
            axis=(1, 3), dtype=np.float64
        )
    return out, bad, neg


@dataclass(frozen=True, eq=False)
class HostEnvironment:
    """An environment ready for upload: sanitised data and the decisions made about it.

    data : the faces, or the equirect image the GPU converts into faces of ``size``.
    format : the cube's format (`vkenv.formats.cube_format`).
    input_format : the format the equirect image is uploaded in (None for faces).
    size : the face size of the cube before any level is dropped.
    sanitized : what sanitising changed, and the peak value.
    """

    data: CubeFaces | Equirect
    format: str
    input_format: str | None
    size: int
    sanitized: Sanitized
    size_notes: tuple[str, ...] = ()  # how its size was chosen, when the user should know

    @property
    def name(self) -> str:
        return self.data.name

    @property
    def hdr(self) -> bool:
        return self.data.hdr

    @property
    def equirect(self) -> bool:
        return isinstance(self.data, Equirect)

    def notes(self) -> list[str]:
        return [*self.size_notes, *self.sanitized.notes(self.name)]

    def linear_faces(self) -> np.ndarray:
        """Level 0 as (6, N, N, 3) float64 linear radiance, in the data's own directions
        (the environment's turn and intensity are the lookup's): the faces, or the equirect
        image resampled into faces of ``size``; 8-bit data decoded from sRGB."""
        from .colour import srgb_to_linear

        data = self.data
        if not isinstance(data, CubeFaces):
            data = equirect_faces(data, self.size)
        faces = data.faces[..., :3]
        if faces.dtype == np.uint8:
            return srgb_to_linear(faces / 255.0)
        return faces.astype(np.float64)


def equirect_faces(data: Equirect, size: int) -> CubeFaces:
    """An equirect image as (6, size, size, 4) float32 linear cube faces, converted on the
    CPU (`vkenv.cubemap.equirect_to_cube`, float64): the OpenGL backend's conversion, and
    the one compare-gl gives both backends."""
    from .cubemap import equirect_to_cube

    img = data.image[..., :3]
    if data.hdr:
        linear = img.astype(np.float64)
    else:
        from .colour import srgb_to_linear

        linear = srgb_to_linear(img / 255.0)
    faces = equirect_to_cube(linear, size)
    faces = np.concatenate([faces, np.ones((*faces.shape[:3], 1))], -1)
    return CubeFaces(faces.astype(np.float32), data.name)


def host_environment(
    data: CubeFaces | Equirect,
    *,
    size: int = 256,
    lecture: bool = False,
    size_notes: tuple[str, ...] = (),
) -> HostEnvironment:
    """Sanitise ``data`` and choose its formats; ``size`` is the face size an equirect
    image is converted to (faces keep their own); ``size_notes``: what the user should
    know of how it was chosen (`vkenv.plan.environment_size`)."""
    from .formats import cube_format, equirect_format

    if isinstance(data, Equirect):
        from . import budget

        h, w = data.image.shape[:2]
        budget.check(
            "environment.size",
            budget.equirect_cube_bytes(w, h, size, data.hdr),
            f"a {w}x{h} equirect made into a {size}² cube",
        )
    data, clean = sanitize(data)
    equirect = isinstance(data, Equirect)
    return HostEnvironment(
        data,
        cube_format(hdr=data.hdr, lecture=lecture, peak=clean.peak, equirect=equirect),
        equirect_format(hdr=data.hdr, lecture=lecture) if equirect else None,
        size if equirect else data.size,
        clean,
        size_notes,
    )
