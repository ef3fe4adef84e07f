"""What the frame graph derives from the uses passes declare, on the device: the host
buffers it allocates from their descriptions (`allocate`), and the uses it brings the
images and buffers a pass reads to before the pass runs (`entering`; the barriers are
`vkenv.gpu.sync`'s). The frame (`vkenv.framegraph.Frame`) calls both."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .passes import Pass
from .passes.resources import RESOURCES, images_of

# The frame graph's uses of an image a pass reads (`vkenv.passes.base.USES`), as the
# executor names them (`vkenv.gpu.sync.STATES`); the picture's attachments are the render
# passes' to move.
IMAGE_USES = {
    "sampled": "sampled",
    "history": "sampled",
    "transfer-src": "transfer-src",
}
ATTACHMENTS = ("colour", "depth")
# A buffer's device uses as the executor names them (the host's writes need no barrier: a
# submission makes them visible; its reads are the reading pass's own records).
BUFFER_STATES = {
    "transfer-dst": "transfer-write",
    "storage-write": "storage-write",
    "storage-read": "storage-read",
    "history": "storage-read",
}
# A buffer's usage, from the uses declared of it.
BUFFER_USES = {"uniform": {"uniform"}, "storage": {"storage-read", "storage-write"}}
# An image's usage, from the uses declared of it (and its description's ``also``).
IMAGE_USAGE = {
    "sampled": "sampled",
    "history": "sampled",
    "storage-read": "storage",
    "storage-write": "storage",
    "transfer-src": "transfer-src",
    "transfer-dst": "transfer-dst",
}


def allocate(frame: Any, p: Pass, images: bool = True) -> None:
    """What the graph makes for pass ``p`` from the plan's descriptions: the picture's
    target where ``p`` draws into it first (`allocate_target`), the images it writes that
    the graph makes (`allocate_images`), and the host buffers it writes
    (`Description.host`),
    allocated here at their described size, their usage the uses the frame's passes
    declare of them; made anew where new materials need more (once no frame reads
    the old). ``images``: False for new materials (a pass that remakes an image then
    makes its own)."""
    from .gpu.resources import Buffer

    allocate_target(frame, p)
    if images:
        allocate_images(frame, p)
    for a in p.uses(frame.prepared):
        want = RESOURCES[a.resource].describe(frame.prepared)
        if not (a.writes and want is not None and want.host):
            continue
        held = frame.res.peek(a.resource)
        if held is not None and held.size >= want.bytes:
            continue
        if held is not None:
            frame.ctx.wait_idle()
            frame.drop(held)
        declared = _declared(frame, a.resource)
        usage = tuple(k for k, uses in BUFFER_USES.items() if declared & uses) or ("storage",)
        frame.res[a.resource] = frame.own(
            Buffer(frame.ctx, a.resource, want.bytes, usage, host=True)
        )


def _declared(frame: Any, name: str) -> set[str]:
    """Every use the frame's passes declare of resource ``name``."""
    prepared = frame.prepared
    return {a.use for q in frame.passes for a in q.uses(prepared) if a.resource == name}


def allocate_images(frame: Any, p: Pass) -> None:
    """The images pass ``p`` writes whose description says the graph makes them
    (`Description.graph`), where none is held: one image of the described format, size,
    levels and layers (six: a cube), its usage from the uses the frame's passes declare
    of it; ``p`` fills it."""
    from .gpu.resources import Image

    for a in p.uses(frame.prepared):
        want = RESOURCES[a.resource].describe(frame.prepared)
        if not (a.writes and want is not None and want.graph):
            continue
        if frame.res.peek(a.resource) is not None:
            continue
        declared = _declared(frame, a.resource)
        usage = tuple(
            sorted({IMAGE_USAGE[u] for u in declared if u in IMAGE_USAGE} | set(want.also))
        )
        image = Image(frame.ctx, a.resource, want.width, want.height, want.format, usage,
                      layers=want.layers, levels=want.levels, cube=want.layers == 6,
                      samples=want.samples)  # fmt: skip
        frame.res[a.resource] = frame.own(image)


def allocate_target(frame: Any, p: Pass) -> None:
    """The picture's target, where pass ``p`` is the first to draw into it: made from the
    plan's description of ``colour`` (size, format, samples), with a depth buffer where
    ``depth`` is described (`vkenv.passes.resources`)."""
    from .gpu.target import RenderTarget

    draws = {a.resource for a in p.uses(frame.prepared) if a.use in ("colour", "depth")}
    if "colour" not in draws or frame.res.peek("colour") is not None:
        return
    want = RESOURCES["colour"].describe(frame.prepared)
    depth = RESOURCES["depth"].describe(frame.prepared) is not None
    target = frame.own(RenderTarget(frame.ctx, want.width, want.height, want.format,
                                    want.samples, depth=depth))  # fmt: skip
    frame.res["colour"] = target
    if depth:
        frame.res["depth"] = target.depth


def entering(frame: Any, p: Pass, passes: Sequence[Pass] = ()) -> list[Any]:
    """The uses the graph records as pass ``p`` of the frame's ``passes`` begins: each
    image it reads and does not write (what it writes, it uses as its own records say) in
    the use it declared, whatever use the pass before left it in (`vkenv.gpu.sync`
    records the barrier, none where it is in that use already); attachments are the
    render passes'. And each buffer it reads (`buffer_entering`)."""
    from .gpu.frame import UseRecord

    accesses = p.uses(frame.prepared)
    written = {a.resource for a in accesses if a.writes}
    out = []
    for a in accesses:
        use = IMAGE_USES.get(a.use)
        if use is None or a.resource in written or a.resource in ATTACHMENTS:
            continue
        held = frame.res.peek(a.resource)
        if held is not None:
            out += [UseRecord(image, use) for image in images_of(held)]
    return out + buffer_entering(frame, p, passes)


def buffer_entering(frame: Any, p: Pass, passes: Sequence[Pass]) -> list[Any]:
    """The barriers before pass ``p`` on each buffer it reads that a pass of ``passes``
    (the frame's, in order) writes on the device: from the last such write before ``p``,
    or, where ``p`` reads it as ``history``, from the last write of the frame before
    (``p``'s own, or a later pass's); to ``p``'s read (its write too, where it writes the
    buffer after reading it)."""
    from .gpu.frame import BufferUseRecord

    prepared = frame.prepared
    accesses = p.uses(prepared)
    mine = {a.resource: a.use for a in accesses if a.writes}
    order = list(passes)
    k = order.index(p) if p in order else len(order)
    out = []
    for a in accesses:
        if not a.reads or a.use not in BUFFER_STATES:
            continue
        # what the frame before left: the last write of the whole frame
        earlier = order if a.use == "history" else order[:k]
        last = None
        for q in earlier:
            for b in q.uses(prepared):
                if b.resource == a.resource and b.writes and b.use in BUFFER_STATES:
                    last = b.use
        held = frame.res.peek(a.resource)
        if last is None or held is None or not hasattr(held, "size"):
            continue
        buf = getattr(held, "buffer", held)
        after = BUFFER_STATES[mine[a.resource]] if a.resource in mine else BUFFER_STATES[a.use]
        out.append(BufferUseRecord(buf, BUFFER_STATES[last], after))
    return out
