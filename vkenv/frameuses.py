"""What the frame graph derives from the uses passes declare, on the device: the host
buffers it allocates from their descriptions (`allocate`), and the uses it brings the
images a pass reads to before the pass runs (`entering`; the barriers are
`vkenv.gpu.sync`'s). The frame (`vkenv.framegraph.Frame`) calls both."""

from __future__ import annotations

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
# A buffer's usage, from the uses declared of it.
BUFFER_USES = {"uniform": {"uniform"}, "storage": {"storage-read", "storage-write"}}


def allocate(frame: Any, p: Pass) -> None:
    """What the graph makes for pass ``p`` from the plan's descriptions: the picture's
    target where ``p`` draws into it first (`allocate_target`), and the host buffers it
    writes (`Description.host`),
    allocated here at their described size, their usage the uses the frame's passes
    declare of them; made anew where new materials need more (once no frame reads
    the old)."""
    from .gpu.resources import Buffer

    allocate_target(frame, p)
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
        declared = {u.use for q in frame.passes for u in q.uses(frame.prepared)
                    if u.resource == a.resource}  # fmt: skip
        usage = tuple(k for k, uses in BUFFER_USES.items() if declared & uses) or ("storage",)
        frame.res[a.resource] = frame.own(
            Buffer(frame.ctx, a.resource, want.bytes, usage, host=True)
        )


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


def entering(frame: Any, p: Pass) -> list[Any]:
    """The uses the graph records as pass ``p`` begins: each image it reads and does
    not write (what it writes, it uses as its own records say) in the use it declared,
    whatever use the pass before left it in (`vkenv.gpu.sync` records the barrier,
    none where it is in that use already). Attachments are the render passes'."""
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
    return out
