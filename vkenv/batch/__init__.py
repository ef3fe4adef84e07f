"""Batch renders and datasets (`vkenv batch`): a sweep of cameras, environments, materials
and shapes rendered into numbered frames (PNG, an EXR of the AOVs when asked, a depth
image and a mask when the ``[dataset]`` table asks), with a manifest a variant of every
frame's camera in the convention NeRF datasets use (``transforms.json``: intrinsics, and a
camera-to-world matrix with the camera looking down its -Z, +Y up). A sweep of several
variants puts each variant's frames and manifest in a folder of its own
(``variant_NNN/``), so a trainer pointed at one never mixes two, and ``variants.json``
says which is which.

The frames are rendered by workers — processes of a local pool, or Ray actors on a cluster
(`run` with a Ray address) — each with its own Vulkan device; they return each frame's
encoded files and the caller writes them, each frame's files as one `OutputSet`: a frame
is there whole or not at all. A second run into the same folder renders only the frames
that are missing (`pending`), and refuses a folder that holds another sweep's frames. The
manifests are written last, when every frame is there.

A sweep file (TOML; relative paths are relative to its folder)::

    scene = "scene.toml"              # the base scene (default: the shipped one)
    aovs = ["depth", "normal"]        # an EXR beside each frame (default: none)
    objects = ["sphere", "cube"]      # shapes for the scene's first object (default: its own)
    [cameras]
    orbit = 24                        # frames on an orbit about the camera's target ...
    elevations = [0.0, 30.0]          # ... at these elevations, in degrees (default [0])
    # list = [{ eye = [0, 1, 4], target = [0, 0, 0] }, ...]   # or cameras given one by one
    [[environments]]                  # each an [environment] table (default: the scene's)
    source = "sky"
    [[materials]]                     # each a material for every object (default: theirs)
    model = "mirror"
    kr = "gold"
    [dataset]                         # what a frame has beside its picture (default: none)
    depth = "png"                     # frame_NNNNN.depth.png, 16 bits ("npy": float32)
    depth_unit = 0.001                # scene units a stored step is
    mask = true                       # frame_NNNNN.mask.png, the objects' coverage
    # aabb_scale = 4                  # instant-ngp's (default: 1, or 128 with a sky)

The frames are every (environment, material, shape) variant times every camera, in that
order: frame ``i`` is ``frame_{i:05d}.png``.

Six concerns, a module each: `sweep` (the sweep file and its frames), `state` (which
sweep a folder holds, and what it lacks), `dataset` (the depth and mask files, instant-ngp's
box), `manifest` (transforms.json), `worker` (one
renderer rendering frames into encoded files) and `pools` (local processes or Ray actors).
"""

from __future__ import annotations

from .dataset import DatasetOptions
from .manifest import INDEX, MANIFEST, manifest, manifests
from .pools import default_workers, run
from .state import STATE, chunks, claim, pending
from .sweep import MAX_FRAMES, SWEEP_KEYS, Frame, Sweep, load_sweep, sweep_from_dict
from .worker import FrameRenderer, aov_exr

__all__ = [
    "INDEX",
    "MANIFEST",
    "MAX_FRAMES",
    "STATE",
    "SWEEP_KEYS",
    "DatasetOptions",
    "Frame",
    "FrameRenderer",
    "Sweep",
    "aov_exr",
    "chunks",
    "claim",
    "default_workers",
    "load_sweep",
    "manifest",
    "manifests",
    "pending",
    "run",
    "sweep_from_dict",
]
