"""The passes a frame can hold (`vkenv.passes.base.Pass`), in the order they are listed
in a plan. A new pass is a class in this package and its entry here: its items join the
plan, and `vkenv.passes.base.order` places it by what it reads and writes."""

from __future__ import annotations

from .accumulate import AccumulatePass
from .base import Item, Pass, order
from .blocks import FrameBlocksPass
from .environment import EnvironmentPass, LightListPass, PrefilterPass
from .gbuffer import GBufferPass, SurfacesReadPass
from .probes import ProbePass
from .scene import AovPass, ObjectsPass, ReadbackPass, SkyboxPass
from .surfaces import SurfacesPass
from .trace import LightTablePass, TracePass
from .trace_surfaces import TraceSurfacesPass

PASSES: tuple[Pass, ...] = (
    EnvironmentPass(),
    PrefilterPass(),
    LightListPass(),
    ProbePass(),
    LightTablePass(),
    TracePass(),
    SurfacesPass(),
    FrameBlocksPass(),
    GBufferPass(),
    TraceSurfacesPass(),
    ObjectsPass(),
    SkyboxPass(),
    SurfacesReadPass(),
    ReadbackPass(),
    AccumulatePass(),
)
BY_NAME = {p.name: p for p in PASSES}

__all__ = ["BY_NAME", "PASSES", "AovPass", "Item", "Pass", "order"]
