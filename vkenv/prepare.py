"""The host stage: Scene -> `Prepared`, everything a backend needs, decided once.

`prepare` loads and sanitises the environment, chooses its formats, loads the meshes,
packs each object's push data and pipeline key, resolves the tone map, makes the `Plan`
and gathers the notes. It is pure Python and numpy: the Vulkan renderer, the OpenGL
comparison backend and `vkenv plan` all consume its record, so they differ only in the API
they drive, and nothing below this stage loads a file or makes a choice of its own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from . import geometry
from .envdata import HostEnvironment, host_environment
from .environment import load_environment
from .formats import mip_levels
from .ggx import PrefilterLayout
from .materials import Material
from .plan import Plan, box_projected, make_plan, probe_box_kind
from .scene import Camera, Scene, SceneObject
from .transforms import environment_matrix, look_at, model_matrix, perspective, to_std140

# The tone maps of shaders/glsl/tonemap.glsl, by its TONEMAP specialisation constant.
TONEMAP_CODES = {"none": 0, "reinhard": 1, "aces": 2, "linear": 3}
# The Object push block of reflect.vert / reflect.frag: mat4 model, vec4 (Kr, roughness),
# vec4 (lod, 0, 0, 0).
OBJECT_PUSH_BYTES = 64 + 16 + 16


@dataclass(frozen=True, eq=False)
class PreparedObject:
    """One object to draw.

    obj : the scene's object.
    mesh_key : which entry of `Prepared.meshes` it draws (shared meshes are uploaded once).
    model : (4, 4) float64 model matrix.
    closed : its mesh is closed (back faces may be culled).
    push : the Object push-constant block, OBJECT_PUSH_BYTES bytes.
    constants : reflect.frag's specialisation constants: (MATERIAL, TONEMAP, extra...).
    program : the shader program it is drawn with: ``reflect`` (the mesh, interpolated) or
        ``reflect.analytic`` (a sphere ray-cast inside its hull, ``render.spheres``).
    """

    obj: SceneObject
    mesh_key: tuple
    model: np.ndarray
    closed: bool
    push: bytes
    constants: tuple[int, ...]
    program: str = "reflect"


@dataclass(frozen=True)
class FrameMatrices:
    """float64 (4, 4) matrices of one camera, Vulkan clip conventions (y down, depth
    reversed into [0, 1])."""

    view: np.ndarray
    proj: np.ndarray
    inv_view: np.ndarray
    inv_proj: np.ndarray


@dataclass(frozen=True, eq=False)
class Prepared:
    """What a backend builds a scene from (see the module docstring)."""

    scene: Scene
    float_output: bool
    everything: bool
    environment: HostEnvironment
    meshes: Mapping[tuple, geometry.Mesh]
    objects: tuple[PreparedObject, ...]
    tonemap: str
    plan: Plan
    notes: tuple[str, ...]

    @property
    def lecture(self) -> bool:
        return self.scene.render.color == "lecture"

    @property
    def tonemap_code(self) -> int:
        return TONEMAP_CODES[self.tonemap]


def analytic(scene: Scene, obj: SceneObject) -> bool:
    """The object is ray-cast, not tessellated: a sphere with ``render.spheres = analytic``."""
    return obj.shape == "sphere" and scene.render.spheres == "analytic"


def mesh_key(scene: Scene, obj: SceneObject) -> tuple:
    if obj.shape == "mesh":
        path = Path(obj.mesh) if scene.base_dir is None else scene.base_dir / obj.mesh
        return ("mesh", str(path))
    if analytic(scene, obj):
        return ("sphere-proxy", None)  # its hull: geometry.sphere_proxy
    return (obj.shape, obj.segments)


def load_mesh(key: tuple) -> geometry.Mesh:
    if key[0] == "sphere-proxy":
        return geometry.sphere_proxy()
    return geometry.load_mesh(key[1]) if key[0] == "mesh" else geometry.builtin(*key)


def object_push(obj: SceneObject, model: np.ndarray, index: int = 0) -> bytes:
    """The Object push-constant block of one object (``index``: its number in the scene)."""
    m = obj.material
    rest = np.array([*m.kr, m.roughness, m.lod, index, 0, 0], np.float32).tobytes()
    return to_std140(model) + rest


def shader_constants(scene: Scene, material: Material | None, tonemap_code: int) -> tuple:
    """The graphics shaders' specialisation constants, by id: 0 MATERIAL (reflect.frag's
    model; 0 for the skybox), 1 TONEMAP, 2-3 the mc model's SAMPLES and FILTERED (its
    defaults elsewhere), 4 LIGHTS (the prefiltered model evaluates the light list: only
    where environment.prefilter = "sun" can split bright sources off), 5 BOXED (lookups
    may be box-projected). Code a constant turns off is compiled out: left in, untaken,
    llvmpipe still runs it (the light list cost a 512² prefiltered sphere 329 ms a frame
    against 24.8; box_project a 512² mirror sphere 23 ms against 16)."""
    mc = (16, 0)
    lights = 0
    shader_id = 0
    if material is not None:
        spec = material.spec
        shader_id = spec.shader_id
        mc = spec.constants(material) or mc
        lights = int(spec.prefiltered and scene.environment.prefilter == "sun")
    return (shader_id, tonemap_code, *mc, lights, int(box_projected(scene)))


# The id of analytic.glsl's RASTER_SAMPLES, which follows the ids of `shader_constants`.
RASTER_SAMPLES_ID = 6


def pipeline_constants(constants: tuple[int, ...], samples: int) -> tuple[int, ...]:
    """``constants`` (ids 0-5, `shader_constants`) with id 6, RASTER_SAMPLES: the samples
    a pixel of the target the pipeline draws into (an analytic sphere finds its
    silhouette's coverage at them; a probe's faces have one, the picture its own)."""
    if len(constants) != RASTER_SAMPLES_ID:
        raise ValueError(f"expected {RASTER_SAMPLES_ID} shader constants, got {constants}")
    return (*constants, samples)


def prepare_objects(scene: Scene, tonemap: str) -> tuple[PreparedObject, ...]:
    out = []
    for index, o in enumerate(scene.objects):
        model = model_matrix(o.position, o.rotation, o.scale)
        out.append(
            PreparedObject(
                o,
                mesh_key(scene, o),
                model,
                closed=o.shape != "mesh",
                push=object_push(o, model, index),
                constants=shader_constants(scene, o.material, TONEMAP_CODES[tonemap]),
                program="reflect.analytic" if analytic(scene, o) else "reflect",
            )
        )
    return tuple(out)


def load_meshes(
    objects: tuple[PreparedObject, ...], loaded: Mapping[tuple, geometry.Mesh]
) -> dict[tuple, geometry.Mesh]:
    """The meshes the objects draw, in order of first use, reusing ``loaded`` ones."""
    meshes: dict[tuple, geometry.Mesh] = {}
    for p in objects:
        if p.mesh_key not in meshes:
            meshes[p.mesh_key] = loaded.get(p.mesh_key) or load_mesh(p.mesh_key)
    return meshes


def resolve_tonemap(scene: Scene, env_hdr: bool, float_output: bool) -> str:
    """``linear`` for float output; else the scene's, where ``auto`` is aces for HDR."""
    if float_output:
        return "linear"
    if scene.render.tonemap != "auto":
        return scene.render.tonemap
    return "aces" if env_hdr else "none"


