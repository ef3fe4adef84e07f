"""The records the host stage hands down: the `Prepared` scene (`vkenv.prepare.prepare`
makes it), its `Plan` (`vkenv.plan`) with the plan's items and passes. Plain data, below
everything that makes or reads them, so that the passes, the planner and the frame name
their types without importing the stages that make them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .ggx import PrefilterLayout
from .uniforms import TONEMAP_CODES, ShaderConstants
from .variants import Variant

if TYPE_CHECKING:
    from .envdata import HostEnvironment
    from .geometry import Mesh
    from .scene import Scene, SceneObject
    from .trace import TracedObjects, TraceScene


@dataclass(frozen=True)
class Item:
    """One resource or pass of the plan: present or left out, why, and its device memory
    in bytes. A ``transient`` item exists only while the renderer is built."""

    name: str
    present: bool
    why: str
    bytes: int = 0
    transient: bool = False
    group: str = ""


@dataclass(frozen=True)
class PlannedPass:
    """A pass the frame keeps: its name, stage ("build" or "frame"), what it reads and
    writes, and each of those with its use ("environment (sampled)": ``uses``,
    `vkenv.passes.base.Access`)."""

    name: str
    stage: str
    reads: tuple[str, ...]
    writes: tuple[str, ...]
    uses: tuple[str, ...] = ()


@dataclass(frozen=True)
class Plan:
    cube_size: int  # face size of the cube as sampled
    cube_levels: int  # mip levels allocated and generated
    source_size: int  # face size of the environment as given
    cube_format: str
    target_format: str
    depth: bool
    skybox: bool
    prefiltered: bool
    prefilter: PrefilterLayout  # the levels of the prefiltered map that are made
    samples: int
    why_levels: str = ""
    why_depth: str = ""
    size_items: tuple[Item, ...] = ()  # why the cube is smaller than its source, if it is
    # Objects (their indices) that read a dynamic cube map rendered from their centre,
    # the rounds rendered (render.bounces), why (or why none), the prefiltered levels
    # each map needs (None: its material reads the map itself), and the box they are
    # read in (None: distant).
    probes: tuple[int, ...] = ()
    rounds: int = 0
    why_probes: str = ""
    probe_layouts: tuple[PrefilterLayout | None, ...] = ()
    probe_box: tuple | None = None
    probe_box_rule: str = ""  # how the maps are read, in words
    # Rows the light list is allocated with (0: the header alone).
    light_rows: int = 0
    # The face size of the environment light's table traced paths draw from (0: none).
    light_table: int = 0
    # Filled by `plan_passes`: the passes' items, the kept passes in frame order, and
    # every pass's name in the graph's order (kept or not: a pass that joins the frame
    # for new materials takes its place without ordering again).
    items: tuple[Item, ...] = field(default=())
    passes: tuple[PlannedPass, ...] = ()
    order: tuple[str, ...] = ()

    @property
    def base_level(self) -> int:
        """Levels of the source's chain skipped because the screen cannot show them."""
        return int(math.log2(self.source_size // self.cube_size)) if self.cube_size else 0

    @property
    def probe_sets(self) -> int:
        """Cube maps a probe needs: one, or two taking turns (each round reads the last)."""
        return 1 if self.rounds <= 1 else 2

    @property
    def target_bytes(self) -> int:
        """Bytes of the render target's images and readback buffer."""
        return sum(i.bytes for i in self.items if i.present and i.group == "target")

    @property
    def memory(self) -> int:
        """Device memory held once built (texel and buffer bytes, before driver padding)."""
        return sum(i.bytes for i in self.items if i.present and not i.transient)


@dataclass(frozen=True, eq=False)
class PreparedObject:
    """One object to draw.

    obj : the scene's object.
    mesh_key : which entry of `Prepared.meshes` it draws (shared meshes are uploaded once).
    model : (4, 4) float64 model matrix.
    closed : its mesh is closed (back faces may be culled).
    mirrored : its model matrix mirrors (a negative determinant: a negative scale), which
        turns its triangles' winding: its front faces are clockwise on the screen.
    push : the Object push-constant block (`vkenv.uniforms.OBJECT_PUSH_BYTES`).
    record : its material record, whole vec4s (`vkenv.materials.MaterialModel.record`).
    constants : its pipeline's specialisation constants in the picture
        (`vkenv.uniforms.ShaderConstants`); ``face_constants`` in a dynamic map's faces
        (linear light, untone-mapped).
    technique : where its reflected light comes from (`vkenv.techniques`).
    variant : the shader variant it is drawn with (`vkenv.variants.Variant`): its
        geometry (a mesh, or a sphere ray-cast inside its hull: ``render.spheres``) and
        how its light is computed (its model's and technique's: the maps, the glTF
        material, traced rays); the traversal and a target's views are the frame's to
        add (the device and the target decide).
    """

    obj: SceneObject
    mesh_key: tuple
    model: np.ndarray
    closed: bool
    push: bytes
    record: tuple[float, ...]
    constants: ShaderConstants
    face_constants: ShaderConstants
    technique: str
    variant: Variant = field(default_factory=Variant)
    mirrored: bool = False

    @property
    def surface(self) -> bool:
        """It is drawn with the pbr model's set 2 (`vkenv.passes.surfaces`)."""
        return self.obj.material.spec.principled

    @property
    def aov_variant(self) -> Variant:
        """The variant its AOVs (and other diagnostics) are drawn with: its geometry, the
        model switch."""
        return Variant(geometry=self.variant.geometry)


@dataclass(frozen=True, eq=False)
class Prepared:
    """What a backend builds a scene from (see the module docstring). ``skybox_constants``
    and ``face_skybox_constants``: the skybox's pipeline in the picture and in a dynamic
    map's faces; ``aov_constants``: each AOV model's (`AOV_MODELS`); ``passes``: the
    passes it was planned with (`vkenv.passes.PASSES`, or another list of them)."""

    scene: Scene
    float_output: bool
    everything: bool
    environment: HostEnvironment
    meshes: Mapping[tuple, Mesh]
    objects: tuple[PreparedObject, ...]
    tonemap: str  # the target's tone map (linear for float output)
    plan: Plan
    notes: tuple[str, ...]
    skybox_constants: ShaderConstants
    face_skybox_constants: ShaderConstants
    aov_constants: Mapping[str, ShaderConstants]
    traced: TracedObjects
    trace: TraceScene | None
    passes: tuple[Any, ...] = ()  # `vkenv.passes.base.Pass` records
    surfaces: bool = False  # the surfaces (G-buffer) are read back (`Renderer.surfaces`)
    display_tonemap: str = "none"  # the tone map 8-bit output takes (a float picture shown)

    trace_chunks: int = 1  # passes a traced picture's paths are drawn in (`trace_chunks`)

    @property
    def averaged(self) -> int:
        """The passes its picture is the mean of: render.accumulate times the traced
        paths' chunks (`vkenv.trace.trace_chunks`); 1 for a picture drawn once."""
        return self.scene.render.accumulate * self.trace_chunks

    @property
    def trace_counts(self) -> tuple[int, int, int]:
        """What traced programs read from the Frame block (frame.glsl's trace): the bounces,
        the paths a pass of an object that takes several, and 1 where rough lobes also draw
        by the environment's light (`ShaderConstants`' bounces, trace_samples and
        light_sampling, which pipelines are not specialised on); zeros where nothing
        traces."""
        traced = [self.objects[i].constants for i in self.traced.traced]
        if not traced:
            return (0, 0, 0)
        first = traced[0]
        return (first.bounces, max(c.trace_samples for c in traced), first.light_sampling)

    @property
    def from_surfaces(self) -> bool:
        """Traced paths start from the surfaces the raster saw, in a compute pass
        (`vkenv.passes.trace_surfaces`): rays are traced and render.trace_stage asks."""
        return self.trace is not None and self.scene.render.trace_stage == "compute"

    @property
    def lecture(self) -> bool:
        return self.scene.render.color == "lecture"

    @property
    def tonemap_code(self) -> int:
        return TONEMAP_CODES[self.tonemap]
