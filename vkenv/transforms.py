"""Camera and model matrices (float64, row-major maths; `to_std140` packs them for GLSL).

Vulkan clip space: y points down, depth in [0, 1]. Depth is reversed (near -> 1, far -> 0)
so that a float depth buffer keeps its precision over large near/far ratios.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product of two 3-vectors (np.cross's generality costs ~0.1 ms a call,
    twice a frame's uniforms)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def look_at(eye, target, up) -> np.ndarray:
    """World-to-view matrix of a right-handed camera looking down its -Z axis; (4, 4)."""
    eye = np.asarray(eye, dtype=np.float64)
    f = np.asarray(target, dtype=np.float64) - eye
    f /= np.linalg.norm(f)
    s = _cross(f, np.asarray(up, dtype=np.float64))
    sn = np.linalg.norm(s)
    if sn < 1e-12:
        raise ValueError("camera up is parallel to the viewing direction")
    s /= sn
    u = _cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """Vulkan projection (y down) with reversed depth: near maps to 1, far to 0; (4, 4).

    ``far`` may be ``inf``.
    """
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = -f
    if np.isinf(far):
        m[2, 2], m[2, 3] = 0.0, near
    else:
        m[2, 2] = near / (far - near)
        m[2, 3] = near * far / (far - near)
    m[3, 2] = -1.0
    return m


def rotation_xyz(degrees) -> np.ndarray:
    """Rotation about X, then Y, then Z (extrinsic), angles in degrees; (3, 3)."""
    ax, ay, az = np.radians(np.asarray(degrees, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def model_matrix(position, rotation_deg, scale) -> np.ndarray:
    """Object-to-world matrix: scale, then rotate, then translate; (4, 4)."""
    m = np.eye(4)
    m[:3, :3] = rotation_xyz(rotation_deg) * np.broadcast_to(np.asarray(scale, float), (3,))
    m[:3, 3] = position
    return m


def mirrors(matrix: np.ndarray) -> bool:
    """The matrix's linear part mirrors (a negative determinant: a negative scale), which
    turns the winding of the triangles it places."""
    return bool(np.linalg.det(np.asarray(matrix, np.float64)[:3, :3]) < 0)


def world_winding(indices: np.ndarray, model: np.ndarray) -> np.ndarray:
    """A mesh's (T, 3) corners in the order that keeps each triangle counter-clockwise seen
    from outside once ``model`` places it: reversed where the model mirrors (a negative
    determinant), as the triangles rays hit are wound (their geometric normal, the
    acceleration structures' barycentrics)."""
    return np.ascontiguousarray(indices[:, ::-1]) if mirrors(model) else indices


def orbit(eye, target, up, angle_deg) -> np.ndarray:
    """``eye`` turned by ``angle_deg`` about the axis through ``target`` along ``up``: (3,)
    for one angle, (N, 3) for an array of N."""
    k = np.asarray(up, dtype=np.float64)
    k = k / np.linalg.norm(k)
    p = np.asarray(eye, dtype=np.float64) - np.asarray(target, dtype=np.float64)
    a = np.radians(np.asarray(angle_deg, dtype=np.float64))[..., None]
    # Rodrigues' rotation formula.
    kxp = _cross(k, p)
    p = p * np.cos(a) + kxp * np.sin(a) + k * float(k @ p) * (1 - np.cos(a))
    return p + np.asarray(target, dtype=np.float64)


def rotation(axis, angle_deg: float) -> np.ndarray:
    """The (3, 3) right-handed rotation by ``angle_deg`` about ``axis``."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    a = np.radians(angle_deg)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * cross + (1 - np.cos(a)) * cross @ cross


# The environment data's up axis -> the rotation taking world directions to data ones.
UP_AXES = {
    "+y": np.eye(3),
    "-y": rotation((1, 0, 0), 180),
    "+z": rotation((1, 0, 0), 90),  # world +Y -> data +Z, world -Z -> data +Y (Blender, glTF)
    "-z": rotation((1, 0, 0), -90),
    "+x": rotation((0, 0, 1), -90),
    "-x": rotation((0, 0, 1), 90),
}

# Where each tool puts the centre of an equirect image, as a turn of the lookup about +Y
# (docs/conventions.md derives each from the tool's own direction-to-uv mapping):
# vkenv's u = 0.5 + atan2(x, -z) / 2pi looks along -Z; Mitsuba 3's envmap drops the 0.5
# (its centre looks along +Z); three.js's equirectUv, u = 0.5 + atan2(z, x) / 2pi, and
# Blender's environment texture (once its Z-up world is Y-up) look along +X.
CONVENTIONS = {
    "vkenv": np.eye(3),
    "mitsuba": rotation((0, 1, 0), 180),
    "threejs": rotation((0, 1, 0), 90),
    "blender": rotation((0, 1, 0), 90),
}


def environment_matrix(env, turn: np.ndarray | None = None) -> np.ndarray:
    """The (3, 3) matrix taking a world direction to the direction the environment data is
    read at: the scene's rotation undone, then the data's up axis, its equirect convention
    and its mirror. ``turn`` (a rotation of the world, as a turntable's spin) comes first."""
    m = _lookup(tuple(env.rotation), env.up, env.convention, bool(env.mirror))
    return m.copy() if turn is None else m @ turn


@lru_cache(maxsize=64)
def _lookup(rotation_deg: tuple, up: str, convention: str, mirror: bool) -> np.ndarray:
    """`environment_matrix` without a turn, made once per environment (every frame's
    uniforms need it)."""
    yaw, pitch, roll = rotation_deg
    turned = rotation((0, 1, 0), yaw) @ rotation((1, 0, 0), pitch) @ rotation((0, 0, 1), roll)
    m = CONVENTIONS[convention] @ UP_AXES[up] @ turned.T
    if mirror:
        m = np.diag([-1.0, 1.0, 1.0]) @ m
    m.flags.writeable = False
    return m


def to_std140(*matrices: np.ndarray) -> bytes:
    """Matrices as float32 column-major bytes, the layout GLSL's ``mat4`` expects."""
    return b"".join(np.ascontiguousarray(m.T, dtype=np.float32).tobytes() for m in matrices)


def world_corners(positions: np.ndarray, model: np.ndarray) -> np.ndarray:
    """(8, 3) float64: the corners of the mesh ``positions``' bounding box placed by
    ``model`` (the world-space box they span holds the placed mesh)."""
    lo, hi = positions.min(axis=0).astype(np.float64), positions.max(axis=0).astype(np.float64)
    corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
    m = np.asarray(model, np.float64)
    return corners @ m[:3, :3].T + m[:3, 3]


def bounding_sphere(corners: np.ndarray) -> tuple[np.ndarray, float]:
    """A sphere (centre, radius) around a placed mesh's box ``corners``
    (`world_corners`): it holds the mesh."""
    centre = corners.mean(axis=0)
    return centre, float(np.linalg.norm(corners - centre, axis=1).max())


def faces_seen(centre: np.ndarray, radius: float) -> tuple[int, ...]:
    """The cube faces whose 90° pyramid (from the origin, the probe's centre) a sphere
    may reach: each face's four side planes, the sphere kept unless wholly outside one
    (conservative, as frustum culling is). A sphere holding the centre reaches all six."""
    c = np.asarray(centre, np.float64)
    if np.linalg.norm(c) <= radius:
        return tuple(range(6))
    seen = []
    for f in range(6):
        axis, sign = divmod(f, 2)
        a = np.zeros(3)
        a[axis] = -1.0 if sign else 1.0
        others = [k for k in range(3) if k != axis]
        # the side planes d·a = ±d·e, normals (a ∓ e)/√2 pointing into the pyramid
        inside = all(
            (c @ a + s * c[k]) / np.sqrt(2.0) >= -radius for k in others for s in (1.0, -1.0)
        )
        if inside:
            seen.append(f)
    return tuple(seen)
