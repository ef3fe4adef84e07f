"""OpenGL renderer of a vkenv scene, for comparison with the Vulkan one, pixel for pixel.

Same prepared data (`vkenv.prepare`), same conventions: it draws with the Vulkan
projection, remapping only depth to GL's [-1, 1], so GL's bottom-up framebuffer read back
row by row is already top-down and no image is flipped after readback.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import re
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..envdata import CubeFaces, equirect_faces
from ..errors import GpuError, optional
from ..formats import fmt, mip_levels, target_format
from ..materials import GL_MODELS
from ..prepare import Prepared, prepare
from ..renderer import FrameTimes
from ..scene import Camera, Environment, Scene
from ..uniforms import frame_matrices

GL_TEXTURE_CUBE_MAP_SEAMLESS, GL_FRAMEBUFFER_SRGB = 0x884F, 0x8DB9
GL_TEXTURE_CUBE_MAP_POSITIVE_X, GL_RGBA = 0x8515, 0x1908
GL_UNSIGNED_BYTE, GL_HALF_FLOAT = 0x1401, 0x140B
GL_TEXTURE_MAX_LEVEL, GL_TEXTURE_CUBE_MAP = 0x813D, 0x8513
# Vulkan's depth range [0, 1] to GL's [-1, 1]: z_gl = 2 z_vk - w.
_DEPTH_TO_GL = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, -1], [0, 0, 0, 1]], float)


def shader_dir() -> Path:
    here = Path(__file__).resolve().parent.parent
    packaged = here / "_gl_shaders"
    return packaged if packaged.is_dir() else here.parent / "shaders" / "gl"


def include_dir() -> Path:
    """The Vulkan shaders' includes (tone map, guarded reflection), which the GL shaders
    share: ``vkenv/_glsl`` in a wheel, else ``shaders/glsl`` of the checkout."""
    here = Path(__file__).resolve().parent.parent
    packaged = here / "_glsl"
    return packaged if packaged.is_dir() else here.parent / "shaders" / "glsl"


_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$', re.M)


def _expand(text: str, seen: set[str]) -> str:
    """Paste ``#include "x"`` files in (GL has no include directive); each file once."""

    def paste(m: re.Match) -> str:
        name = m.group(1)
        if name in seen:
            return ""
        seen.add(name)
        return _expand((include_dir() / name).read_text(), seen)

    return _INCLUDE.sub(paste, text)


def _source(name: str, defines: dict[str, int]) -> str:
    text = (shader_dir() / name).read_text()
    head, rest = text.split("#version 400", 1)
    lines = "".join(f"#define {k} {v}\n" for k, v in defines.items())
    return f"{head}#version 400\n{lines}{_expand(rest, set())}"


def open_gl() -> Any:
    """A standalone OpenGL 4 context on EGL, or a `GpuError` saying what is missing."""
    moderngl = optional("moderngl", "gl", "the OpenGL comparison")
    try:
        return moderngl.create_context(standalone=True, backend="egl", require=400)
    except Exception as exc:  # glcontext raises plain Exceptions with the loader's text
        raise GpuError(
            f"no OpenGL 4 context through EGL ({exc}); on Debian: apt-get "
            "install libegl1 libegl-mesa0 libgl1-mesa-dri"
        ) from None


def _gl_lib() -> Any:
    name = ctypes.util.find_library("OpenGL") or ctypes.util.find_library("GL") or "libGL.so.1"
    lib = ctypes.CDLL(name)
    lib.glGetTexImage.argtypes = [
        ctypes.c_uint,
        ctypes.c_int,
        ctypes.c_uint,
        ctypes.c_uint,
        ctypes.c_void_p,
    ]
    lib.glTexParameteri.argtypes = [ctypes.c_uint, ctypes.c_uint, ctypes.c_int]
    return lib


def _gl_matrix(m: np.ndarray) -> tuple:
    """moderngl takes matrices as column-major float tuples, as GLSL stores them."""
    return tuple(np.asarray(m, np.float32).T.ravel())


