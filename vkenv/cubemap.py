"""Cube-map and equirectangular conventions (``docs/conventions.md``), written once for
every path.

Directions are world-space ``(..., 3)`` arrays; faces are in Vulkan layer order
+X, -X, +Y, -Y, +Z, -Z. The CPU lookups here are the reference the GPU is tested against.
"""

from __future__ import annotations

import numpy as np

FACE_NAMES = ("px", "nx", "py", "ny", "pz", "nz")

# Per face: (axis of ma, sign of ma, (axis, sign) of sc, (axis, sign) of tc), from the
# Vulkan specification's cube map face selection table.
_FACE_TABLE = (
    (0, +1, (2, -1), (1, -1)),
    (0, -1, (2, +1), (1, -1)),
    (1, +1, (0, +1), (2, +1)),
    (1, -1, (0, +1), (2, -1)),
    (2, +1, (0, +1), (1, -1)),
    (2, -1, (0, -1), (1, -1)),
)


def select_face(d: np.ndarray) -> np.ndarray:
    """Face index (0..5) for each direction; ties go to x, then y, then z.

    Parameters
    ----------
    d : (..., 3) float array, not necessarily unit length.

    Returns
    -------
    (...) int64 array of face indices.
    """
    d = np.asarray(d, dtype=np.float64)
    a = np.abs(d)
    ax = np.where(
        (a[..., 0] >= a[..., 1]) & (a[..., 0] >= a[..., 2]),
        0,
        np.where(a[..., 1] >= a[..., 2], 1, 2),
    )
    comp = np.take_along_axis(d, ax[..., None], axis=-1)[..., 0]
    # Signed zero counts as negative only when its sign bit is set, as in IEEE compare.
    negative = np.signbit(comp)
    return ax * 2 + negative.astype(np.int64)


