"""The pbr model's set 2 (shaders/glsl/material.glsl): each object's glTF textures, the
split-sum table and the environment's irradiance cube, made where an object uses the
model (`vkenv.pbr` computes the table and the cube on the host)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..formats import image_bytes, mip_levels
from ..models import SLOT_BINDINGS, TEXTURE_SLOTS
from ..pbr import IRRADIANCE_SIZE, TABLE_SIZE
from .base import Access, Item, Pass

if TYPE_CHECKING:
    from ..records import Prepared

# material.glsl's set 2, mirrored: bindings 0-3 the glTF metallic-roughness textures, 4 the
# split-sum table, 5 the irradiance; the slots other models bring follow from 6
# (shaders/glsl/models.glsl declares them, made from the same registry).
TABLE_BINDING, IRRADIANCE_BINDING = 4, 5
SLOTS = TEXTURE_SLOTS  # (slot, format), `vkenv.models`
SURFACE_BINDINGS = tuple((b, "sampler", ("frag",)) for b in range(len(SLOTS) + 2))
TABLE_FORMAT = IRRADIANCE_FORMAT = "rgba32f"


def maps_of(prepared: Prepared, i: int) -> dict[str, Any]:
    """The textures object ``i`` reads, by slot: its glTF material's where its material
    reads them (``maps``), else none."""
    p = prepared.objects[i]
    mesh = prepared.meshes[p.mesh_key]
    if not p.surface or not p.obj.material.maps or mesh.surface is None:
        return {}
    return mesh.surface.maps()


def textures(prepared: Prepared) -> dict[tuple[int, str], tuple[np.ndarray, str]]:
    """Every texture the frame holds, once: by (id of its texels, format)."""
    out = {}
    for i in range(len(prepared.objects)):
        for slot, fmt in SLOTS:
            tex = maps_of(prepared, i).get(slot)
            if tex is not None:
                out[(id(tex.texels), fmt)] = (tex.texels, fmt)
    return out


def texture_bytes(texels: np.ndarray, fmt: str) -> int:
    h, w = texels.shape[:2]
    return image_bytes(w, h, fmt, levels=mip_levels(max(w, h)))


@dataclass(frozen=True, eq=False)
class SurfaceMaps:
    """What the frame holds for set 2: its layout, one set an object (None for an object
    of another model), what every set reads (the white texture, the table, the irradiance
    cube: made once) and the glTF textures by `textures`' key."""

    set_layout: Any
    sets: tuple[Any, ...]
    shared: tuple[Any, Any, Any]  # white, table, irradiance
    textures: dict[tuple[int, str], Any]

    @property
    def images(self) -> list[Any]:
        """Every image the sets read."""
        return [t.image for t in (*self.shared, *self.textures.values())]


