"""A pass: one step of building or drawing a frame, as an object that says how it uses
each resource (`Access`: the resource and its use, sampled, storage, an attachment, a
copy...), whether the scene keeps it, what it costs (its plan items) and what it records.

The frame graph is the kept passes in an order their declared uses allow (`order`: a pass
comes after every kept pass that writes what it reads), less those whose outputs nothing
reads (`cull`). The plan's items are the passes' items, one list, so what `vkenv plan`
prints is what the renderer builds. A pass reaches its resources only through the frame's
`Resources`, which refuses one it did not declare (`UndeclaredAccessError`); the device side
(`vkenv.gpu.sync`) derives image layouts and barriers from consecutive uses.

Passes are pure here: their ``build`` and ``records`` take the renderer's `Frame`
(`vkenv.framegraph`), which holds the device, and import the GPU layer only when called, so
``import vkenv`` and `vkenv plan` need no Vulkan loader.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..records import Item
from .resources import RESOURCES, SINKS, check_described

if TYPE_CHECKING:
    from ..records import Prepared


@dataclass(frozen=True)
class Use:
    """How a pass uses a resource: whether the use reads it, writes it, and in words."""

    name: str
    reads: bool
    writes: bool
    what: str


USES: dict[str, Use] = {
    u.name: u
    for u in (
        Use("sampled", True, False, "read through a sampler"),
        Use("storage-read", True, False, "read by a shader as a storage buffer or image"),
        Use("storage-write", False, True, "written by a shader as a storage buffer or image"),
        Use("uniform", True, False, "read by a shader as a uniform block"),
        Use("host-write", False, True, "written by the host through its mapping"),
        Use("colour", False, True, "drawn into as a colour attachment"),
        Use("depth", True, True, "a depth attachment, tested and written"),
        Use("depth-test", True, False, "a depth attachment, tested only"),
        Use("transfer-src", True, False, "copied or blitted from"),
        Use("transfer-dst", False, True, "uploaded, copied or blitted into"),
        Use("build", False, True, "built on the device (acceleration structures, a BVH)"),
        Use("host-read", True, False, "read by the host (what a pass left there)"),
        Use("history", True, False, "read as the previous frame left it"),
    )
}


@dataclass(frozen=True)
class Access:
    """A pass's declared use of one resource of `RESOURCES`."""

    resource: str
    use: str

    def __post_init__(self) -> None:
        if self.use not in USES:
            raise ValueError(f"{self.resource!r}: unknown use {self.use!r} (one of {list(USES)})")

    @property
    def reads(self) -> bool:
        return USES[self.use].reads

    @property
    def writes(self) -> bool:
        return USES[self.use].writes


def uses(use: str, *resources: str) -> tuple[Access, ...]:
    """``resources``, each used as ``use``."""
    return tuple(Access(r, use) for r in resources)


class UndeclaredAccessError(RuntimeError):
    """A pass reached a resource it did not declare (or wrote one it declared read-only)."""


class Pass:
    """One pass. ``stage`` is "build" (run once when the renderer is made, and again
    where new materials need it: `update`) or "frame" (recorded, submitted every frame).
    A "frame" pass that ``draws`` contributes draws to the render pass of its target;
    consecutive drawing passes share one render pass."""

    name = ""
    stage = "frame"
    draws = False

    def kept(self, prepared: Prepared) -> bool:
        """Whether the scene needs this pass (its items say why, either way)."""
        return True

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        """Each resource it reads or writes, with its use (`USES`)."""
        return ()

    def reads(self, prepared: Prepared) -> tuple[str, ...]:
        """The resources it reads, in the order declared (`uses`)."""
        return tuple(dict.fromkeys(a.resource for a in self.uses(prepared) if a.reads))

    def writes(self, prepared: Prepared) -> tuple[str, ...]:
        """The resources it writes, in the order declared (`uses`)."""
        return tuple(dict.fromkeys(a.resource for a in self.uses(prepared) if a.writes))

    def items(self, prepared: Prepared) -> list[Item]:
        """Its lines of the plan: what it makes, or why it is left out."""
        raise NotImplementedError(f"pass {self.name!r} lists no plan items")

    def check(self, frame: Any) -> None:
        """Refuse, before anything is allocated, what the device cannot do."""

    def build(self, frame: Any) -> None:
        """Make its resources on the device (into ``frame.res``, as it declared)."""

    def update(self, frame: Any) -> None:
        """The scene's materials changed (``frame.prepared`` is the new record): remake
        what depends on them."""

    def records(self, frame: Any) -> list[Any]:
        """Its pass records (`vkenv.gpu.frame`), for a "frame" pass that does not draw."""
        return []

    def draw_list(self, frame: Any) -> list[Any]:
        """Its draws, for a drawing pass."""
        return []

    def per_frame(self, frame: Any, camera: Any, turn: Any) -> None:
        """Write what changes with the camera (uniform blocks) before a frame is submitted."""

    def clear(self, prepared: Prepared) -> tuple[float, ...] | None:
        """The colour a drawing pass that opens the render pass clears its target to."""
        return None

    def work(self, frame: Any) -> int:
        """Environment samples a pixel of a drawing pass takes at most (its frame is
        drawn in bands of rows, so that no submission outlasts `vkenv.budget.SUBMIT_WORK`)."""
        return 1

    def __repr__(self) -> str:
        return f"<pass {self.name}>"


