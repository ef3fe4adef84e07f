"""Triangle meshes: built-in shapes and OBJ/glTF loading, as float32/uint32 numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MeshError, not_a_file
from .normals import crease_normals
from .schema import MAX_COORDINATE

SHAPES = ("sphere", "cube", "torus", "knot")
VERTEX_STRIDE = 24  # position, normal
SURFACE_STRIDE = 24  # uv, tangent (Mesh.surface_attributes)


@dataclass(frozen=True, eq=False)
class Mesh:
    """Indexed triangles with per-vertex normals.

    positions : (V, 3) float32; normals : (V, 3) float32 unit; indices : (T, 3) uint32,
    counter-clockwise seen from outside. A glTF part also has uv : (V, 2) float32,
    tangents : (V, 4) float32 (w: the bitangent's sign) and surface : its file's material
    (`vkenv.gltf.GltfMaterial`, with its textures).
    """

    positions: np.ndarray
    normals: np.ndarray
    indices: np.ndarray
    name: str = "mesh"
    notes: tuple[str, ...] = ()  # repairs made when the mesh was loaded
    uv: np.ndarray | None = None
    tangents: np.ndarray | None = None
    surface: Any = None

    def interleaved(self) -> bytes:
        """Vertex buffer contents: position then normal, 24 bytes a vertex."""
        v = np.concatenate([self.positions, self.normals], axis=1).astype(np.float32)
        return np.ascontiguousarray(v).tobytes()

    def surface_attributes(self) -> bytes:
        """The second vertex buffer of a textured material (`SURFACE_STRIDE` bytes a
        vertex): uv, then the tangent and its sign; made up (uv 0, any tangent
        perpendicular to the normal) where the mesh has none."""
        uv = self.uv if self.uv is not None else np.zeros((len(self.positions), 2))
        tan = self.tangents
        if tan is None:
            from .normals import orthonormal_tangents

            tan = orthonormal_tangents(self.normals, np.zeros_like(self.normals))
        v = np.concatenate([uv, tan], axis=1).astype(np.float32)
        return np.ascontiguousarray(v).tobytes()

    def __repr__(self) -> str:
        return f"<Mesh {self.name!r} {len(self.positions)} vertices {len(self.indices)} triangles>"


def _grid_indices(rows: int, cols: int, wrap_cols: bool) -> np.ndarray:
    """Two triangles per cell of a (rows+1) x (cols+1 or cols) vertex grid."""
    stride = cols if wrap_cols else cols + 1
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = r * stride + c
    b = r * stride + (c + 1) % stride if wrap_cols else a + 1
    a2, b2 = a + stride, b + stride
    tris = np.stack([np.stack([a, a2, b], -1), np.stack([b, a2, b2], -1)], axis=2)
    return tris.reshape(-1, 3).astype(np.uint32)


def sphere(segments: int = 128, rings: int = 64, radius: float = 1.0) -> Mesh:
    """UV sphere: ``segments`` around the Y axis, ``rings`` from pole to pole."""
    if segments < 3 or rings < 2:
        raise MeshError(f"sphere needs segments >= 3 and rings >= 2, got {segments}, {rings}")
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments + 1)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    n = np.stack([np.sin(th) * np.sin(ph), np.cos(th), np.sin(th) * np.cos(ph)], -1).reshape(-1, 3)
    idx = _grid_indices(rings, segments, wrap_cols=False).reshape(rings, segments, 2, 3)
    # Each pole row has one triangle of every cell collapsed to a point (two corners on
    # the pole): the first of each cell in the top row, the second in the bottom row.
    keep = np.ones((rings, segments, 2), bool)
    keep[0, :, 0] = keep[-1, :, 1] = False
    idx = np.ascontiguousarray(idx[keep])
    return _outward(Mesh((n * radius).astype(np.float32), n.astype(np.float32), idx, "sphere"))


def cube(size: float = 1.5) -> Mesh:
    """Axis-aligned cube with flat normals, ``size`` along each edge."""
    pos, nrm, idx = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            base = len(pos)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pos.append((n + a * u + b * v) * size / 2)
                nrm.append(n)
            idx += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return Mesh(
        np.array(pos, np.float32), np.array(nrm, np.float32), np.array(idx, np.uint32), "cube"
    )


# The proxy's tessellation: a 16 x 8 UV sphere pushed out until every face lies outside
# the unit sphere, 224 triangles. Its outline is within 4% of the sphere's (about 8% more
# fragments than the sphere covers; the box [-1, 1]^3 had 2.5x seen face on), and its
# vertex work stays negligible.
PROXY_SEGMENTS = 16


def sphere_proxy(segments: int = PROXY_SEGMENTS) -> Mesh:
    """The hull an analytic sphere is ray-cast in (``render.spheres = "analytic"``): a
    coarse UV sphere scaled so that each face's plane lies at least 1 from the centre (so
    it holds the unit sphere), its triangles wound to face inward, so that culling back
    faces keeps the far side, which stays on screen with the eye inside the hull
    (reflect.frag ANALYTIC finds the sphere along each pixel's ray). Normals unused."""
    inner = sphere(segments, max(2, segments // 2))
    tri = inner.positions[inner.indices].astype(np.float64)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    plane = np.abs(np.einsum("ij,ij->i", n, tri[:, 0])) / np.linalg.norm(n, axis=1)
    positions = inner.positions / (plane.min() * (1 - 1e-5))  # a margin for rounding
    return Mesh(
        positions.astype(np.float32),
        inner.normals,
        np.ascontiguousarray(inner.indices[:, ::-1]),
        "sphere-proxy",
    )


def _tube(center: np.ndarray, radius: float, sides: int, name: str) -> Mesh:
    """A closed tube of ``radius`` around a closed polyline ``center`` (M, 3)."""
    m = len(center)
    tangent = np.roll(center, -1, 0) - np.roll(center, 1, 0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    # Parallel-transported frame, then the twist that closes it spread along the loop.
    normal = np.zeros_like(center)
    ref = np.array([0.0, 1.0, 0.0]) if abs(tangent[0, 1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    normal[0] = np.cross(np.cross(tangent[0], ref), tangent[0])
    normal[0] /= np.linalg.norm(normal[0])
    for i in range(1, m):
        nv = normal[i - 1] - np.dot(normal[i - 1], tangent[i]) * tangent[i]
        normal[i] = nv / np.linalg.norm(nv)
    end = normal[-1] - np.dot(normal[-1], tangent[0]) * tangent[0]
    end /= np.linalg.norm(end)
    twist = np.arctan2(np.dot(np.cross(end, normal[0]), tangent[0]), np.dot(end, normal[0]))
    binormal = np.cross(tangent, normal)
    a = twist * np.arange(m) / m
    normal, binormal = (
        normal * np.cos(a)[:, None] + binormal * np.sin(a)[:, None],
        -normal * np.sin(a)[:, None] + binormal * np.cos(a)[:, None],
    )
    ang = 2 * np.pi * np.arange(sides) / sides
    cos, sin = np.cos(ang)[None, :, None], np.sin(ang)[None, :, None]
    ring = cos * normal[:, None] + sin * binormal[:, None]
    pos = center[:, None] + radius * ring
    idx = _grid_indices(m, sides, wrap_cols=True)
    idx = idx % (m * sides)  # the last row of cells joins the first ring
    mesh = Mesh(
        pos.reshape(-1, 3).astype(np.float32),
        ring.reshape(-1, 3).astype(np.float32),
        idx.astype(np.uint32),
        name,
    )
    return _outward(mesh)


def _outward(mesh: Mesh) -> Mesh:
    """Flip the winding if the triangles face against their vertex normals."""
    p, n, t = mesh.positions, mesh.normals, mesh.indices
    total = 0.0
    for lo in range(0, len(t), 1 << 20):  # a million triangles at a time: bounded memory
        c = t[lo : lo + (1 << 20)]
        face_n = np.cross(p[c[:, 1]] - p[c[:, 0]], p[c[:, 2]] - p[c[:, 0]])
        total += float(np.sum(face_n * n[c[:, 0]], dtype=np.float64))
    if total < 0:
        return replace(mesh, indices=np.ascontiguousarray(t[:, [0, 2, 1]]))
    return mesh


def torus(major: float = 1.0, minor: float = 0.35, segments: int = 96, sides: int = 48) -> Mesh:
    """Torus around the Y axis."""
    phi = 2 * np.pi * np.arange(segments) / segments
    center = np.stack([np.cos(phi), np.zeros_like(phi), np.sin(phi)], -1) * major
    return _tube(center, minor, sides, "torus")


def torus_knot(
    p: int = 2, q: int = 3, radius: float = 0.28, segments: int = 384, sides: int = 32
) -> Mesh:
    """(p, q) torus knot tube, a trefoil by default: non-convex and self-reflecting."""
    s = 2 * np.pi * np.arange(segments) / segments
    r = 0.8 + 0.4 * np.cos(q * s)
    center = np.stack([r * np.cos(p * s), 0.4 * np.sin(q * s), r * np.sin(p * s)], -1)
    return _tube(center, radius, sides, f"knot({p},{q})")


def builtin(shape: str, segments: int | None = None) -> Mesh:
    """A built-in shape by name; ``segments`` sets the tessellation where it applies
    (within the memory budget: `vkenv.budget.shape_bytes`)."""
    if segments:
        from . import budget

        grid = {"sphere": (segments + 1) * (segments // 2 + 1), "torus": segments**2 // 2}
        vertices = grid.get(shape, segments * 32)  # the knot: 32 sides a ring
        budget.check(
            "objects.segments",
            budget.shape_bytes(vertices, 2 * vertices),
            f"a {shape} of {segments} segments ({2 * vertices / 1e6:.1f}M triangles)",
        )
    if shape == "sphere":
        return sphere(segments or 128, max(2, (segments or 128) // 2))
    if shape == "cube":
        return cube()
    if shape == "torus":
        return torus(segments=segments or 96, sides=max(3, (segments or 96) // 2))
    if shape == "knot":
        return torus_knot(segments=segments or 384)
    raise MeshError(f"unknown shape {shape!r}; expected one of {', '.join(SHAPES)}")


def write_obj(mesh: Mesh, path: str | Path) -> Path:
    """Write ``mesh`` as a Wavefront OBJ with positions, normals and triangles."""
    lines = [f"v {x:.7g} {y:.7g} {z:.7g}" for x, y, z in mesh.positions]
    lines += [f"vn {x:.7g} {y:.7g} {z:.7g}" for x, y, z in mesh.normals]
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in mesh.indices.astype(np.int64) + 1]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def clean_mesh(mesh: Mesh) -> tuple[Mesh, list[str]]:
    """Drop degenerate triangles (repeated indices or zero area) and rebuild unusable
    normals (zero-length or non-finite) from the area-weighted normals of the triangles
    around them. Returns the mesh and one note for each kind of repair made."""
    p = mesh.positions.astype(np.float64)
    t = mesh.indices.astype(np.int64)
    notes = []
    face_n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    area2 = np.linalg.norm(face_n, axis=1)
    distinct = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])
    keep = distinct & (area2 > 0) & np.isfinite(area2)
    if not keep.all():
        notes.append(f"mesh {mesh.name}: {int((~keep).sum())} degenerate triangles dropped")
        t, face_n = t[keep], face_n[keep]
    if len(t) == 0:
        raise MeshError(f"{mesh.name}: no triangle with a non-zero area")
    n = mesh.normals.astype(np.float64)
    length = np.linalg.norm(n, axis=1)
    bad = ~np.isfinite(n).all(axis=1) | ~(length > 0)
    if bad.any():
        rebuilt = np.zeros_like(n)
        for corner in range(3):
            np.add.at(rebuilt, t[:, corner], face_n)
        rl = np.linalg.norm(rebuilt, axis=1, keepdims=True)
        rebuilt = np.where(rl > 0, rebuilt / np.where(rl > 0, rl, 1), [0.0, 1.0, 0.0])
        n = np.where(bad[:, None], rebuilt, n / np.where(length > 0, length, 1)[:, None])
        notes.append(f"mesh {mesh.name}: {int(bad.sum())} zero or non-finite normals rebuilt")
    return replace(mesh, normals=n.astype(np.float32), indices=t.astype(np.uint32)), notes


def _check_coordinates(verts: np.ndarray, path: Path) -> None:
    """Finite coordinates no larger than `MAX_COORDINATE` (squares inside float32)."""
    if not np.all(np.isfinite(verts)):
        raise MeshError(f"{path}: vertex positions contain NaN or Inf")
    big = float(np.abs(verts).max()) if verts.size else 0.0
    if big > MAX_COORDINATE:
        raise MeshError(
            f"{path}: vertex coordinate {big:g} is outside [-{MAX_COORDINATE:g}, "
            f"{MAX_COORDINATE:g}] (its square would overflow float32)"
        )


def read_plain_obj(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """Positions and triangles of an OBJ file that holds only ``v x y z`` and triangle
    ``f`` lines (any ``a/b/c`` form, positive indices; comments, groups, materials and
    ``vt`` ignored), parsed in bulk: several times faster than trimesh's line-by-line
    reader on big files. None for anything else (normals, polygons, negative indices,
    ``w`` coordinates, line continuations), which trimesh then reads."""
    import re

    data = path.read_bytes()
    if b"\\\n" in data or b"\\\r\n" in data or re.search(rb"(?m)^[ \t]*vn[ \t]", data):
        return None
    lines = data.split(b"\n")
    vs = [ln[2:] for ln in lines if ln[:2] in (b"v ", b"v\t")]
    fs = [ln[2:] for ln in lines if ln[:2] in (b"f ", b"f\t")]
    if not vs or not fs:
        return None
    ftext = re.sub(rb"/\S*", b"", b" ".join(fs))  # a/b/c and a//c -> a
    if b"-" in ftext:
        return None  # relative indices
    try:
        verts = np.array(b" ".join(vs).split(), np.float64)
        faces = np.array(ftext.split(), np.int64)
    except (ValueError, OverflowError):  # an index past int64 (1e23) is a bad index too
        return None
    if len(verts) != 3 * len(vs) or len(faces) != 3 * len(fs):
        return None  # w coordinates or polygons
    faces = faces.reshape(-1, 3) - 1
    if faces.min() < 0 or faces.max() >= len(vs):
        return None  # trimesh's reader reports the bad index
    return verts.reshape(-1, 3), faces


def load_mesh(path: str | Path, part: int | None = None) -> Mesh:
    """Load an OBJ, glTF/GLB, PLY or STL file as one mesh; ``part``: one primitive of a
    glTF file (`vkenv.gltf`), with its uv, tangents and material; None merges them all.

    Vertex normals come from the file where it has them; where it has none they are made
    with a crease angle (`crease_normals`: flat where faces meet at more than 30°).
    """
    path = Path(path)
    from .gltf import is_gltf

    if is_gltf(path):
        return _gltf_mesh(path, part)
    if part is not None:
        raise MeshError(f"{path}: part {part}: only a glTF file has parts")
    if kind := not_a_file(path, "mesh file"):
        raise MeshError(f"{path}: {kind}")
    from . import budget

    size = path.stat().st_size
    budget.check(str(path), budget.mesh_file_bytes(path), f"a {size / 2**20:.1f} MiB mesh file")
    plain = read_plain_obj(path) if path.suffix.lower() == ".obj" else None
    if plain is not None:
        verts, faces = plain
        _check_coordinates(verts, path)
        verts, normals, faces = crease_normals(verts, faces)
        return _finish(Mesh(verts, normals, faces, path.name))
    return _finish(_trimesh_mesh(path))


def _gltf_mesh(path: Path, part: int | None) -> Mesh:
    """Part ``part`` of a glTF file in world space, or all its parts merged."""
    from .gltf import part_arrays, read_gltf

    asset = read_gltf(path)
    if part is not None and not 0 <= part < len(asset.parts):
        raise MeshError(f"{path}: part {part}: the file has {len(asset.parts)} parts")
    chosen = asset.parts if part is None else (asset.parts[part],)
    arrays = [part_arrays(p, asset.material(p)) for p in chosen]
    for a in arrays:
        _check_coordinates(a[0], path)
    if part is not None:
        p, n, uv, tan, tri = arrays[0]
        name = f"{path.name}:{chosen[0].name}"
        mesh = Mesh(p, n, tri, name, (), uv.astype(np.float32), tan.astype(np.float32))
        mesh = _finish(replace(mesh, surface=asset.material(chosen[0])), outward=False)
        return replace(mesh, notes=(*asset.notes, *mesh.notes))
    offsets = np.cumsum([0] + [len(a[0]) for a in arrays])
    mesh = Mesh(
        np.concatenate([a[0] for a in arrays]),
        np.concatenate([a[1] for a in arrays]),
        np.concatenate([a[4] + o for a, o in zip(arrays, offsets[:-1], strict=True)]),
        path.name,
    )
    mesh = _finish(mesh, outward=False)
    return replace(mesh, notes=(*asset.notes, *mesh.notes))


def _trimesh_mesh(path: Path) -> Mesh:
    import logging

    import trimesh  # deferred: trimesh's import costs ~0.2 s and most scenes need no file

    # Without scipy trimesh logs a traceback before its (correct) dense normal fallback.
    logging.getLogger("trimesh").setLevel(logging.ERROR)
    try:
        # Not force="mesh": trimesh's own merge drops the normals the file holds.
        loaded = trimesh.load(path, process=False)
        parts = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
        parts = [p for p in parts if isinstance(p, trimesh.Trimesh) and len(p.faces)]
        if not parts:
            raise MeshError(f"{path}: the file holds no triangles")
        offsets = np.cumsum([0] + [len(p.vertices) for p in parts])
        faces = np.concatenate(
            [np.asarray(p.faces) + o for p, o in zip(parts, offsets[:-1], strict=True)]
        )
        verts = np.concatenate([np.asarray(p.vertices, np.float64) for p in parts])
        _check_coordinates(verts, path)
        if all("vertex_normals" in p._cache for p in parts):
            normals = np.concatenate([np.asarray(p.vertex_normals, np.float64) for p in parts])
        else:  # the file has none: never trimesh's per-vertex fallback (quadratic without scipy)
            verts, normals, faces = crease_normals(verts, faces)
    except MeshError:
        raise
    except Exception as exc:  # trimesh raises many types for bad files
        raise MeshError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    return Mesh(verts, normals, faces, path.name)


def _finish(mesh: Mesh, outward: bool = True) -> Mesh:
    """The loaded arrays as a clean `Mesh` in float32/uint32 (outward-facing unless the
    file says which side is the front, as glTF does), with the notes on what was mended."""
    mesh = replace(
        mesh,
        positions=np.asarray(mesh.positions, np.float32),
        normals=np.asarray(mesh.normals, np.float32),
        indices=np.asarray(mesh.indices, np.uint32),
    )
    mesh, notes = clean_mesh(mesh)
    if outward:
        mesh = _outward(mesh)
    return replace(mesh, notes=tuple(notes))
