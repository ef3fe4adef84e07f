"""The scene schema, written once as field metadata on the scene's dataclasses.

Each field of `Camera`, `Environment`, `RenderSettings`, `SceneObject` and `Material`
carries a `Spec`: its kind, range or choices, help text and command-line flag. From it come
the validation of a TOML table or dict (`build`), the validation of a dataclass made in
Python code (`check_instance`, called by each class's ``__post_init__``), the command-line
flags (`vkenv.cli`) and the scene reference table in the README (`reference_table`).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .errors import SceneError

# The largest coordinate a scene may hold: its square (lengths, dot products) stays inside
# float32's range (3.4e38), which the GPU computes in. Scales and mesh coordinates share it.
MAX_COORDINATE = 1e18


@dataclass(frozen=True)
class Spec:
    """What one scene field may hold.

    kind : ``number``, ``integer``, ``bool``, ``choice``, ``vec3``, ``colour`` (a preset
        name or three numbers in [0, 1]), ``text``, ``source`` (a name or six file names)
        or ``table`` (a nested record, built by its own class).
    help : one line for ``--help`` and the README.
    lo, hi, lo_open : the range of numbers (``lo_open``: ``lo`` itself excluded).
    choices : the allowed values of a ``choice``, or a function returning them (a registry
        read when the field is checked, so that it stays the only list).
    inf_ok : a ``number`` may be +inf (else every number must be finite).
    none_ok : None is allowed (and means "the default of its kind").
    scalar_ok : a ``vec3`` may be given as one number for all three components.
    flag : the command-line flag that overrides it, if any; a ``bool`` whose default is
        True gets a ``--no-...`` flag that sets it False.
    """

    kind: str
    help: str
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    inf_ok: bool = False
    choices: tuple | Callable[[], tuple] | None = None
    none_ok: bool = False
    scalar_ok: bool = False
    flag: str | None = None

    def allowed(self) -> tuple:
        c = self.choices
        return tuple(c() if callable(c) else c or ())

    def range_text(self) -> str:
        if self.kind == "choice":
            return ", ".join(map(str, self.allowed()))
        if self.kind in ("number", "integer"):
            lo = "(" if self.lo_open else "["
            fmt = "{:g}" if self.kind == "number" else "{:.0f}"
            hi = "inf" if self.hi == math.inf else fmt.format(self.hi)
            return f"{lo}{fmt.format(self.lo)}, {hi}]"
        return {
            "bool": "true, false",
            "vec3": "[x, y, z]"
            + (" or one number" if self.scalar_ok else "")
            + f" in [{max(self.lo, -MAX_COORDINATE):g}, {min(self.hi, MAX_COORDINATE):g}]",
            "colour": "preset name or [r, g, b] in [0, 1]",
            "text": "file name",
            "source": "name, file, '{face}' pattern or 6 files",
            "table": "table, or a Kr preset name",
        }[self.kind]


def spec_field(default: Any, spec: Spec) -> Any:
    """A dataclass field with its `Spec` in the metadata."""
    return dataclasses.field(default=default, metadata={"spec": spec})


def specs(cls: type) -> dict[str, Spec]:
    """The specs of ``cls``'s fields, in field order (fields without one are internal)."""
    return {f.name: f.metadata["spec"] for f in dataclasses.fields(cls) if "spec" in f.metadata}


class Where:
    """The place errors are reported at: ``origin: where.key: message``."""

    def __init__(self, origin: str, where: str):
        self.origin, self.where = origin, where

    def name(self, key: str | None) -> str:
        if not key:
            return self.where or "scene"
        return f"{self.where}.{key}" if self.where else key

    def fail(self, msg: str, key: str | None = None) -> None:
        raise SceneError(f"{self.origin}: {self.name(key)}: {msg}")

    def child(self, key: str) -> Where:
        return Where(self.origin, self.name(key))


def _hint(value: Any, allowed: tuple) -> str:
    near = difflib.get_close_matches(str(value), [str(a) for a in allowed], n=1)
    return f" (did you mean {near[0]!r}?)" if near else ""


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(spec: Spec, v: Any, at: Where, key: str) -> float:
    if not _is_number(v):
        at.fail(f"must be a number, got {v!r}", key)
    if math.isnan(v) or (math.isinf(v) and not (v == math.inf and spec.inf_ok)):
        at.fail(f"must be a finite number in {spec.range_text()}, got {v!r}", key)
    if v < spec.lo or v > spec.hi or (spec.lo_open and v == spec.lo):
        at.fail(f"must be in {spec.range_text()}, got {v!r}", key)
    return float(v)


