"""Reflection techniques: where an object's reflected light comes from, apart from how its
material's lobe reads that light (`vkenv.models`). Each object gets the first technique
of the registry that applies to it. A new technique is a record here (what it reads, when
it applies, whether its lookups are box-projected, the shader variant's shading it needs,
if any: `vkenv.variants`), the pass that makes what it reads where that is new
(`vkenv.passes`), and its shader code where it has its own shading."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from .scene import Scene


@dataclass(frozen=True)
class Technique:
    """name : `PreparedObject.technique`.
    summary : one line for the plan and the docs.
    reads : the frame resources its lookups read (`vkenv.passes.base.RESOURCES`).
    applies : whether it serves object ``i`` of ``scene``, given the objects chosen for
        the techniques that choose (``chosen``: "dynamic", the objects that have a
        dynamic map; "traced", those that trace their rays).
    boxed : whether its lookups may be box-projected in ``scene`` (box_project is
        compiled into the shaders only where some technique's are).
    shading : the shader variant's way of computing light it draws with
        (`vkenv.variants.AXES`), or "" to leave it to the material's model."""

    name: str
    summary: str
    reads: tuple[str, ...]
    applies: Callable[[Scene, int, Mapping[str, tuple[int, ...]]], bool]
    boxed: Callable[[Scene], bool]
    shading: str = ""


def _environment_box(scene: Scene) -> bool:
    return scene.environment.box is not None


def _probe_box(scene: Scene) -> bool:
    from .probing import probe_box_kind

    return probe_box_kind(scene) is not None


_DISTANT = ("environment", "prefiltered", "light-list")

TECHNIQUES: dict[str, Technique] = {
    t.name: t
    for t in (
        Technique(
            "traced",
            "rays traced through the scene's triangles and spheres (render.reflections = "
            "traced), the environment where they meet nothing",
            ("scene-rays", "environment"),
            lambda scene, i, chosen: i in chosen["traced"],
            _environment_box,
            shading="traced",
        ),
        Technique(
            "dynamic",
            "its own dynamic cube map of the scene, captured at its centre (render.bounces)",
            ("probe-maps",),
            lambda scene, i, chosen: i in chosen["dynamic"],
            _probe_box,
        ),
        Technique(
            "box",
            "the environment box-projected: a local environment (environment.box_min/max)",
            _DISTANT,
            lambda scene, i, chosen: scene.environment.box is not None,
            _environment_box,
        ),
        Technique(
            "environment",
            "the distant environment (the lecture's)",
            _DISTANT,
            lambda scene, i, chosen: True,
            lambda scene: False,
        ),
    )
}


def technique_of(scene: Scene, i: int, chosen: Mapping[str, tuple[int, ...]]) -> str:
    """The technique object ``i`` reflects by: the first that applies (``chosen``: see
    `Technique.applies`)."""
    return next(t.name for t in TECHNIQUES.values() if t.applies(scene, i, chosen))


def box_projected(scene: Scene, used: tuple[str, ...]) -> bool:
    """Whether any lookup of the scene is box-projected: the environment's (which the
    first round of dynamic maps reads too), or one of the techniques ``used`` that
    projects its own."""
    return _environment_box(scene) or any(TECHNIQUES[t].boxed(scene) for t in set(used))
