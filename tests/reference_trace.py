"""A CPU reference of traced mirror reflections, for tests: float64, brute force (every
ray against every triangle, no hierarchy), written from the rules in docs/traced.md and
not from the shaders. Camera rays through pixel centres find the first surface; from
there mirror rays are followed up to ``bounces`` times, weighted by each surface's Kr;
a ray that meets nothing, or the last one, reads the environment (level 0, bilinear,
through its transform and intensity: `vkenv.truth._radiance`) in its direction, or in a
local environment from the capture point towards where the ray leaves the box.
"""

from __future__ import annotations

import numpy as np

from vkenv.accuracy.measure import view_rays
from vkenv.truth import _radiance


def _nearest(o: np.ndarray, d: np.ndarray, tri: np.ndarray, skip: np.ndarray):
    """For rays (N, 3) o + t d: the nearest triangle (-1: none), t, and barycentrics,
    leaving out each ray's triangle ``skip``."""
    n = len(o)
    best_t = np.full(n, np.inf)
    best = np.full(n, -1)
    bu, bv = np.zeros(n), np.zeros(n)
    a = tri[:, 0]
    e1 = tri[:, 1] - a
    e2 = tri[:, 2] - a
    step = max(1, 1_000_000 // max(len(tri), 1))
    for s in range(0, n, step):
        oo, dd = o[s : s + step, None, :], d[s : s + step, None, :]
        p = np.cross(dd, e2[None])
        det = np.einsum("rtk,tk->rt", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = oo - a[None]
            u = np.einsum("rtk,rtk->rt", tv, p) * inv
            q = np.cross(tv, e1[None])
            v = np.einsum("rtk,rtk->rt", np.broadcast_to(dd, q.shape), q) * inv
            t = np.einsum("rtk,tk->rt", q, e2) * inv
        ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & np.isfinite(t)
        ok[np.arange(len(oo)), np.clip(skip[s : s + step], 0, None)] &= skip[s : s + step] < 0
        t = np.where(ok, t, np.inf)
        k = t.argmin(axis=1)
        rows = np.arange(len(oo))
        best_t[s : s + step] = t[rows, k]
        hit = np.isfinite(t[rows, k])
        best[s : s + step] = np.where(hit, k, -1)
        bu[s : s + step] = u[rows, k]
        bv[s : s + step] = v[rows, k]
    return best, best_t, bu, bv


def reference_mirrors(prepared, bounces: int, hops: bool = False) -> tuple[np.ndarray, ...]:
    """(H, W, 3) linear radiance of ``prepared`` (every object a mirror of Kr, meshes
    only) and (H, W) the triangle each pixel shows (-1: none); with ``hops``, also (H, W)
    how many surfaces each pixel's path met."""
    scene = prepared.scene
    trace = prepared.trace
    tri = trace.triangles[:, :3, :3].astype(np.float64)
    normals = trace.triangles[:, 3:6, :3].astype(np.float64)
    owner = trace.triangles[:, 0, 3].view(np.uint32).astype(int)
    kr = trace.objects[:, 0, :3].astype(np.float64)
    radiance = _radiance(prepared)
    box = scene.environment.box

    def read(at: np.ndarray, d: np.ndarray) -> np.ndarray:
        """The environment's light along rays from points ``at``: distant, or (a local
        environment) where the ray leaves the box, as seen from the capture point."""
        if box is None:
            return radiance(d)
        lo, hi, capture = (np.asarray(v, np.float64) for v in box)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.maximum((hi - at) / d, (lo - at) / d)
        t = np.where(np.isfinite(t), t, np.inf).min(axis=1)
        return radiance(at + d * np.maximum(t, 0.0)[:, None] - capture)

    d = view_rays(scene).reshape(-1, 3)
    o = np.broadcast_to(np.asarray(scene.camera.eye, np.float64), d.shape).copy()
    light = np.zeros_like(d)
    weight = np.ones_like(d)
    alive = np.ones(len(d), bool)
    skip = np.full(len(d), -1)
    shown = None
    met = np.zeros(len(d), int)
    for b in range(bounces + 1):
        k, _, u, v = _nearest(o[alive], d[alive], tri, skip[alive])
        idx = np.nonzero(alive)[0]
        if b == 0:
            shown = np.full(len(d), -1)
            shown[idx] = k
        miss = k < 0
        if b > 0:
            light[idx[miss]] += weight[idx[miss]] * read(o[idx[miss]], d[idx[miss]])
        alive[idx[miss]] = False
        hit = idx[~miss]
        met[hit] += 1
        k, u, v = k[~miss], u[~miss], v[~miss]
        p = tri[k, 0] + u[:, None] * (tri[k, 1] - tri[k, 0]) + v[:, None] * (tri[k, 2] - tri[k, 0])
        n = (
            (1 - u - v)[:, None] * normals[k, 0]
            + u[:, None] * normals[k, 1]
            + v[:, None] * normals[k, 2]
        )
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        ng = np.cross(tri[k, 1] - tri[k, 0], tri[k, 2] - tri[k, 0])
        ng /= np.linalg.norm(ng, axis=1, keepdims=True)
        view = -d[hit]
        flip = np.einsum("rk,rk->r", ng, view) < 0
        n[flip] *= -1
        nv = np.einsum("rk,rk->r", n, view)
        tilt = nv < 1e-4
        n[tilt] -= (nv[tilt] - 1e-4)[:, None] * view[tilt]
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        r = 2 * np.einsum("rk,rk->r", n, view)[:, None] * n - view
        ng[flip] *= -1
        lg = np.einsum("rk,rk->r", r, ng)
        low = lg < 1e-4  # below the facet: lifted above it
        r[low] += (1e-4 - lg[low])[:, None] * ng[low]
        r /= np.linalg.norm(r, axis=1, keepdims=True)
        weight[hit] *= kr[owner[k]]
        if b == bounces:
            light[hit] += weight[hit] * read(p, r)
            alive[hit] = False
            break
        o[hit], d[hit], skip[hit] = p, r, k
    h, w = scene.render.height, scene.render.width
    if hops:
        return light.reshape(h, w, 3), shown.reshape(h, w), met.reshape(h, w)
    return light.reshape(h, w, 3), shown.reshape(h, w)