def order(passes: Sequence[Pass], prepared: Prepared) -> list[Pass]:
    """``passes`` ordered so each comes after every other that writes what it reads (a
    pass that reads what it writes itself, as the skybox reads depth, is not held back
    by that); among those free to go, the given order. A resource nobody names is a bug,
    and so is a cycle."""
    reads = {p.name: set(p.reads(prepared)) for p in passes}
    writes = {p.name: set(p.writes(prepared)) for p in passes}
    for p in passes:
        unknown = (reads[p.name] | writes[p.name]) - set(RESOURCES)
        if unknown:
            raise ValueError(f"pass {p.name!r} names unknown resources {sorted(unknown)}")
    after = {
        p.name: {q.name for q in passes if q is not p and writes[q.name] & reads[p.name]}
        for p in passes
    }
    done: list[Pass] = []
    left = list(passes)
    while left:
        ready = next((p for p in left if after[p.name] <= {d.name for d in done}), None)
        if ready is None:
            raise ValueError(f"the passes {[p.name for p in left]} wait on each other")
        done.append(ready)
        left.remove(ready)
    return done


def cull(passes: Sequence[Pass], prepared: Prepared) -> tuple[list[Pass], list[Pass]]:
    """(kept, culled) of ``passes`` (in `order`): walking back from the last, a pass is
    kept where it writes what leaves the frame (`SINKS`) or what a kept pass after it
    reads; the others' work would reach nothing."""
    needed = set(SINKS)
    kept: list[Pass] = []
    culled: list[Pass] = []
    for p in reversed(passes):
        if needed & set(p.writes(prepared)):
            kept.append(p)
            needed |= set(p.reads(prepared))
        else:
            culled.append(p)
    return kept[::-1], culled[::-1]


class Resources:
    """The frame's resources by name, reached only by the pass running (`running`) and
    only as it declared (`Pass.uses`): a read needs any declared use, a write (setting or
    removing one) a writing use; anything else raises `UndeclaredAccessError` naming the pass
    and the resource. With ``check`` (a frame being built), what a pass sets is checked
    against the plan's description (`check_described`). `peek` reads outside any pass
    (the renderer's inspection). Not thread-safe: the frame's lock covers it."""

    def __init__(self) -> None:
        self._held: dict[str, Any] = {}
        self._running: tuple[Pass, dict[str, set[str]], Prepared, bool] | None = None
        # each pass's declarations for the prepared record they were made from (a pass
        # runs every frame: its uses are read once a record)
        self._declared: dict[Pass, tuple[Prepared, dict[str, set[str]]]] = {}

    def _declarations(self, p: Pass, prepared: Prepared) -> dict[str, set[str]]:
        held = self._declared.get(p)
        if held is None or held[0] is not prepared:
            declared: dict[str, set[str]] = {}
            for a in p.uses(prepared):
                declared.setdefault(a.resource, set()).add(a.use)
            held = self._declared[p] = (prepared, declared)
        return held[1]

    @contextmanager
    def running(self, p: Pass, prepared: Prepared, check: bool = False) -> Iterator[None]:
        """While ``p`` runs (builds, updates, records, writes its blocks)."""
        declared = self._declarations(p, prepared)
        outer, self._running = self._running, (p, declared, prepared, check)
        try:
            yield
        finally:
            self._running = outer

    def _check(self, name: str, write: bool) -> None:
        if name not in RESOURCES:
            raise KeyError(f"no resource {name!r} (one of {sorted(RESOURCES)})")
        if self._running is None:
            raise UndeclaredAccessError(f"{name!r} reached outside any pass")
        p, declared, _, _ = self._running
        got = declared.get(name)
        if not got:
            raise UndeclaredAccessError(
                f"pass {p.name!r} reached {name!r}, which it does not declare (it declares "
                f"{', '.join(sorted(declared)) or 'nothing'})"
            )
        if write and not any(USES[u].writes for u in got):
            raise UndeclaredAccessError(
                f"pass {p.name!r} writes {name!r}, which it declares only as "
                f"{', '.join(sorted(got))}"
            )

    def __getitem__(self, name: str) -> Any:
        self._check(name, False)
        return self._held[name]

    def get(self, name: str, default: Any = None) -> Any:
        self._check(name, False)
        return self._held.get(name, default)

    def __setitem__(self, name: str, obj: Any) -> None:
        self._check(name, True)
        assert self._running is not None
        p, _, prepared, check = self._running
        if check:
            check_described(p.name, name, obj, prepared)
        self._held[name] = obj

    def pop(self, name: str, default: Any = None) -> Any:
        self._check(name, True)
        return self._held.pop(name, default)

    def peek(self, name: str) -> Any:
        """Resource ``name`` (None where no pass made it), read outside the passes."""
        if name not in RESOURCES:
            raise KeyError(f"no resource {name!r}")
        return self._held.get(name)

    def redeclare(self) -> None:
        """Forget the passes' declarations (a new prepared record: new materials)."""
        self._declared.clear()
