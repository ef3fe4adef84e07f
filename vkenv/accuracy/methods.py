"""The rough-reflection methods the accuracy report measures: one registry record each.

A method is a material model at a swept parameter (the lecture's blur level, Monte Carlo
samples, prefilter samples): its record says how to make the material for a roughness, which
values to sweep, how the prefiltered map is made, and its colour in the plots. Adding a
method is one record here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..materials import Material


@dataclass(frozen=True)
class AccuracyMethod:
    """name : as ``vkenv accuracy --methods`` takes it.
    parameter : what its sweep varies, and ``values`` the default sweep (None: the
        caller's Monte Carlo or prefilter sample counts, by ``sweep``).
    material : the material objects get at (value, roughness).
    prefilter : the prefiltered map's mode (``fis`` or ``sun``), or None when unused.
    colour : its colour in the plots.
    """

    name: str
    parameter: str
    material: Callable[[float, float], Material]
    colour: str
    values: tuple[float, ...] | None = None
    sweep: str = ""
    prefilter: str | None = None


ACCURACY_METHODS: dict[str, AccuracyMethod] = {
    m.name: m
    for m in (
        AccuracyMethod(
            "lod",
            "level",
            lambda v, r: Material(model="lod", lod=v),
            "tab:blue",
            values=(3, 4, 5, 6, 7, 8),
        ),
        AccuracyMethod(
            "blend",
            "level",
            lambda v, r: Material(model="blend", lod=v, roughness=r),
            "tab:orange",
            values=(4, 5, 6, 7, 8),
        ),
        AccuracyMethod(
            "mc",
            "N",
            lambda v, r: Material(model="mc", roughness=r, samples=int(v), filtered=False),
            "tab:green",
            sweep="mc",
        ),
        AccuracyMethod(
            "mc-fis",
            "N",
            lambda v, r: Material(model="mc", roughness=r, samples=int(v), filtered=True),
            "tab:red",
            sweep="mc",
        ),
        AccuracyMethod(
            "prefiltered",
            "prefilter N",
            lambda v, r: Material(model="prefiltered", roughness=r),
            "tab:purple",
            sweep="prefilter",
            prefilter="fis",
        ),
        AccuracyMethod(
            "prefiltered-sun",
            "prefilter N",
            lambda v, r: Material(model="prefiltered", roughness=r),
            "tab:brown",
            sweep="prefilter",
            prefilter="sun",
        ),
    )
}
METHOD_NAMES = tuple(ACCURACY_METHODS)


@dataclass(frozen=True)
class Method:
    """One method at one parameter; ``material(roughness)`` is what objects are given."""

    name: str
    parameter: str
    value: float

    @property
    def spec(self) -> AccuracyMethod:
        return ACCURACY_METHODS[self.name]

    def material(self, roughness: float) -> Material:
        return self.spec.material(self.value, roughness)

    @property
    def label(self) -> str:
        return f"{self.name} {self.parameter}={self.value:g}"


def default_methods(
    names: tuple[str, ...] = METHOD_NAMES,
    mc_samples: tuple[int, ...] = (1, 4, 16, 64, 256, 1024),
    prefilter_samples: tuple[int, ...] = (32, 128, 512),
) -> list[Method]:
    """The lecture's fixed blur (levels 3-8) and blend (levels 4-8, weight = roughness), per
    pixel Monte Carlo with and without filtered importance sampling, and the prefiltered map
    at several prefilter sample counts."""
    sweeps = {"mc": mc_samples, "prefilter": prefilter_samples}
    out: list[Method] = []
    for name in names:
        if name not in ACCURACY_METHODS:
            raise ValueError(f"unknown method {name!r}; expected one of {METHOD_NAMES}")
        spec = ACCURACY_METHODS[name]
        values = spec.values if spec.values is not None else sweeps[spec.sweep]
        out += [Method(name, spec.parameter, v) for v in values]
    return out