def lod_notes(scene: Scene, levels: int) -> list[str]:
    """A note for each material whose blurred level lies past the cube's last level."""
    notes = []
    for i, o in enumerate(scene.objects):
        m = o.material
        if "lod" in m.spec.fields and m.lod > levels - 1:
            notes.append(
                f"objects[{i}].material.lod = {m.lod:g} is past the cube's last "
                f"level {levels - 1}; the sampler clamps it there"
            )
    return notes


def prepare_environment(scene: Scene) -> HostEnvironment:
    env = scene.environment
    data = load_environment(env.source, scene.base_dir, env.size)
    return host_environment(data, size=env.size, lecture=scene.render.color == "lecture")


def prepare(
    scene: Scene,
    *,
    float_output: bool = False,
    everything: bool = False,
    environment: HostEnvironment | None = None,
    meshes: Mapping[tuple, geometry.Mesh] | None = None,
) -> Prepared:
    """Everything a backend needs to render ``scene`` (see `Prepared`).

    ``environment`` and ``meshes`` reuse what an earlier `Prepared` loaded (new materials,
    same sky and shapes); meshes it lacks are loaded.
    """
    env = environment if environment is not None else prepare_environment(scene)
    tonemap = resolve_tonemap(scene, env.hdr, float_output)
    objects = prepare_objects(scene, tonemap)
    meshes = load_meshes(objects, meshes or {})
    plan = make_plan(scene, env, meshes, float_output=float_output, everything=everything)
    notes = [
        *env.notes(),
        *(n for m in meshes.values() for n in m.notes),
        *lod_notes(scene, mip_levels(plan.cube_size)),
    ]
    return Prepared(
        scene=scene,
        float_output=float_output,
        everything=everything,
        environment=env,
        meshes=MappingProxyType(meshes),
        objects=objects,
        tonemap=tonemap,
        plan=plan,
        notes=tuple(notes),
    )


