"""Normals for a mesh that has none: per-corner normals smoothed within a crease angle, so
a cube keeps flat sides and a sphere stays smooth (`crease_normals`)."""

from __future__ import annotations

import numpy as np

# Where a file has no normals: faces meeting at more than this angle keep a sharp edge.
CREASE_ANGLE = 30.0


def _ranges(sizes: np.ndarray) -> np.ndarray:
    """0, 1, ..., n - 1 for each n in ``sizes``, concatenated."""
    ends = np.cumsum(sizes)
    return np.arange(int(ends[-1]) if len(ends) else 0) - np.repeat(ends - sizes, sizes)


# Above this many faces a vertex's crease normals are found by blocks of a matrix product
# (memory bounded, time its valence squared in BLAS), below it by listing its pairs.
MANY_FACES = 512


def crease_normals(
    positions: np.ndarray, indices: np.ndarray, angle: float = CREASE_ANGLE
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-corner normals for a mesh without any: at each vertex, the area-weighted mean of
    the normals of the faces around it that lie within ``angle`` degrees of the corner's own
    face, so a cube keeps flat sides and a sphere stays smooth. Vertices are split where
    their corners' normals differ. Returns positions, normals and indices (vectorised:
    the work is the sum over vertices of their valence squared, in chunks)."""
    p = np.asarray(positions, np.float64)
    t = np.asarray(indices, np.int64)
    fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])  # length = 2 area
    unit = fn / np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    corner_v = t.reshape(-1)  # corner c = 3 f + k
    corner_f = np.repeat(np.arange(len(t)), 3)
    order = np.argsort(corner_v, kind="stable")
    v_sorted = corner_v[order]
    starts = np.flatnonzero(np.r_[True, v_sorted[1:] != v_sorted[:-1]])
    sizes = np.diff(np.r_[starts, len(order)])
    cos_limit = np.cos(np.radians(angle))
    # A vertex whose faces all lie within angle/2 of their summed normal has every pair of
    # them within angle: each of its corners takes that sum. Only the others (creases,
    # cusps) need the pairs.
    nv = int(corner_v.max()) + 1 if len(corner_v) else 0
    vsum = np.stack([np.bincount(corner_v, fn[corner_f, k], minlength=nv) for k in range(3)], 1)
    vlen = np.linalg.norm(vsum, axis=1)
    vdir = vsum / np.maximum(vlen, 1e-300)[:, None]
    within = np.einsum("ij,ij->i", unit[corner_f], vdir[corner_v]) >= np.cos(np.radians(angle / 2))
    smooth = vlen > 0
    smooth[corner_v[~within]] = False
    normals = vdir[corner_v]  # the smooth corners' normals; the rough ones' follow
    rough_c = np.flatnonzero(~smooth[corner_v])
    slot = np.full(len(corner_v), -1, np.int64)
    slot[rough_c] = np.arange(len(rough_c))
    # pairs (corner a, corner b) at the same rough vertex summed
    rough = np.flatnonzero(~smooth[v_sorted[starts]])
    groups = (order, starts, sizes, rough)
    sums = _rough_sums(unit, fn, corner_f, slot, len(rough_c), groups, cos_limit)
    length = np.linalg.norm(sums, axis=1, keepdims=True)
    normals[rough_c] = np.where(
        length > 0, sums / np.where(length > 0, length, 1), unit[corner_f[rough_c]]
    )
    return _split_vertices(p, corner_v, normals, rough_c)


def _rough_sums(
    unit: np.ndarray,
    fn: np.ndarray,
    corner_f: np.ndarray,
    slot: np.ndarray,
    count: int,
    groups: tuple,
    cos_limit: float,
) -> np.ndarray:
    """For each of the ``count`` rough corners (``slot``: its row), the sum of the face
    normals ``fn`` at its vertex within the crease angle of its own face's ``unit``
    normal; ``groups`` = (corner order by vertex, each vertex's first corner in it, its
    corner count, the rough vertices)."""
    order, starts, sizes, rough = groups
    sums = np.zeros((count, 3))
    # a chunk of vertices at a time
    budget, lo = 1 << 22, 0
    # a vertex of many faces (a cone's apex, a fan's centre) in blocks of a matrix product
    # instead of its pairs listed (its valence squared: 20,000 faces took 9 GiB)
    many = sizes[rough] > MANY_FACES
    for g in rough[many]:
        corners = order[starts[g] : starts[g] + sizes[g]]
        u, w = unit[corner_f[corners]], fn[corner_f[corners]]
        step = max(1, budget // len(corners))
        for b in range(0, len(corners), step):
            near = (u[b : b + step] @ u.T >= cos_limit).astype(np.float64)
            sums[slot[corners[b : b + step]]] = near @ w
    rough = rough[~many]
    cost = np.cumsum(sizes[rough].astype(np.int64) ** 2)
    while lo < len(rough):
        done = int(cost[lo - 1]) if lo else 0
        hi = max(lo + 1, int(np.searchsorted(cost, done + budget, side="right")))
        chunk, lo = rough[lo:hi], hi
        gsize = sizes[chunk]
        a_idx = np.repeat(starts[chunk], gsize) + _ranges(gsize)  # every corner of a group
        reps = np.repeat(gsize, gsize)
        a_idx = np.repeat(a_idx, reps)
        b_idx = np.repeat(np.repeat(starts[chunk], gsize), reps) + _ranges(reps)
        a, b = order[a_idx], order[b_idx]
        fa, fb = corner_f[a], corner_f[b]
        near = np.einsum("ij,ij->i", unit[fa], unit[fb]) >= cos_limit
        for k in range(3):  # bincount: a scatter-add far faster than np.add.at
            sums[:, k] += np.bincount(slot[a[near]], fn[fb[near], k], minlength=len(sums))
    return sums


def _split_vertices(
    p: np.ndarray, corner_v: np.ndarray, normals: np.ndarray, rough_c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, normals and indices with a vertex per distinct (position, normal) of the
    corners (``rough_c``: the corners whose normals were summed apart)."""
    # one vertex per distinct (position index, normal): the normal quantised to 2^-20 per
    # component (three 21-bit fields in one integer). A smooth vertex's corners share one
    # normal; a rough one's are told apart by their normal's rank among the rough corners.
    q = np.round((normals + 1) * ((1 << 20) - 1)).astype(np.int64)
    packed = (q[:, 0] << 42) | (q[:, 1] << 21) | q[:, 2]
    second = np.zeros(len(corner_v), np.int64)
    if len(rough_c):
        second[rough_c] = np.unique(packed[rough_c], return_inverse=True)[1].reshape(-1) + 1
    key = corner_v * (int(second.max()) + 1) + second
    srt = np.argsort(key, kind="stable")
    ks = key[srt]
    new_key = np.r_[True, ks[1:] != ks[:-1]]
    ids = np.cumsum(new_key) - 1
    inverse = np.empty(len(srt), np.int64)
    inverse[srt] = ids
    first = srt[new_key]
    new_pos = p[corner_v[first]]
    new_n = normals[first]
    return new_pos, new_n, inverse.reshape(-1, 3)