def _integer(spec: Spec, v: Any, at: Where, key: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        at.fail(f"must be an integer, got {v!r}", key)
    if not spec.lo <= v <= spec.hi:
        at.fail(f"must be in {spec.range_text()}, got {v}", key)
    return v


def _vec3(spec: Spec, v: Any, at: Where, key: str) -> tuple[float, float, float]:
    if spec.scalar_ok and _is_number(v):
        v = (v, v, v)
    if not isinstance(v, (list, tuple)) or len(v) != 3 or not all(map(_is_number, v)):
        at.fail(f"must be a list of 3 numbers, got {v!r}", key)
    if not all(math.isfinite(x) for x in v):
        at.fail(f"must be finite, got {v!r}", key)
    lo, hi = max(spec.lo, -MAX_COORDINATE), min(spec.hi, MAX_COORDINATE)
    if spec.kind == "vec3" and not all(lo <= x <= hi for x in v):
        at.fail(f"components must be in [{lo:g}, {hi:g}], got {list(v)}", key)
    return tuple(float(x) for x in v)


def _colour(spec: Spec, v: Any, at: Where, key: str) -> tuple[float, float, float]:
    presets = spec.choices() if callable(spec.choices) else spec.choices
    if isinstance(v, str):
        names = tuple(presets)
        if v not in presets:
            at.fail(f"must be one of {', '.join(names)}, got {v!r}{_hint(v, names)}", key)
        return tuple(presets[v])
    rgb = _vec3(spec, v, at, key)
    if not all(0.0 <= c <= 1.0 for c in rgb):
        at.fail(f"components must be in [0, 1], got {list(rgb)}", key)
    return rgb


def _source(spec: Spec, v: Any, at: Where, key: str) -> str | tuple[str, ...]:
    if hasattr(v, "__array__") and not isinstance(v, (str, list, tuple)):
        at.fail(
            "an array is not a file name: pass it as Renderer(scene, environment=array) "
            "or vkenv.render(scene, environment=array)",
            key,
        )
    if isinstance(v, (list, tuple)):
        if len(v) != 6 or not all(isinstance(s, str) and s for s in v):
            at.fail("a list of faces must hold 6 file names (+X, -X, +Y, -Y, +Z, -Z)", key)
        return tuple(v)
    if not isinstance(v, str) or not v:
        at.fail(f"must be a name, a file, or a list of 6 face files, got {v!r}", key)
    return v


def check_value(spec: Spec, v: Any, at: Where, key: str) -> Any:
    """``v`` checked against ``spec`` and normalised (tuples, floats); errors name the
    field."""
    if v is None and spec.none_ok:
        return None
    kind = spec.kind
    if kind == "number":
        return _number(spec, v, at, key)
    if kind == "integer":
        return _integer(spec, v, at, key)
    if kind == "bool":
        if not isinstance(v, bool):
            at.fail(f"must be true or false, got {v!r}", key)
        return v
    if kind == "choice":
        allowed = spec.allowed()
        if isinstance(v, bool) or v not in allowed:
            at.fail(
                f"must be one of {', '.join(map(str, allowed))}, got {v!r}{_hint(v, allowed)}",
                key,
            )
        return v
    if kind == "vec3":
        return _vec3(spec, v, at, key)
    if kind == "colour":
        return _colour(spec, v, at, key)
    if kind == "text":
        if not isinstance(v, str) or not v:
            at.fail(f"must be a file name, got {v!r}", key)
        return v
    if kind == "source":
        return _source(spec, v, at, key)
    raise AssertionError(f"unknown spec kind {kind!r}")


def table(data: Any, at: Where, allowed: tuple[str, ...]) -> dict:
    """``data`` as a table whose keys are all in ``allowed``."""
    if not isinstance(data, dict):
        at.fail(f"must be a table, got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            at.fail(f"unknown key {key!r}{_hint(key, allowed)}; allowed: {', '.join(allowed)}")
    return data


def build(
    cls: type,
    data: Any,
    at: Where,
    nested: dict[str, Callable[[Any, Where], Any]] | None = None,
) -> Any:
    """An instance of ``cls`` from a table: every key checked against its field's spec
    (``nested`` builds sub-tables), missing keys take the field's default."""
    nested = nested or {}
    fields = specs(cls)
    data = table(data, at, tuple(fields))
    values = {}
    for key, v in data.items():
        values[key] = (
            nested[key](v, at.child(key)) if key in nested else check_value(fields[key], v, at, key)
        )
    cls.cross_check(values, at)
    return cls(**values)


def check_instance(obj: Any) -> None:
    """Validate (and normalise) a dataclass made in code as strictly as a table: for
    ``__post_init__`` of frozen scene classes."""
    at = Where(type(obj).__name__, "")
    for key, spec in specs(type(obj)).items():
        value = getattr(obj, key)
        if dataclasses.is_dataclass(value):
            continue  # nested records validated themselves
        object.__setattr__(obj, key, check_value(spec, value, at, key))
    type(obj).cross_check({k: getattr(obj, k) for k in specs(type(obj))}, at)


def reference_table(sections: dict[str, type]) -> str:
    """The Markdown reference of every scene field: section, key, allowed values, default,
    command-line flag and help."""
    rows = ["| key | allowed | default | flag | meaning |", "|---|---|---|---|---|"]
    for section, cls in sections.items():
        defaults = {f.name: f for f in dataclasses.fields(cls)}
        for key, spec in specs(cls).items():
            f = defaults[key]
            d = f.default
            default = "none" if d is None else f"`{_toml(d)}`"
            if d is dataclasses.MISSING:
                default = ""
            flag = f"`{flag_name(spec, f.default)}`" if spec.flag else ""
            rows.append(
                f"| `{section}.{key}` | {spec.range_text()} | {default} | {flag} | {spec.help} |"
            )
    return "\n".join(rows) + "\n"


def flag_name(spec: Spec, default: Any) -> str:
    """The command-line flag of a field: ``--no-x`` for a bool that defaults to True."""
    if spec.kind == "bool" and default is True:
        return f"--no-{spec.flag.removeprefix('--')}"
    return spec.flag


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, tuple):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)
