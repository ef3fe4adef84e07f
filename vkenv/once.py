"""One render of one scene, on a device shared by the whole process (`render`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .renderer import Renderer
from .scene import Scene


def render(scene: Scene, **options: Any) -> np.ndarray:
    """Render ``scene`` once and return the pixels (see `Renderer.render`; ``options`` are
    `Renderer`'s).

    Calls without a ``context`` share one device per (``device``, ``validation``) for the
    whole process (`vkenv.gpu.shared_context`, closed at exit), so repeated renders do not
    grow memory. Under validation, any message the layer reports raises `ValidationError`
    with the messages (and the pixels in its ``result``).
    """
    from .errors import ValidationError
    from .gpu import shared_context

    ctx = options.pop("context", None)
    if ctx is None:
        ctx = shared_context(options.pop("device", None), options.pop("validation", None))
    start = len(ctx.messages)
    with Renderer(scene, context=ctx, **options) as r:
        pixels = r.render()
    new = ctx.messages[start:]
    if new:
        del ctx.messages[start:]
        raise ValidationError(new, pixels)
    return pixels
