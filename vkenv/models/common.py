"""The field every model reads besides which model it is (`vkenv.models`): Kr, the
reflectance multiplying what it reflects, a metal preset or linear RGB. The presets are
normal-incidence reflectances (F0) in linear RGB from N. Hoffman, "Physics and Math of
Shading", SIGGRAPH 2015 course *Physically Based Shading in Theory and Practice*, the table
also printed as Table 9.2 of *Real-Time Rendering*, 4th ed.; ``mirror`` is the lecture's
ideal reflector."""

from __future__ import annotations

from ..schema import Spec
from .base import Field

KR_PRESETS: dict[str, tuple[float, float, float]] = {
    "mirror": (1.0, 1.0, 1.0),
    "gold": (1.000, 0.782, 0.344),
    "silver": (0.972, 0.960, 0.915),
    "copper": (0.955, 0.638, 0.538),
    "aluminium": (0.913, 0.922, 0.924),
    "chrome": (0.549, 0.556, 0.554),
    "iron": (0.562, 0.565, 0.578),
    "titanium": (0.542, 0.497, 0.449),
    "nickel": (0.660, 0.609, 0.526),
    "platinum": (0.673, 0.637, 0.585),
    "brass": (0.910, 0.778, 0.423),
    "zinc": (0.664, 0.824, 0.850),
}


def presets() -> dict[str, tuple[float, float, float]]:
    return KR_PRESETS


FIELDS = (
    Field(
        "kr",
        KR_PRESETS["mirror"],
        Spec(
            "colour", "reflectance Kr: a metal preset or linear RGB", choices=presets, flag="--kr"
        ),
    ),
)
