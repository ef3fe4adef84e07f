"""Helpers the tests import: the command line as a subprocess, and failure images."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUTPUT = ROOT / "test-output"


def run_vkenv(*args, cwd=None, env=None, validation=True):
    """Run the ``vkenv`` command line as a user would: a subprocess of this interpreter,
    under the validation layer (``VKENV_VALIDATION=1``: every Vulkan device the command
    makes) unless ``validation`` is false. ``env``, when given, is the child's whole
    environment. Fails on any validation message, whatever the exit status."""
    child = dict(os.environ if env is None else env)
    if validation:
        child["VKENV_VALIDATION"] = "1"
    res = subprocess.run(
        [sys.executable, "-m", "vkenv.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=child,
        timeout=300,
        check=False,
    )
    assert "vkenv: validation:" not in res.stderr, res.stderr
    return res


def save_failure(name: str, **images: np.ndarray) -> Path:
    """Write the images of a failing comparison to test-output/<name>/ and say where."""
    from vkenv.colour import to_srgb8
    from vkenv.images import write_png

    folder = OUTPUT / name
    folder.mkdir(parents=True, exist_ok=True)
    for key, img in images.items():
        a = np.asarray(img)
        if a.dtype != np.uint8:
            a = to_srgb8(a[..., :3])
        write_png(folder / f"{key}.png", np.ascontiguousarray(a[..., :3]))
    return folder


def fail_with_difference(name: str, actual: np.ndarray, expected: np.ndarray, diff, why: str):
    """Fail the test, saving the 8-bit picture, the expected one and their per-pixel
    difference (x60) to test-output/<name>/; ``why`` leads the message."""
    import pytest

    folder = save_failure(
        name,
        actual=actual,
        expected=np.asarray(expected).astype(np.uint8),
        difference=np.clip(diff * 60, 0, 255).astype(np.uint8)[..., None].repeat(3, -1),
    )
    pytest.fail(f"{why}; images in {folder}")


def interior(mask: np.ndarray) -> np.ndarray:
    """The pixels of ``mask`` whose four neighbours are in it too (no silhouette)."""
    m = mask.copy()
    m[1:] &= mask[:-1]
    m[:-1] &= mask[1:]
    m[:, 1:] &= mask[:, :-1]
    m[:, :-1] &= mask[:, 1:]
    return m


def plane_glb(path: Path, material: dict, images: tuple = ()) -> Path:
    """A glTF file of one 2 x 2 plane facing +z (its uv's +u along +x, v down the image,
    as glTF's) with ``material`` and its ``images`` (rgba8 arrays, by index)."""
    from vkenv.gltf.write import GlbWriter, Primitive

    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    w = GlbWriter()
    attrs = {"POSITION": pos, "NORMAL": np.tile([0, 0, 1.0], (4, 1)), "TEXCOORD_0": uv}
    w.meshes.append([Primitive(attrs, np.array([[0, 1, 2], [0, 2, 3]]), 0)])
    w.images.extend(images)
    w.materials.append(material)
    w.nodes = [{"mesh": 0}]
    w.save(path)
    return path


def halves_plane_glb(path: Path) -> Path:
    """A glTF file of a mirror metal plane (roughness 0) facing +z, 2 x 2, whose base colour
    texture is two halves: sRGB 128 red on the left, 128 green on the right."""
    tex = np.zeros((4, 4, 4), np.uint8)
    tex[..., 3] = 255
    tex[:, :2, 0] = 128
    tex[:, 2:, 1] = 128
    material = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "roughnessFactor": 0.0}}
    return plane_glb(path, material, (tex,))


class Terminal:
    """What a process writes to a pseudo-terminal (``slave``, its stderr), read as it
    comes by a thread once `start` is called: its progress bars show there
    (vkenv.progress draws them on a terminal only, of a width: 120 columns here)."""

    def __init__(self):
        import fcntl
        import pty
        import struct
        import termios

        self.master, self.slave = pty.openpty()
        # a width: tqdm draws nothing on a terminal of 0 columns
        fcntl.ioctl(self.slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
        self.text = ""
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)

    def start(self):
        os.close(self.slave)
        self._reader.start()

    def _read(self):
        while True:
            try:
                data = os.read(self.master, 4096)
            except OSError:  # EIO: the other end closed
                data = b""
            with self._changed:
                self.text += data.decode(errors="replace")
                self._changed.notify_all()
            if not data:
                return

    def wait_for(self, pattern, timeout):
        import re

        deadline = time.monotonic() + timeout
        with self._changed:
            while not re.search(pattern, self.text):
                left = deadline - time.monotonic()
                assert left > 0 and self._reader.is_alive(), f"never said {pattern!r}: {self.text}"
                self._changed.wait(left)

    def close(self):
        self._reader.join(timeout=10)
        os.close(self.master)
        return self.text