def frame_matrices(scene: Scene, camera: Camera | None = None) -> FrameMatrices:
    cam = camera or scene.camera
    r = scene.render
    view = look_at(cam.eye, cam.target, cam.up)
    proj = perspective(cam.fov_y, r.width / r.height, cam.near, cam.far)
    return FrameMatrices(view, proj, np.linalg.inv(view), np.linalg.inv(proj))


def frame_uniforms(
    scene: Scene,
    camera: Camera | None = None,
    turn: np.ndarray | None = None,
    *,
    world_maps: bool = False,
    face: bool = False,
) -> bytes:
    """The Frame block for ``camera``: view, proj, inverse view, inverse proj, exposure
    (times the environment's intensity), the environment's lookup matrix (``turn``: a
    rotation of the world applied first), and the lookup from eye space (the lookup
    matrix times the inverse view).

    ``world_maps``: the block of a set whose cube maps are dynamic ones, which hold the
    scene's light by world direction (the environment's rotation, up axis and mirror are
    in them already): its lookup is the identity. ``face``: the block of a dynamic map's
    face, which holds linear light as the environment's data does (exposure 1, no
    intensity: the picture that reads the map applies them once)."""
    m = frame_matrices(scene, camera)
    # every colour a shader writes is environment light: the intensity rides on the exposure
    gain = 1.0 if face else scene.render.exposure * scene.environment.intensity
    exposure = np.array([gain, 0, 0, 0], np.float32).tobytes()
    lookup = np.eye(4)
    if not world_maps:
        lookup[:3, :3] = environment_matrix(scene.environment, turn)
    from_eye = lookup @ m.inv_view
    from_eye[:3, 3] = 0.0  # a direction's matrix
    matrices = to_std140(m.view, m.proj, m.inv_view, m.inv_proj)
    return matrices + exposure + to_std140(lookup, from_eye)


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


def box_uniforms(scene: Scene, prefilter: PrefilterLayout | None = None) -> bytes:
    """The Capture block of the scene's environment (its box, if it is a local one)."""
    return capture_uniforms(scene.environment.box, prefilter)


def world_corners(positions: np.ndarray, model: np.ndarray) -> np.ndarray:
    """(8, 3) float64: the corners of the mesh ``positions``' bounding box placed by
    ``model`` (the world-space box they span holds the placed mesh)."""
    lo, hi = positions.min(axis=0).astype(np.float64), positions.max(axis=0).astype(np.float64)
    corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
    m = np.asarray(model, np.float64)
    return corners @ m[:3, :3].T + m[:3, 3]


def probe_box(scene: Scene, objects: Sequence[PreparedObject], meshes: Mapping) -> tuple | None:
    """(lowest, highest corner) of the box the dynamic cube maps are read as
    (`vkenv.plan.probe_box_kind` says which), or None (distant)."""
    kind = probe_box_kind(scene)
    if kind is None:
        return None
    if kind == "given":
        return tuple(scene.render.probe_box_min), tuple(scene.render.probe_box_max)
    if kind == "environment":
        lo, hi, _ = scene.environment.box
        return tuple(lo), tuple(hi)
    pts = np.concatenate([world_corners(meshes[o.mesh_key].positions, o.model) for o in objects])
    return tuple(pts.min(axis=0).tolist()), tuple(pts.max(axis=0).tolist())