def direction_to_face_st(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face index and (s, t) in [0, 1] of each direction.

    Parameters
    ----------
    d : (..., 3) float array.

    Returns
    -------
    face : (...) int64; s, t : (...) float64.
    """
    d = np.asarray(d, dtype=np.float64)
    face = select_face(d)
    s = np.empty(face.shape)
    t = np.empty(face.shape)
    for f, (ma_ax, _ma_sign, (sc_ax, sc_sign), (tc_ax, tc_sign)) in enumerate(_FACE_TABLE):
        m = face == f
        if not np.any(m):
            continue
        dm = d[m]
        ma = np.abs(dm[:, ma_ax])
        s[m] = (sc_sign * dm[:, sc_ax] / ma + 1.0) * 0.5
        t[m] = (tc_sign * dm[:, tc_ax] / ma + 1.0) * 0.5
    return face, s, t


def direction_to_texel(d: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face, row and column of the texel of a face of ``size`` that holds each direction;
    s = 1 or t = 1 exactly (a face's far edge) belongs to the last row or column."""
    face, s, t = direction_to_face_st(d)
    i = np.clip(np.floor(t * size), 0, size - 1).astype(np.int64)
    j = np.clip(np.floor(s * size), 0, size - 1).astype(np.int64)
    return face, i, j


def face_st_to_direction(face: np.ndarray | int, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Unit direction for face coordinates (inverse of `direction_to_face_st`).

    ``s`` and ``t`` may lie outside [0, 1]; the direction then points past the face's edge.
    """
    s = np.asarray(s, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    face = np.broadcast_to(np.asarray(face), np.broadcast_shapes(s.shape, t.shape))
    s, t = np.broadcast_arrays(s, t)
    d = np.zeros((*face.shape, 3))
    for f, (ma_ax, ma_sign, (sc_ax, sc_sign), (tc_ax, tc_sign)) in enumerate(_FACE_TABLE):
        m = face == f
        if not np.any(m):
            continue
        dm = np.zeros((int(m.sum()), 3))
        dm[:, ma_ax] = ma_sign
        dm[:, sc_ax] = sc_sign * (2.0 * s[m] - 1.0)
        dm[:, tc_ax] = tc_sign * (2.0 * t[m] - 1.0)
        d[m] = dm
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def face_texel_directions(size: int) -> np.ndarray:
    """Unit directions of every texel centre: a ``(6, size, size, 3)`` float64 array."""
    return np.stack([one_face_directions(f, size) for f in range(6)])


def one_face_directions(face: int, size: int) -> np.ndarray:
    """Unit directions of face ``face``'s texel centres: ``(size, size, 3)`` float64 (a
    face at a time: a big cube's six at once would not fit)."""
    c = (np.arange(size) + 0.5) / size
    t, s = np.meshgrid(c, c, indexing="ij")
    return face_st_to_direction(face, s, t)


def direction_to_equirect_uv(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Equirectangular (u, v) in [0, 1] of each direction (normalised here)."""
    d = np.asarray(d, dtype=np.float64)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi)
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return u, v


def equirect_uv_to_direction(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Unit direction for equirectangular (u, v); inverse of `direction_to_equirect_uv`."""
    phi = (np.asarray(u, dtype=np.float64) - 0.5) * 2.0 * np.pi
    theta = np.asarray(v, dtype=np.float64) * np.pi
    st = np.sin(theta)
    return np.stack([st * np.sin(phi), np.cos(theta), -st * np.cos(phi)], axis=-1)


def _face_texel(face: np.ndarray, i: np.ndarray, j: np.ndarray, size: int):
    """Map texel indices that may be one outside a face onto the face that holds them.

    A texel just past an edge is the one the neighbouring face has at that direction:
    the seamless-filtering rule of the Vulkan specification (cube map edge handling).
    """
    outside = (i < 0) | (i >= size) | (j < 0) | (j >= size)
    if not np.any(outside):
        return face, i, j
    face, i, j = face.copy(), i.copy(), j.copy()
    d = face_st_to_direction(face[outside], (j[outside] + 0.5) / size, (i[outside] + 0.5) / size)
    f2, s2, t2 = direction_to_face_st(d)
    face[outside] = f2
    i[outside] = np.clip(np.floor(t2 * size), 0, size - 1).astype(np.int64)
    j[outside] = np.clip(np.floor(s2 * size), 0, size - 1).astype(np.int64)
    return face, i, j


def sample_cube_bilinear(faces: np.ndarray, d: np.ndarray, seamless: bool = True) -> np.ndarray:
    """Bilinear lookup of one cube level, the CPU reference of ``textureLod(cube, d, level)``.

    Parameters
    ----------
    faces : (6, N, N, C) float array of linear values.
    d : (..., 3) float array of directions.
    seamless : take taps past an edge from the adjacent face (Vulkan's default) instead of
        clamping to the edge of the selected face.

    Returns
    -------
    (..., C) float64 array.
    """
    faces = np.asarray(faces, dtype=np.float64)
    size = faces.shape[1]
    shape = np.shape(d)[:-1]
    face, s, t = direction_to_face_st(np.reshape(d, (-1, 3)))
    x = s * size - 0.5
    y = t * size - 0.5
    j0 = np.floor(x).astype(np.int64)
    i0 = np.floor(y).astype(np.int64)
    fx = (x - j0)[:, None]
    fy = (y - i0)[:, None]
    out = np.zeros((face.size, faces.shape[3]))
    for di, dj, w in (
        (0, 0, (1 - fx) * (1 - fy)),
        (0, 1, fx * (1 - fy)),
        (1, 0, (1 - fx) * fy),
        (1, 1, fx * fy),
    ):
        i, j = i0 + di, j0 + dj
        if seamless:
            f, i, j = _face_texel(face, i, j, size)
        else:
            f, i, j = face, np.clip(i, 0, size - 1), np.clip(j, 0, size - 1)
        out += w * faces[f, i, j]
    return out.reshape(*shape, faces.shape[3])


def sample_equirect_bilinear(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear lookup of an equirect image: u repeats, v clamps; (H, W, C) -> (..., C)."""
    image = np.asarray(image, dtype=np.float64)
    h, w = image.shape[:2]
    x = np.asarray(u) * w - 0.5
    y = np.asarray(v) * h - 0.5
    j0 = np.floor(x).astype(np.int64)
    i0 = np.floor(y).astype(np.int64)
    fx = (x - j0)[..., None]
    fy = (y - i0)[..., None]
    out = 0.0
    for di, dj, wt in (
        (0, 0, (1 - fx) * (1 - fy)),
        (0, 1, fx * (1 - fy)),
        (1, 0, (1 - fx) * fy),
        (1, 1, fx * fy),
    ):
        out = out + wt * image[np.clip(i0 + di, 0, h - 1), (j0 + dj) % w]
    return out


def equirect_to_cube(image: np.ndarray, size: int) -> np.ndarray:
    """CPU reference of the GPU conversion: (H, W, C) equirect -> (6, size, size, C) float64."""
    u, v = direction_to_equirect_uv(face_texel_directions(size))
    return sample_equirect_bilinear(image, u, v)


def reflect(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """GLSL ``reflect``: v - 2 (n . v) n, for unit ``n``; (..., 3) arrays."""
    v = np.asarray(v, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    return v - 2.0 * np.sum(n * v, axis=-1, keepdims=True) * n


GRAZING = 1e-4


def _unit(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors and a mask of the usable ones (finite, non-zero), without the overflow
    of squaring huge components or the underflow of squaring tiny ones: (..., 3), (..., 1)."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        big = np.max(np.abs(x), axis=-1, keepdims=True)
        ok = np.isfinite(x).all(axis=-1, keepdims=True) & (big > 0)
        scaled = x / np.where(ok, big, 1.0)
        length = np.linalg.norm(scaled, axis=-1, keepdims=True)
    return np.where(ok, scaled / np.where(ok, length, 1.0), 0.0), ok


def safe_reflect(
    v: np.ndarray, n: np.ndarray, front: bool = True, face: np.ndarray | None = None
) -> np.ndarray:
    """The shader's reflection (frame.glsl ``safe_reflect``): finite for any input, and on
    the viewer's side of the shading normal.

    ``v`` is the eye-to-point direction, ``n`` the interpolated normal (any length, may be
    zero or non-finite), ``face`` the triangle's geometric normal; (..., 3) float arrays. A
    zero or non-finite normal stands for one facing the viewer; a normal facing away is
    tilted back to face the viewer by `GRAZING`; a reflection below the face's plane is
    lifted back above it by `GRAZING`.
    """
    v, v_ok = _unit(v)
    v = np.where(v_ok, v, np.array([0.0, 0.0, -1.0]))
    n, usable = _unit(n)
    n = np.where(usable, n, -v)
    n = np.where(usable & (not front), -n, n)
    nv = np.sum(n * v, axis=-1, keepdims=True)
    tilted = _unit(n - (nv + GRAZING) * v)[0]
    n = np.where(nv > -GRAZING, tilted, n)
    r = reflect(v, n)
    if face is None:
        return r
    g = _unit(face)[0]
    g = np.where(np.sum(g * v, axis=-1, keepdims=True) > 0, -g, g)
    rg = np.sum(r * g, axis=-1, keepdims=True)
    lifted = _unit(r + (GRAZING - rg) * g)[0]
    return np.where(rg < GRAZING, lifted, r)