def sphere_glb(path, base_texture=None, mr_texture=None, factors=None, normal_texture=None,
               normal_scale=1.0, normals=None, coat=None, sign=-1.0) -> None:  # fmt: skip
    """A glTF file of one UV sphere (any uv: the textures below are flat or read by
    halves) whose material has the given textures, or plain ``factors``; its tangents
    `sphere_tangents`, its normals the sphere's or ``normals``; ``coat``: its
    KHR_materials_clearcoat, where a texture slot's value is its texels (the normal
    texture's a pair: texels, scale); ``sign``: its tangents' bitangent sign."""
    from vkenv import geometry
    from vkenv.gltf.write import GlbWriter, Primitive

    m = geometry.sphere(48, 24)
    uv = np.stack([np.arctan2(m.positions[:, 0], m.positions[:, 2]) / (2 * np.pi) + 0.5,
                   0.5 - m.positions[:, 1] * 0.5], 1).astype(np.float32)  # fmt: skip
    w = GlbWriter()
    n = m.normals if normals is None else normals
    attrs = {"POSITION": m.positions, "NORMAL": n, "TEXCOORD_0": uv,
             "TANGENT": sphere_tangents(m.normals, sign)}  # fmt: skip
    w.meshes.append([Primitive(attrs, m.indices, 0)])
    pbr: dict = dict(factors or {})
    for key, tex in (("baseColorTexture", base_texture), ("metallicRoughnessTexture", mr_texture)):
        if tex is not None:
            pbr[key] = {"index": len(w.images)}
            w.images.append(tex)
    material: dict = {"pbrMetallicRoughness": pbr}
    if normal_texture is not None:
        material["normalTexture"] = {"index": len(w.images), "scale": normal_scale}
        w.images.append(normal_texture)
    if coat is not None:
        ext = {}
        for key, value in coat.items():
            if isinstance(value, (int, float)):
                ext[key] = value
                continue
            texels, scale = value if isinstance(value, tuple) else (value, None)
            ext[key] = {"index": len(w.images)} | ({} if scale is None else {"scale": scale})
            w.images.append(texels)
        material["extensions"] = {"KHR_materials_clearcoat": ext}
    w.materials.append(material)
    w.nodes = [{"mesh": 0}]
    w.save(path)


def sphere_tangents(normals: np.ndarray, sign: float = -1.0) -> np.ndarray:
    """(V, 4) float32: the UV sphere's tangents along its u (around +y: up x n), w ``sign``
    (-1: the bitangent cross(n, t) w then points down the sphere, as v does; +1 up it, the
    frame Mitsuba's normal map assumes); (1, 0, 0) at the poles."""
    t = np.cross([0.0, 1.0, 0.0], normals)
    length = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.where(length > 1e-6, t / np.maximum(length, 1e-12), [1.0, 0.0, 0.0])
    return np.concatenate([t, np.full((len(t), 1), sign)], 1).astype(np.float32)


def flat_texture(rgba) -> np.ndarray:
    return np.broadcast_to(np.array(rgba, np.uint8), (8, 8, 4)).copy()


# a tangent-space normal tilted along both the tangent and the bitangent (a sign or an
# axis swapped moves it), its texel, and the map's scale
TILT = np.array([0.42, -0.3, 0.86])
TILT_TEXEL = np.round((TILT / np.linalg.norm(TILT) + 1.0) * 127.5).astype(np.uint8)
TILT_SCALE = 0.8


def bent_normals(normals: np.ndarray, sign: float = -1.0) -> np.ndarray:
    """The UV sphere's normals bent as `TILT_TEXEL` at `TILT_SCALE` bends them (glTF's
    frame: tangent, cross(n, t) w, n; w ``sign``)."""
    tan = sphere_tangents(normals, sign).astype(np.float64)
    m = TILT_TEXEL / 255.0 * 2.0 - 1.0
    m[:2] *= TILT_SCALE
    b = np.cross(normals, tan[:, :3]) * tan[:, 3:]
    bent = tan[:, :3] * m[0] + b * m[1] + normals * m[2]
    return (bent / np.linalg.norm(bent, axis=1, keepdims=True)).astype(np.float32)


def coat_normal_spheres(path: Path, sign: float = -1.0) -> tuple[str, str, str]:
    """Three coated glTF spheres (a green dielectric of roughness 0.7 under a coat of
    roughness 0.1) in folder ``path``, their tangents' bitangent sign ``sign``: one whose
    normal map and coat normal map are both `TILT_TEXEL` at `TILT_SCALE`, one with the
    base's map alone (its coat on the smooth normal), one with no map and its vertex
    normals bent as the tilt bends them. Their file names, in that order."""
    from vkenv import geometry

    factors = {"baseColorFactor": [0.1, 0.5, 0.2, 1.0], "roughnessFactor": 0.7,
               "metallicFactor": 0.0}  # fmt: skip
    coat = {"clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 0.1}
    texel = flat_texture((*TILT_TEXEL, 255))
    both = {**coat, "clearcoatNormalTexture": (texel, TILT_SCALE)}
    mapped = {"factors": factors, "normal_texture": texel, "normal_scale": TILT_SCALE,
              "sign": sign}  # fmt: skip
    sphere_glb(path / "bumped.glb", coat=both, **mapped)
    sphere_glb(path / "base-only.glb", coat=coat, **mapped)
    bent = bent_normals(geometry.sphere(48, 24).normals, sign)
    sphere_glb(path / "bent.glb", factors=factors, normals=bent, coat=coat, sign=sign)
    return "bumped.glb", "base-only.glb", "bent.glb"