class SurfacesPass(Pass):
    """Upload the pbr objects' textures (with their mip chains), the split-sum table and
    the irradiance cube, and write one set 2 an object."""

    name = "surfaces"
    stage = "build"

    def kept(self, prepared: Prepared) -> bool:
        """Where an object is pbr, or everything is built (new materials may be pbr)."""
        return prepared.everything or any(p.surface for p in prepared.objects)

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (Access("surface-maps", "transfer-dst"),)

    def items(self, prepared: Prepared) -> list[Item]:
        if not self.kept(prepared):
            return [Item("pbr surfaces", False, "no object's material is pbr")]
        texs = textures(prepared)
        sizes = [texture_bytes(t, f) for t, f in texs.values()]
        table = image_bytes(TABLE_SIZE, TABLE_SIZE, TABLE_FORMAT)
        cube = image_bytes(IRRADIANCE_SIZE, IRRADIANCE_SIZE, IRRADIANCE_FORMAT, layers=6)
        staging = max([t.nbytes for t, _ in texs.values()] + [table, cube])
        return [
            Item(
                f"split-sum table {TABLE_SIZE}x{TABLE_SIZE}",
                True,
                "the GGX lobe's scale and bias by n.v and roughness (vkenv/pbr.py)",
                table,
            ),
            Item(
                f"irradiance cube {IRRADIANCE_SIZE}x{IRRADIANCE_SIZE}",
                True,
                "the environment's irradiance, summed on the host",
                cube,
            ),
            Item(
                f"glTF textures ({len(texs)})",
                bool(texs),
                "the pbr objects' base colour, metallic-roughness, normal and occlusion "
                "maps, with mip chains"
                if texs
                else "no pbr object has a textured glTF material",
                sum(sizes),
            ),
            Item("white texture", True, "the slots of a material without a map", 4),
            Item("texture staging", True, "host data copied over", staging, transient=True),
        ]

    def check(self, frame: Any) -> None:
        """Refuse, before anything is allocated, a texture past the device's image size."""
        from ..errors import GpuError

        limit = frame.ctx.limits.maxImageDimension2D
        for texels, _ in textures(frame.prepared).values():
            h, w = texels.shape[:2]
            if max(w, h) > limit:
                raise GpuError(
                    f"a {w}x{h} glTF texture exceeds the device's image size limit {limit}; "
                    "scale it down in the file"
                )

    def build(self, frame: Any) -> None:
        self._make(frame, None)

    def update(self, frame: Any) -> None:
        """New materials: the sets written again, the textures they now read uploaded and
        those none reads dropped; the table and the irradiance (the environment's, not
        the materials') kept."""
        old = frame.res.pop("surface-maps", None)
        if self.kept(frame.prepared):
            self._make(frame, old)
        elif old is not None:
            for obj in (*old.sets, *old.textures.values(), *old.shared):
                if obj is not None:
                    frame.drop(obj)

    def _make(self, frame: Any, old: SurfaceMaps | None) -> None:
        from ..gpu.pipelines import DescriptorSet
        from ..gpu.texture import Texture

        prepared, ctx = frame.prepared, frame.ctx
        shared = old.shared if old is not None else _shared(frame)
        blank, table, cube = shared
        wanted = textures(prepared)
        made: dict[tuple[int, str], Any] = {}
        for key, tex in (old.textures if old is not None else {}).items():
            if key in wanted:
                made[key] = tex
            else:
                frame.drop(tex)
        for d in old.sets if old is not None else ():
            if d is not None:
                frame.drop(d)
        for key, (texels, fmt) in wanted.items():
            if key not in made:
                made[key] = frame.own(
                    Texture(ctx, "gltf-texture", texels[None], fmt, mips=True, wrap=True)
                )
        sets = []
        for i, p in enumerate(prepared.objects):
            if not p.surface:
                sets.append(None)
                continue
            d = frame.own(DescriptorSet(ctx, f"surface-{i}", frame.surface_layout))
            maps = maps_of(prepared, i)
            for slot, fmt in SLOTS:
                tex = maps.get(slot)
                t = made[(id(tex.texels), fmt)] if tex is not None else blank
                d.write_image(SLOT_BINDINGS[slot], t.view, t.sampler)
            d.write_image(TABLE_BINDING, table.view, table.sampler)
            d.write_image(IRRADIANCE_BINDING, cube.view, cube.sampler)
            sets.append(d)
        frame.res["surface-maps"] = SurfaceMaps(frame.surface_layout, tuple(sets), shared, made)


def surface_inputs(frame: Any, i: int) -> dict[str, Any]:
    """What a pbr object's draws bind besides the others' (`MeshDraw` fields): its set 2,
    and on a mesh its second vertex buffer (uv, tangent); nothing for other models."""
    p = frame.prepared.objects[i]
    if not p.surface:
        return {}
    extra = {"material": frame.res["surface-maps"].sets[i]}
    if p.variant.surface_input:
        extra["surface"] = frame.surface(p.mesh_key)
    return extra


def _shared(frame: Any) -> tuple[Any, Any, Any]:
    """The white texture, the split-sum table and the environment's irradiance cube."""
    from ..gpu.texture import Texture
    from ..pbr import irradiance_cube, split_sum_table

    ctx = frame.ctx
    white = np.full((1, 1, 1, 4), 255, np.uint8)
    blank = frame.own(Texture(ctx, "white-texture", white, "rgba8"))
    table = frame.own(Texture(ctx, "split-sum", split_sum_table()[None], TABLE_FORMAT))
    faces = irradiance_cube(frame.prepared.environment.linear_faces())
    cube = frame.own(Texture(ctx, "irradiance", faces, IRRADIANCE_FORMAT))
    return blank, table, cube
