"""A bounding-volume hierarchy over triangles, for devices without ray queries: built on
the host in numpy, walked by shaders/glsl/trace_bvh.glsl from storage buffers.

The triangles are sorted along a Morton curve of their centroids and the tree splits each
range of that order until a range holds `LEAF_TRIANGLES` or fewer: a range of at least
2 x `SAH_CHUNKS` triangles where the surface area heuristic is lowest among the
`SAH_CHUNKS` - 1 cuts that part it into equal chunks (the boxes of both sides weighed by
their triangles), a shorter one in the middle. Every level is a few array operations, so a
million triangles build in seconds without a Python loop per node. Measured against
halving the same order (lavapipe 25, traced at 240x180, 2 bounces, interleaved): the
default scene's frame 0.90, the room's 0.82, the same bytes. No leaf lies deeper than
`MAX_DEPTH`, the shader's stack: deeper, ranges are halved. Nodes are stored level by
level; a node's two children are adjacent. Node record (two vec4s): (lo.xyz, first child
or first leaf entry as uint bits), (hi.xyz, triangles in the leaf as uint bits; 0 for an
inner node).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

# The layout, owned here (the shaders' trace_bvh.glsl mirrors it): a node record is two
# vec4s; a leaf holds at most LEAF_TRIANGLES triangles.
NODE_VEC4 = 2
LEAF_TRIANGLES = 4
# cuts a range's split is chosen among (by the surface area heuristic), in ranges of at
# least twice as many triangles: every chunk, so every side, holds two or more
SAH_CHUNKS = 16
# The deepest a leaf may lie (the root is level 0): trace_bvh.glsl's traversal stack holds
# one entry a level (its STACK). A range is cut by the heuristic only where halving could
# still finish it within this depth; below that it is halved.
MAX_DEPTH = 32


@dataclass(frozen=True)
class Bvh:
    """nodes : (N, 2, 4) float32 node records (the module docstring).
    order : (T,) uint32: leaf entry k is triangle order[k]."""

    nodes: np.ndarray
    order: np.ndarray


def node_count(triangles: int, leaf: int = LEAF_TRIANGLES) -> int:
    """The nodes the plan reserves for `build_bvh` over ``triangles``: as many as the
    tree can have. A split leaves two or more triangles on each side where ``leaf`` >= 3
    (a range over ``leaf`` halved, or cut between chunks of two or more), so every leaf
    but a lone root holds two or more: at most T / 2 leaves, T - 1 nodes. The buffer is
    filled to it (`scene_bvh`), so what is allocated is what was planned."""
    if triangles <= max(leaf, 1):
        return 1
    return triangles - 1 if leaf >= 3 else 2 * triangles - 1


def _morton(points: np.ndarray) -> np.ndarray:
    """30-bit Morton codes of (T, 3) points in [0, 1]."""
    q = np.clip((points * 1023.0).astype(np.int64), 0, 1023)

    def spread(v: np.ndarray) -> np.ndarray:
        v = (v | (v << 16)) & 0x030000FF
        v = (v | (v << 8)) & 0x0300F00F
        v = (v | (v << 4)) & 0x030C30C3
        return (v | (v << 2)) & 0x09249249

    return (spread(q[:, 0]) << 2) | (spread(q[:, 1]) << 1) | spread(q[:, 2])


def _bits(values: np.ndarray) -> np.ndarray:
    return values.astype(np.uint32).view(np.float32)


def _half_area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    d = np.maximum(hi - lo, 0.0)
    return d[..., 0] * d[..., 1] + d[..., 1] * d[..., 2] + d[..., 2] * d[..., 0]


def _cuts(
    lo: np.ndarray, hi: np.ndarray, s: np.ndarray, e: np.ndarray, level: int, leaf: int
) -> np.ndarray:
    """Where each range [s, e) of the sorted triangles (boxes ``lo``, ``hi``, and a row
    after the last, never reduced into a chunk) at depth
    ``level`` is split: the middle, or for a range of 2 x SAH_CHUNKS or more that halving
    could still finish within MAX_DEPTH, the chunk boundary whose two sides' box areas
    times their triangle counts sum least (among equal costs, the one nearest the middle:
    identical triangles are halved)."""
    mid = (s + e) // 2
    n = e - s
    halvings = np.ceil(np.log2(np.maximum(n / leaf, 1.0)))  # to leaves, from here
    big = (n >= 2 * SAH_CHUNKS) & (level + 2 + halvings <= MAX_DEPTH)
    if not big.any():
        return mid
    sb, eb = s[big], e[big]
    j = np.arange(SAH_CHUNKS)
    bounds = sb[:, None] + ((eb - sb)[:, None] * j) // SAH_CHUNKS  # each chunk's start
    # each range's chunk starts, then its end (whose reduction is not used); ``lo`` and
    # ``hi`` hold one row past the triangles, so an end at the last one is an index too
    idx = np.concatenate([bounds, eb[:, None]], axis=1).reshape(-1)
    shape = (len(sb), SAH_CHUNKS + 1, 3)
    # the chunks' boxes (float32, exact: a min or max rounds as its inputs), their areas
    # and costs in float64
    clo = np.minimum.reduceat(lo, idx, axis=0).reshape(shape)[:, :SAH_CHUNKS].astype(np.float64)
    chi = np.maximum.reduceat(hi, idx, axis=0).reshape(shape)[:, :SAH_CHUNKS].astype(np.float64)
    left = _half_area(np.minimum.accumulate(clo, 1), np.maximum.accumulate(chi, 1))[:, :-1]
    right = _half_area(
        np.minimum.accumulate(clo[:, ::-1], 1), np.maximum.accumulate(chi[:, ::-1], 1)
    )[:, ::-1][:, 1:]
    cut = bounds[:, 1:]
    cost = left * (cut - sb[:, None]) + right * (eb[:, None] - cut)
    # ties (to float rounding) go to the cut nearest the middle
    cost *= 1.0 + 1e-9 * np.abs(np.arange(1, SAH_CHUNKS) - SAH_CHUNKS / 2)
    mid[big] = cut[np.arange(len(sb)), np.argmin(cost, axis=1)]
    return mid


def build_bvh(triangles: np.ndarray, leaf: int = LEAF_TRIANGLES) -> Bvh:
    """The hierarchy over (T, 3, 3) triangle corners (world space)."""
    t = len(triangles)
    if t == 0:  # one empty leaf: its box contains nothing
        node = np.array([[[np.inf] * 3 + [0.0], [-np.inf] * 3 + [0.0]]], np.float32)
        return Bvh(node, np.zeros(1, np.uint32))
    # the boxes in float32, the records' precision (min and max are exact in it)
    lo = triangles.min(axis=1).astype(np.float32)
    hi = triangles.max(axis=1).astype(np.float32)
    centre = (lo.astype(np.float64) + hi) / 2
    span = np.maximum(centre.max(axis=0) - centre.min(axis=0), 1e-30)
    order = np.argsort(_morton((centre - centre.min(axis=0)) / span), kind="stable")
    lo, hi = lo[order], hi[order]
    lo_past, hi_past = np.concatenate([lo, lo[-1:]]), np.concatenate([hi, hi[-1:]])
    # level by level: each range [start, end) of the sorted triangles is a node
    starts, ends = np.array([0]), np.array([t])
    levels = []  # per level: (starts, ends, is_leaf)
    while len(starts):
        is_leaf = ends - starts <= leaf
        levels.append((starts, ends, is_leaf))
        s, e = starts[~is_leaf], ends[~is_leaf]
        mid = _cuts(lo_past, hi_past, s, e, len(levels) - 1, leaf)
        starts = np.stack([s, mid], axis=1).reshape(-1)
        ends = np.stack([mid, e], axis=1).reshape(-1)
    offsets = np.cumsum([0] + [len(s) for s, _, _ in levels])
    n = int(offsets[-1])
    nodes = np.zeros((n, 2, 4), np.float32)
    box_lo = np.empty((n, 3), np.float32)
    box_hi = np.empty((n, 3), np.float32)
    # leaves: the min and max over their ranges (all leaves partition the sorted order)
    leaf_ids = np.concatenate([offsets[k] + np.nonzero(f)[0] for k, (_, _, f) in enumerate(levels)])
    leaf_starts = np.concatenate([s[f] for s, _, f in levels])
    leaf_ends = np.concatenate([e[f] for _, e, f in levels])
    by_start = np.argsort(leaf_starts)
    cut = leaf_starts[by_start]
    box_lo[leaf_ids[by_start]] = np.minimum.reduceat(lo, cut, axis=0)
    box_hi[leaf_ids[by_start]] = np.maximum.reduceat(hi, cut, axis=0)
    nodes[leaf_ids, 0, 3] = _bits(leaf_starts)
    nodes[leaf_ids, 1, 3] = _bits(leaf_ends - leaf_starts)
    # inner nodes, from the deepest level up: their children are the next level's pairs
    for k in range(len(levels) - 2, -1, -1):
        _, _, f = levels[k]
        inner = offsets[k] + np.nonzero(~f)[0]
        child = offsets[k + 1] + 2 * np.arange(len(inner))
        box_lo[inner] = np.minimum(box_lo[child], box_lo[child + 1])
        box_hi[inner] = np.maximum(box_hi[child], box_hi[child + 1])
        nodes[inner, 0, 3] = _bits(child)
        nodes[inner, 1, 3] = _bits(np.zeros(len(inner)))
    nodes[:, 0, :3] = box_lo
    nodes[:, 1, :3] = box_hi
    return Bvh(nodes, order.astype(np.uint32))


@dataclass(frozen=True)
class SceneBvh:
    """The BVH of each hittable object, in one set of buffers (trace_bvh.glsl).

    nodes : every object's nodes, concatenated (child and leaf references global), then
        unused ones to the count the plan reserved (`node_count`).
    leaves : the leaves' triangle numbers (global: `vkenv.trace.TraceScene.triangles`).
    parts : (P + 1, 4) uint32: row 0 holds the count P; row 1 + k the k-th hittable
        object's number and its root node (`NO_ROOT` for an analytic sphere).
    """

    nodes: np.ndarray
    leaves: np.ndarray
    parts: np.ndarray


NO_ROOT = 0xFFFFFFFF


def scene_bvh(trace: Any, hittable: tuple[int, ...], leaf: int = LEAF_TRIANGLES) -> SceneBvh:
    """One BVH a hittable object of ``trace`` (a `vkenv.trace.TraceScene`); analytic
    spheres are parts without a tree."""
    nodes, leaves, parts = [], [], []
    n_nodes = n_leaves = reserved = 0
    for i in hittable:
        if i in trace.spheres:
            parts.append((i, NO_ROOT, 0, 0))
            continue
        first, count = trace.first[i], trace.count[i]
        tree = build_bvh(trace.triangles[first : first + count, :3, :3], leaf)
        n = tree.nodes.copy()
        refs = n[:, 0, 3].view(np.uint32)
        inner = n[:, 1, 3].view(np.uint32) == 0
        refs += np.where(inner, n_nodes, n_leaves).astype(np.uint32)
        nodes.append(n)
        leaves.append(tree.order + np.uint32(first))
        parts.append((i, n_nodes, 0, 0))
        n_nodes += len(n)
        n_leaves += len(tree.order)
        reserved += node_count(count, leaf)
    # filled to what the plan reserved (`node_count`); the nodes past the trees are unused
    nodes.append(np.zeros((reserved - n_nodes, 2, 4), np.float32))
    table = np.array([(len(parts), 0, 0, 0), *parts], np.uint32)
    return SceneBvh(
        np.concatenate(nodes),
        np.concatenate(leaves) if leaves else np.zeros(0, np.uint32),
        table,
    )