def uv_tangents(
    positions: np.ndarray, normals: np.ndarray, uv: np.ndarray, indices: np.ndarray
) -> np.ndarray:
    """(V, 4) tangents from the UV gradients of the triangles around each vertex
    (area-weighted, then made orthogonal to the normal; w the handedness), for a file with
    a normal map and no tangents. glTF asks for MikkTSpace there; this is its basis
    without MikkTSpace's splitting of vertices at UV seams."""
    p, t = positions.astype(np.float64), indices.astype(np.int64)
    e1, e2 = p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]
    d1, d2 = uv[t[:, 1]] - uv[t[:, 0]], uv[t[:, 2]] - uv[t[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    r = np.where(np.abs(det) > 1e-20, 1.0 / np.where(det == 0, 1, det), 0.0)[:, None]
    sdir = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
    tdir = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
    tan, bit = np.zeros_like(p), np.zeros_like(p)
    for k in range(3):
        for axis in range(3):
            tan[:, axis] += np.bincount(t[:, k], sdir[:, axis], len(p))
            bit[:, axis] += np.bincount(t[:, k], tdir[:, axis], len(p))
    # glTF's bitangent points up the image, against +v (its v runs down the image)
    return orthonormal_tangents(normals, tan, -bit)


def orthonormal_tangents(
    normals: np.ndarray, tan: np.ndarray, bit: np.ndarray | None = None
) -> np.ndarray:
    """(V, 4): ``tan`` made unit and orthogonal to the unit ``normals`` (any perpendicular
    where it is zero or along the normal), w = +1, or the sign of ``bit`` against n x t."""
    n = normals.astype(np.float64)
    t = tan - n * np.sum(n * tan, 1, keepdims=True)
    length = np.linalg.norm(t, axis=1)
    other = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    fallback = np.cross(n, other)
    t = np.where((length > 1e-12)[:, None], t, fallback)
    norm = np.linalg.norm(t, axis=1, keepdims=True)
    # a zero normal (a vertex no triangle uses) has no perpendicular: any unit vector
    t = np.where(norm > 0, t / np.maximum(norm, 1e-300), [[1.0, 0.0, 0.0]])
    w = np.ones(len(n))
    if bit is not None:
        w = np.where(np.sum(np.cross(n, t) * bit, 1) < 0, -1.0, 1.0)
    return np.concatenate([t, w[:, None]], 1)
