"""What the shaders read, packed: the uniform blocks, the push block, the material records
buffer and the named table of specialisation constants. Pure packing of decisions made
above (`vkenv.prepare`, `vkenv.plan`): nothing here chooses.

The byte sizes and constant ids are the shaders' (shaders/glsl/frame.glsl, object.glsl,
reflect.frag); tests/test_shaders.py checks them against the SPIR-V's own reflection.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .cubemap import face_st_to_direction
from .ggx import PrefilterLayout
from .scene import Camera, Scene
from .transforms import environment_matrix, look_at, perspective, to_std140

# frame.glsl's Frame block: six mat4 (view, proj, their inverses, the environment's lookup
# and the lookup from eye space), a vec4 (exposure) and an ivec4 (the traced counts).
FRAME_BYTES = 6 * 64 + 16 + 16  # six mat4, exposure, trace
# frame.glsl's Capture block: where a set's maps were captured, and their prefiltered levels.
CAPTURE_BYTES = 4 * 16
# object.glsl's Object push block: mat4 model, vec4 (the object's number, the first vec4 of
# its material record, 0, 0).
OBJECT_PUSH_BYTES = 64 + 16
# material_records.glsl's header (x: the vec4s a record holds), before the records.
RECORDS_HEADER_BYTES = 16

# The tone maps of shaders/glsl/tonemap.glsl, by its TONEMAP specialisation constant.
TONEMAP_CODES = {"none": 0, "reinhard": 1, "aces": 2, "linear": 3}


class ShaderConstants(NamedTuple):
    """The graphics shaders' specialisation constants, one table: a field's position is
    its ``constant_id``, its name upper-cased the shader's (MATERIAL, TONEMAP, ...).

    material : reflect.frag's model (`vkenv.materials.MaterialModel.shader_id`; 0 for
        the skybox, which reads no material).
    tonemap : `TONEMAP_CODES`.
    samples, filtered : the mc model's SAMPLES and FILTERED (defaults elsewhere).
    lights : the prefiltered model evaluates the light list (only where
        environment.prefilter = "sun" can split bright sources off).
    boxed : lookups may be box-projected.
    raster_samples : samples a pixel of the target the pipeline draws into (an analytic
        sphere finds its silhouette's coverage at them), set per target
        (`for_target`).
    bounces, trace_samples : traced reflections (shaders/glsl/trace.glsl): rays traced
        in turn from a pixel, and paths a pixel (a pass). Not compiled in: the programs
        read them from the Frame block (`traced_counts`), so that one program serves every
        count (llvmpipe took 4-6 s to compile each traced program, each count again); ids
        7 and 8 stay theirs, and a pipeline is specialised on `compiled`.
    encode : 1 where the target keeps its samples sRGB-encoded in a UNORM image (a
        multisampled sRGB picture, `vkenv.formats.SHADER_ENCODED`): the fragment stage
        encodes (frame.glsl target_colour); set per target (`for_target`).
    light_sampling : traced rough lobes also draw directions by the environment's light,
        combined with their own by the power heuristic (render.light_sampling = mis;
        shaders/glsl/trace.glsl). Read from the Frame block too, not compiled in (id 10).
    path_points : id 11, once whether traced paths start from their own points of the
        pixel; unset: the shaders read the object's FLAG_PATHS (trace_pixel.glsl), which it
        always equalled.
    trace_brdfs : what traced rays can meet besides conductors (shaders/glsl/trace.glsl,
        `vkenv.tracemaps.trace_brdfs`): bit 0 the metal-rough BRDF, bit 1 its textures.
        Off, that code is compiled out: a conductors' traced program compiled in 3.7 s
        where it took 9-11 s with the metal-rough BRDF and the first surface's textured
        ray left in (lavapipe, shader cache off).

    Code a constant turns off is compiled out: left in, untaken, llvmpipe still runs it
    (the light list cost a 512² prefiltered sphere 329 ms a frame against 24.8;
    box_project a 512² mirror sphere 23 ms against 16).
    """

    material: int = 0
    tonemap: int = 0
    samples: int = 16
    filtered: int = 0
    lights: int = 0
    boxed: int = 0
    raster_samples: int = 1
    bounces: int = 1
    trace_samples: int = 1
    encode: int = 0
    light_sampling: int = 0
    path_points: int = 0
    trace_brdfs: int = 0

    @property
    def rays(self) -> int:
        """Rays a traced pixel's paths cast at most: every path every bounce, with its
        shadow ray where it draws by the light."""
        return self.trace_samples * max(1, self.bounces) * (1 + self.light_sampling)

    def for_target(self, samples: int, encoded: bool = False) -> ShaderConstants:
        return self._replace(raster_samples=samples, encode=int(encoded))

    def compiled(self) -> ShaderConstants:
        """What a pipeline is specialised on: what the programs read from the Frame block
        at run time (the counts and light sampling) left out (0)."""
        return self._replace(bounces=0, trace_samples=0, light_sampling=0)

    @classmethod
    def shader_names(cls) -> dict[str, int]:
        """The shaders' names of the constants, by id."""
        return {name.upper(): i for i, name in enumerate(cls._fields)}


def object_push(model: np.ndarray, index: int, record: int = 0) -> bytes:
    """The Object push-constant block of one object (``index``: its number in the scene;
    ``record``: the first vec4 of its material record, `material_records`)."""
    return to_std140(model) + np.array([index, record, 0, 0], np.float32).tobytes()


def record_stride(records: Sequence[Sequence[float]]) -> int:
    """The vec4s a material record takes in the buffer: the longest's."""
    return max((len(r) // 4 for r in records), default=1)


def material_records(records: Sequence[Sequence[float]]) -> bytes:
    """The material records buffer (material_records.glsl): the header, then each
    object's record (its model's vec4s, `vkenv.materials.MaterialModel.record`) padded
    to the longest."""
    stride = record_stride(records)
    body = np.zeros((max(1, len(records)), stride, 4), np.float32)
    for i, r in enumerate(records):
        body[i].reshape(-1)[: len(r)] = r
    header = np.array([stride, 0, 0, 0], np.uint32).tobytes()  # RECORDS_HEADER_BYTES
    return header + body.tobytes()


def material_records_bytes(records: Sequence[Sequence[float]]) -> int:
    """The bytes `material_records` makes of ``records``, counted without packing them."""
    return RECORDS_HEADER_BYTES + max(1, len(records)) * record_stride(records) * 16


@dataclass(frozen=True)
class FrameMatrices:
    """float64 (4, 4) matrices of one camera, Vulkan clip conventions (y down, depth
    reversed into [0, 1])."""

    view: np.ndarray
    proj: np.ndarray
    inv_view: np.ndarray
    inv_proj: np.ndarray


def frame_matrices(
    scene: Scene, camera: Camera | None = None, jitter: tuple[float, float] = (0.0, 0.0)
) -> FrameMatrices:
    """``jitter``: the picture moved by this many pixels (x right, y down)."""
    cam = camera or scene.camera
    r = scene.render
    view = look_at(cam.eye, cam.target, cam.up)
    proj = perspective(cam.fov_y, r.width / r.height, cam.near, cam.far)
    if jitter != (0.0, 0.0):  # a shift in clip space, w times the shift in NDC
        proj = proj.copy()
        proj[0] += 2.0 * jitter[0] / r.width * proj[3]
        proj[1] += 2.0 * jitter[1] / r.height * proj[3]
    return FrameMatrices(view, proj, np.linalg.inv(view), np.linalg.inv(proj))


def _radical_inverse(i: int, base: int) -> float:
    out, f = 0.0, 1.0 / base
    while i:
        out += f * (i % base)
        i //= base
        f /= base
    return out


def pass_jitter(k: int) -> tuple[float, float]:
    """Where accumulated pass ``k`` samples its pixels, from their centres, in pixels: the
    Halton (2, 3) points spread over the pixel's square, so that the passes' mean is the
    pixel's average over its area (the box filter the path tracer's film uses)."""
    return (_radical_inverse(k + 1, 2) - 0.5, _radical_inverse(k + 1, 3) - 0.5)


def frame_uniforms(
    scene: Scene,
    camera: Camera | None = None,
    turn: np.ndarray | None = None,
    *,
    world_maps: bool = False,
    face: bool = False,
    sample_pass: int | None = None,
    jitter_pass: int | None = None,
    trace: tuple[int, int, int] = (0, 0, 0),
) -> bytes:
    """The Frame block for ``camera``: view, proj, inverse view, inverse proj, exposure
    (times the environment's intensity), the environment's lookup matrix (``turn``: a
    rotation of the world applied first), and the lookup from eye space (the lookup
    matrix times the inverse view).

    ``world_maps``: the block of a set whose cube maps are dynamic ones, which hold the
    scene's light by world direction (the environment's rotation, up axis and mirror are
    in them already): its lookup is the identity. ``face``: the block of a dynamic map's
    face, which holds linear light as the environment's data does (exposure 1, no
    intensity: the picture that reads the map applies them once). ``sample_pass``: which
    of render.accumulate passes this is (traced rays draw new samples in each, and the
    pixels are sampled at `pass_jitter`), None for a picture not accumulated;
    ``jitter_pass``: the accumulated pass whose jitter it takes (the chunks of one pass's
    traced paths share it: `vkenv.trace.trace_chunks`), None for none; ``trace``: the
    traced rays' bounces, paths a pass and light sampling
    (`vkenv.records.Prepared.trace_counts`)."""
    jitter = pass_jitter(jitter_pass) if jitter_pass is not None else (0.0, 0.0)
    m = frame_matrices(scene, camera, jitter)
    # every colour a shader writes is environment light: the intensity rides on the exposure
    gain = 1.0 if face else scene.render.exposure * scene.environment.intensity
    # x the gain, y the traced pass, zw the pass's jitter (traced paths take it back)
    exposure = np.array([gain, sample_pass or 0, *jitter], np.float32).tobytes()
    lookup = np.eye(4)
    if not world_maps:
        lookup[:3, :3] = environment_matrix(scene.environment, turn)
    from_eye = lookup @ m.inv_view
    from_eye[:3, 3] = 0.0  # a direction's matrix
    matrices = to_std140(m.view, m.proj, m.inv_view, m.inv_proj)
    counts = np.array([*trace, 0], np.int32).tobytes()
    return matrices + exposure + to_std140(lookup, from_eye) + counts


def face_camera(face: int) -> tuple[np.ndarray, np.ndarray]:
    """(forward, up) of the camera that sees cube face ``face`` mirrored: forward through
    the face's centre, up against the face's t axis (t grows down the face's rows)."""
    c = face_st_to_direction(face, np.array(0.5), np.array(0.5))
    t = face_st_to_direction(face, np.array(0.5), np.array(1.0)) - c
    return c / np.linalg.norm(c), -t / np.linalg.norm(t)


def face_blocks(
    scene: Scene, centre: np.ndarray, size: int, turn: np.ndarray | None, world_maps: bool
) -> bytes:
    """The six Frame blocks of a dynamic map captured at ``centre`` with ``size``² faces:
    90° cameras along the faces' axes, the environment turned by ``turn`` as the frame's
    is (a spinning turntable)."""
    face_scene = replace(
        scene, render=replace(scene.render, width=size, height=size, supersample=1)
    )
    blocks = []
    for f in range(6):
        forward, up = face_camera(f)
        cam = replace(
            scene.camera,
            eye=tuple(centre),
            target=tuple(centre + forward),
            up=tuple(up),
            fov_y=90.0,
            near=min(scene.camera.near, 1e-3),
        )
        blocks.append(frame_uniforms(face_scene, cam, turn, world_maps=world_maps, face=True))
    return b"".join(blocks)


def capture_uniforms(box: tuple | None, prefilter: PrefilterLayout | None = None) -> bytes:
    """frame.glsl's Capture block of a set's cube maps: captured inside ``box`` =
    (lowest corner, highest corner, capture point), w 1 on the lowest corner; zeros for a
    distant one (None); and the levels its prefiltered map holds (``prefilter``, the full
    mapping if None)."""
    layout = np.array((prefilter or PrefilterLayout()).uniforms(), np.float32).tobytes()
    if box is None:
        return bytes(3 * 16) + layout
    lo, hi, point = box
    return np.array([*lo, 1.0, *hi, 0.0, *point, 0.0], np.float32).tobytes() + layout
