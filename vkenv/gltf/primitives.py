"""A glTF primitive made a `Part`: its indices as triangles (lists, strips, fans), its
vertex attributes checked against its positions and placed by its node's world matrix
(normals by the inverse transpose, a mirroring node's winding turned back), and the
primitives of one material joined where a file has very many."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..transforms import mirrors
from .reader import Reader, fail

TRIANGLES, STRIP, FAN = 4, 5, 6


@dataclass(frozen=True, eq=False)
class Part:
    """One triangle primitive in world space (its nodes' transforms applied): positions
    (V, 3), normals (V, 3) unit or None where the file has none, uv (V, 2) or None,
    tangents (V, 4) (xyz unit, w the bitangent's sign) or None, indices (T, 3)
    counter-clockwise seen from the front."""

    name: str
    positions: np.ndarray
    normals: np.ndarray | None
    uv: np.ndarray | None
    tangents: np.ndarray | None
    indices: np.ndarray
    material: int | None


def _triangles(mode: int, idx: np.ndarray) -> np.ndarray:
    if len(idx) < 3:
        return np.zeros((0, 3), np.int64)
    if mode == STRIP:
        k = np.arange(len(idx) - 2)
        tri = np.stack([idx[k], idx[k + 1 + k % 2], idx[k + 2 - k % 2]], 1)
    elif mode == FAN:
        k = np.arange(1, len(idx) - 1)
        tri = np.stack([np.full(len(k), idx[0]), idx[k], idx[k + 1]], 1)
    else:
        tri = idx[: len(idx) // 3 * 3].reshape(-1, 3)
    return tri


def _attribute(r: Reader, attrs, key: str, rows: int, name: str) -> np.ndarray | None:
    """Vertex attribute ``key`` of a primitive, one row a vertex, or None where absent."""
    i = getattr(attrs, key)
    if i is None:
        return None
    a = r.accessor(i, f"{name}: attributes.{key}")
    if len(a) != rows:
        raise fail(r.path, f"{name}: {key} has {len(a)} items where POSITION has {rows}")
    return a


def part_of(r: Reader, prim, world: np.ndarray, name: str, notes: list[str]) -> Part | None:
    attrs = prim.attributes
    mode = TRIANGLES if prim.mode is None else prim.mode
    if mode not in (TRIANGLES, STRIP, FAN):
        notes.append(f"{name}: points or lines (mode {mode}) skipped")
        return None
    if attrs is None or attrs.POSITION is None:
        return None
    p = r.accessor(attrs.POSITION, f"{name}: attributes.POSITION")
    if p.shape[1] < 3:
        raise fail(r.path, f"{name}: POSITION is not VEC3")
    p = p[:, :3]
    if prim.indices is None:
        idx = np.arange(len(p))
    else:
        idx = r.accessor(prim.indices, f"{name}: indices").reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= len(p)):
        raise fail(r.path, f"{name}: an index past its {len(p)} vertices")
    tri = _triangles(mode, idx)
    repeated = (tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 0] == tri[:, 2])
    if repeated.any():
        notes.append(f"{name}: {int(repeated.sum())} triangle(s) of a repeated index dropped")
        tri = tri[~repeated]
    if not len(tri):
        notes.append(f"{name}: no triangle ({len(idx)} indices): skipped")
        return None
    m3 = world[:3, :3]
    if not abs(np.linalg.det(m3)) > 1e-30:
        notes.append(f"{name}: its node's transform collapses it (scale 0): skipped")
        return None
    positions = p @ m3.T + world[:3, 3]
    if not np.isfinite(positions).all():
        raise fail(r.path, f"{name}: its positions placed by its nodes are not finite")
    normals = tangents = uv = None
    if (n := _attribute(r, attrs, "NORMAL", len(p), name)) is not None:
        n = n[:, :3] @ np.linalg.inv(m3)  # the inverse transpose
        normals = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    if (t := _attribute(r, attrs, "TEXCOORD_0", len(p), name)) is not None:
        uv = t[:, :2]
    flip = mirrors(m3)  # a mirroring transform turns the front face (§3.7.4)
    if (t := _attribute(r, attrs, "TANGENT", len(p), name)) is not None:
        if t.shape[1] < 4:
            raise fail(r.path, f"{name}: TANGENT is not VEC4")
        xyz = t[:, :3] @ m3.T
        xyz /= np.maximum(np.linalg.norm(xyz, axis=1, keepdims=True), 1e-300)
        sign = np.where(t[:, 3] < 0, -1.0, 1.0) * (-1.0 if flip else 1.0)
        tangents = np.concatenate([xyz, sign[:, None]], 1)
    if flip:
        tri = tri[:, ::-1]
    return Part(name, positions, normals, uv, tangents, np.ascontiguousarray(tri), prim.material)


def merged(parts: list[Part]) -> list[Part]:
    """``parts`` with those of one material (and the same attributes) joined into one,
    in the order each group first appears: their positions are in world space already."""
    groups: dict[tuple, list[Part]] = {}
    for q in parts:
        key = (q.material, q.normals is None, q.uv is None, q.tangents is None)
        groups.setdefault(key, []).append(q)
    out = []
    for group in groups.values():
        if len(group) == 1:
            out.append(group[0])
            continue
        first = np.cumsum([0] + [len(q.positions) for q in group[:-1]])

        def join(f, group=group):
            return None if f(group[0]) is None else np.concatenate([f(q) for q in group])

        out.append(
            Part(
                f"{group[0].name} and {len(group) - 1} more",
                join(lambda q: q.positions),
                join(lambda q: q.normals),
                join(lambda q: q.uv),
                join(lambda q: q.tangents),
                np.concatenate([q.indices + k for q, k in zip(group, first, strict=True)]),
                group[0].material,
            )
        )
    return out