class GLRenderer:
    """Renders a scene through OpenGL with the lecture's shaders; the interface of
    `vkenv.Renderer` (``render``, ``times``, ``close``) plus ``read_level``.

    The scene is prepared as for Vulkan with nothing left out (`vkenv.prepare`): the same
    cube format (sRGB 8-bit, UNORM in the lecture's mode, half or full float for HDR), the
    full chain made by ``glGenerateMipmap``, the same meshes, tone map and notes. An
    equirect source is converted on the CPU (`vkenv.envdata.equirect_faces`).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        float_output: bool = False,
        context: Any = None,
        prepared: Prepared | None = None,
    ):
        self.mgl = optional("moderngl", "gl", "the OpenGL comparison")
        self.scene, self.float_output = scene, float_output
        self.prepared = prepared or prepare(scene, float_output=float_output, everything=True)
        self._own_context = context is None
        self.ctx = context if context is not None else open_gl()
        self._released: list[Any] = []
        self.times = FrameTimes()
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    def _keep(self, obj: Any) -> Any:
        self._released.append(obj)
        return obj

    def _build(self) -> None:
        sc, ctx, mgl, prep = self.scene, self.ctx, self.mgl, self.prepared
        if sc.render.supersample > 1:
            raise GpuError(
                "the OpenGL comparison renders one sample a pixel: render.supersample must be 1"
            )
        for i, p in enumerate(prep.objects):
            if not p.obj.material.spec.gl:  # said before the program it needs
                raise GpuError(
                    f"objects[{i}].material.model = {p.obj.material.model!r}: the OpenGL "
                    f"comparison runs the lecture's materials ({', '.join(GL_MODELS)})"
                )
        if any(p.variant.geometry != "mesh" for p in prep.objects):
            raise GpuError(
                "the OpenGL comparison draws the lecture's meshes: render.spheres must be mesh"
            )
        if prep.plan.probes:
            raise GpuError(
                "the OpenGL comparison renders the lecture's environment lookup only: "
                "render.bounces must be 0"
            )
        plain = Environment()
        turned = [
            f
            for f in ("rotation", "up", "mirror", "intensity", "convention", "box_min")
            if getattr(sc.environment, f) != getattr(plain, f)
        ]
        if turned:
            raise GpuError(
                "the OpenGL comparison reads the environment as given: "
                + ", ".join(f"environment.{f}" for f in turned)
                + " must keep the default"
            )
        host = prep.environment
        env = host.data
        if not isinstance(env, CubeFaces):
            env = equirect_faces(env, host.size)
        self.cube_format = host.format
        self.tonemap = prep.tonemap
        self.notes = list(prep.notes)
        self._make_cube(env)
        self._make_targets()
        self._make_draws()
        self._sky = None
        if sc.environment.background:
            prog = self._keep(
                ctx.program(
                    vertex_shader=_source("skybox.vert", {}),
                    fragment_shader=_source("skybox.frag", {"TONEMAP": prep.tonemap_code}),
                )
            )
            self._sky = (prog, self._keep(ctx.vertex_array(prog, [])))
        del mgl

    def _make_targets(self) -> None:
        """The colour target (and its multisampled twin) in the registry's GL format."""
        ctx, r = self.ctx, self.scene.render
        lecture = self.prepared.lecture
        target = fmt(target_format(float_output=self.float_output, lecture=lecture))
        color_fmt, dtype = target.gl, ("f4" if target.float else "f1")
        self._srgb_target = target.srgb
        size = (r.width, r.height)
        self.color = self._keep(ctx.texture(size, 4, dtype=dtype, internal_format=color_fmt))
        self.fbo = self._keep(
            ctx.framebuffer([self.color], self._keep(ctx.depth_renderbuffer(size)))
        )
        self.msaa_fbo = None
        if r.samples > 1:
            ms_color = self._keep(
                ctx.texture(
                    size,
                    4,
                    dtype=dtype,
                    internal_format=color_fmt,
                    samples=r.samples,
                    renderbuffer=True,
                )
            )
            ms_depth = self._keep(ctx.depth_renderbuffer(size, samples=r.samples))
            self.msaa_fbo = self._keep(ctx.framebuffer([ms_color], ms_depth))

    def _program(self, model: int) -> Any:
        """The lecture's shaders for material ``model``, compiled once."""
        if model not in self._programs:
            defines = {"MATERIAL": model, "TONEMAP": self.prepared.tonemap_code}
            self._programs[model] = self._keep(
                self.ctx.program(
                    vertex_shader=_source("lecture.vert", {}),
                    fragment_shader=_source("lecture.frag", defines),
                )
            )
        return self._programs[model]

    def _make_draws(self) -> None:
        """Buffers, programs and vertex arrays of every object, meshes uploaded once."""
        ctx, prep = self.ctx, self.prepared
        self._programs: dict[int, Any] = {}
        self._draws = []
        meshes: dict[tuple, Any] = {}
        for p in prep.objects:
            if p.mesh_key not in meshes:
                mesh = prep.meshes[p.mesh_key]
                vbo = self._keep(ctx.buffer(mesh.interleaved()))
                ibo = self._keep(ctx.buffer(np.ascontiguousarray(mesh.indices).tobytes()))
                meshes[p.mesh_key] = (vbo, ibo)
            prog = self._program(p.obj.material.spec.shader_id)
            vbo, ibo = meshes[p.mesh_key]
            vao = self._keep(
                ctx.vertex_array(
                    prog,
                    [(vbo, "3f 3f", "vert_Position", "vert_Normal")],
                    index_buffer=ibo,
                    index_element_size=4,
                )
            )
            self._draws.append((p, prog, vao))

    def _make_cube(self, env: CubeFaces) -> None:
        n = env.size
        self.levels = mip_levels(n)
        cube = fmt(self.cube_format)
        data = env.faces.astype(cube.dtype, copy=False)
        dtype = {1: "f1", 2: "f2", 4: "f4"}[np.dtype(cube.dtype).itemsize]
        self.cube = self._keep(
            self.ctx.texture_cube(
                (n, n),
                4,
                np.ascontiguousarray(data).tobytes(),
                dtype=dtype,
                internal_format=cube.gl,
            )
        )
        self.cube.build_mipmaps(0, self.levels - 1)
        self.cube.filter = (self.mgl.LINEAR_MIPMAP_LINEAR, self.mgl.LINEAR)
        self._gl = _gl_lib()
        self.cube.use(0)
        self._gl.glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAX_LEVEL, self.levels - 1)

    def read_level(self, level: int) -> np.ndarray:
        """Level ``level`` of the six faces: (6, n, n, 4) uint8 or float16, as stored."""
        n = max(1, self.cube.size[0] >> level)
        half = self.cube_format == "rgba16f"
        out = np.empty((6, n, n, 4), np.float16 if half else np.uint8)
        self.cube.use(0)
        for f in range(6):
            self._gl.glGetTexImage(
                GL_TEXTURE_CUBE_MAP_POSITIVE_X + f,
                level,
                GL_RGBA,
                GL_HALF_FLOAT if half else GL_UNSIGNED_BYTE,
                out[f].ctypes.data,
            )
        return out

    def render(self, camera: Camera | None = None) -> np.ndarray:
        """One frame: (H, W, 4) uint8 or float32, row 0 at the top, like `vkenv.Renderer`."""
        ctx, mgl, sc = self.ctx, self.mgl, self.scene
        t0 = time.perf_counter()
        m = frame_matrices(sc, camera)
        proj = _DEPTH_TO_GL @ m.proj
        target = self.msaa_fbo or self.fbo
        target.use()
        ctx.viewport = (0, 0, sc.render.width, sc.render.height)
        # The cube map's seamless filtering is global state in GL.
        (ctx.enable_direct if sc.environment.seamless else ctx.disable_direct)(
            GL_TEXTURE_CUBE_MAP_SEAMLESS
        )
        (ctx.enable_direct if self._srgb_target else ctx.disable_direct)(GL_FRAMEBUFFER_SRGB)
        target.clear(*sc.render.clear, 1.0, depth=0.0)
        ctx.enable(mgl.DEPTH_TEST)
        ctx.depth_func = ">="
        # The projection's y flip turns counter-clockwise triangles clockwise in GL's
        # y-up window coordinates.
        ctx.front_face = "cw"
        self.cube.use(0)
        self._draw_objects(m, proj)
        if self._sky is not None:
            self._draw_sky(m)
        if self.msaa_fbo is not None:
            # Mesa's sRGB resolve blit decodes and re-encodes through a lossy path: it
            # moves 46% of even flat pixels by 1/255 (measured; Vulkan's render-pass resolve
            # moves none). tests/test_compare_gl.py measures this on its own.
            ctx.copy_framebuffer(self.fbo, self.msaa_fbo)
        dtype = "f4" if self.float_output else "f1"
        raw = self.fbo.read(components=4, dtype=dtype)
        ctx.finish()
        t1 = time.perf_counter()
        out = np.frombuffer(raw, np.float32 if self.float_output else np.uint8)
        self.times = FrameTimes(total_ms=(t1 - t0) * 1e3, gpu_ms=(t1 - t0) * 1e3)
        return out.reshape(sc.render.height, sc.render.width, 4).copy()

    @staticmethod
    def _set(prog: Any, values: dict[str, Any]) -> None:
        for k, v in values.items():
            if k in prog:
                prog[k].value = v

    def _draw_objects(self, m: Any, proj: np.ndarray) -> None:
        ctx, mgl, sc = self.ctx, self.mgl, self.scene
        for p, prog, vao in self._draws:
            (ctx.enable if p.closed else ctx.disable)(mgl.CULL_FACE)
            ctx.front_face = "ccw" if p.mirrored else "cw"  # a mirroring model turns it
            mat = p.obj.material
            self._set(
                prog,
                {
                    "u_Model": _gl_matrix(p.model),
                    "u_View": _gl_matrix(m.view),
                    "u_Projection": _gl_matrix(proj),
                    "u_IView": _gl_matrix(m.inv_view),
                    "u_texture_Map": 0,
                    "Kr": tuple(mat.kr),
                    "roughness": mat.roughness,
                    "lod": mat.lod,
                    "u_Exposure": sc.render.exposure,
                },
            )
            vao.render()

    def _draw_sky(self, m: Any) -> None:
        ctx, sc = self.ctx, self.scene
        prog, vao = self._sky
        ctx.disable(self.mgl.CULL_FACE)
        ctx.depth_mask = False
        self._set(
            prog,
            {
                "u_InvView": _gl_matrix(m.inv_view),
                "u_InvProj": _gl_matrix(m.inv_proj),
                "u_texture_Map": 0,
                "u_Exposure": sc.render.exposure,
            },
        )
        vao.render(vertices=3)
        ctx.depth_mask = True

    def close(self) -> None:
        for obj in reversed(self._released):
            obj.release()
        self._released.clear()
        if self._own_context and self.ctx is not None:
            self.ctx.release()
        self.ctx = None

    def __enter__(self) -> GLRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
