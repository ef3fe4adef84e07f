"""The memory budget: every input that can make vkenv allocate a lot (a procedural sky's
face size, an equirect or face image's pixels, a mesh file, a built-in shape's
tessellation, the picture's size) is estimated here, before anything big is allocated,
and refused with a one-line error naming the field and the estimate when it exceeds the
budget.

The host budget is half the memory available when first asked (``MemAvailable`` in
/proc/meminfo), or what ``VKENV_MEMORY_BUDGET`` says: bytes with an optional K, M, G or
T suffix (``512M``, ``8G``), or a share of the available memory (``25%``). The command
line's ``--memory-budget`` sets it. The device budget is half of the device's largest
memory heap, or ``VKENV_DEVICE_BUDGET`` in the same form (a share is of the heap).

Each estimate is an upper bound on the peak the work adds to the process, calibrated on
the largest inputs by benchmarks/bench_limits.py (which prints estimate against measured
peak; docs/robustness.md has the table). On lavapipe device memory is host memory, so the
host estimates include the upload and the device copy.
"""

from __future__ import annotations

import os
import re
import sys
import threading
from pathlib import Path

from .errors import MemoryBudgetError

HOST_ENV = "VKENV_MEMORY_BUDGET"
DEVICE_ENV = "VKENV_DEVICE_BUDGET"
REPORT_ENV = "VKENV_BUDGET_REPORT"  # 1: print every estimate to stderr (the benchmark)
DEFAULT_SHARE = 0.5
MiB = 2**20

_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}
_available: list[int] = []
_lock = threading.Lock()


def parse_size(text: str, whole: int, what: str) -> int:
    """Bytes from ``512M``, ``8G``, ``1.5GiB``, ``1000000`` or ``25%`` (of ``whole``)."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(%|[KMGT]?)(i?B)?\s*", text, re.IGNORECASE)
    if not m or (m.group(2) == "%" and m.group(3)):
        raise MemoryBudgetError(
            f"{what}: {text!r} is not a size (bytes, 512M, 8G or a share such as 25%)"
        )
    value, unit = float(m.group(1)), m.group(2).upper()
    size = int(whole * value / 100) if unit == "%" else int(value * _UNITS[unit])
    if size <= 0:
        raise MemoryBudgetError(f"{what}: must be more than 0 bytes, got {text!r}")
    return size


def available_bytes() -> int:
    """Memory the machine has available now (read once; then kept for the process)."""
    with _lock:
        if not _available:
            _available.append(_read_available())
        return _available[0]


def _read_available() -> int:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:  # not Linux: the physical memory
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return 8 * 2**30


def host_budget() -> tuple[int, str]:
    """The host budget in bytes, and where it comes from (for the error message)."""
    text = os.environ.get(HOST_ENV)
    avail = available_bytes()
    if text:
        return parse_size(text, avail, HOST_ENV), f"{HOST_ENV}={text}"
    return int(avail * DEFAULT_SHARE), "half the available memory"


def device_budget(heap: int) -> tuple[int, str]:
    """The device budget for a device whose largest heap is ``heap`` bytes."""
    text = os.environ.get(DEVICE_ENV)
    if text:
        return parse_size(text, heap, DEVICE_ENV), f"{DEVICE_ENV}={text}"
    return int(heap * DEFAULT_SHARE), "half the device's largest heap"


def check(field: str, need: int, what: str) -> None:
    """Refuse ``what`` (which ``field`` asks for) when its estimate ``need`` bytes exceeds
    the host budget."""
    budget, source = host_budget()
    if os.environ.get(REPORT_ENV) == "1":
        print(f"vkenv: budget: {field} ~{need / MiB:.0f} MiB", file=sys.stderr)
    if need > budget:
        raise MemoryBudgetError(
            f"{field}: {what} needs about {need / MiB:.0f} MiB of memory, over the budget "
            f"of {budget / MiB:.0f} MiB ({source}); make it smaller, or set the budget with "
            f"--memory-budget or {HOST_ENV}"
        )


def fits(need: int) -> bool:
    """Whether ``need`` bytes are within the host budget (`check` without the error)."""
    return need <= host_budget()[0]


# -- work ---------------------------------------------------------------------------------
# The most shader work (invocations x environment samples each) one GPU submission
# carries. lavapipe on two cores evaluates 10^7 to 10^8 samples a second (an mc pixel's
# GGX samples are the slowest), so a submission lasts 0.1 to 0.6 s there (far less on a
# GPU), and Ctrl-C or SIGTERM is answered within it: compute dispatches are cut into
# pieces of this size (`vkenv.gpu.compute.dispatch_chunks`), frames into bands of rows
# (`frame_bands`).
SUBMIT_WORK = 2**23
# One traced ray, in environment samples: lavapipe casts 0.35-0.45 M reflection rays a
# second from the fragment stage on two cores (a scene of 16k-100k triangles), some 25 to
# 250 times slower than a sample (docs/traced.md).
RAY_WORK = 32
# A band of rows that took less than this, measured, is joined with the next for the next
# chunk or frame of the same picture (`vkenv.framegraph.Frame.retime`).
BAND_TARGET_S = 0.25


def frame_bands(rows: int, work_per_row: int) -> list[tuple[int, int]]:
    """(first, end) bands of ``rows`` rows, each at most `SUBMIT_WORK` of work (one row
    at least); one band for any frame of the cheap models."""
    per = max(1, SUBMIT_WORK // max(1, work_per_row))
    return [(y, min(rows, y + per)) for y in range(0, rows, per)]


def frame_tiles(width: int, height: int, work_per_pixel: int) -> list[tuple[int, int, int, int]]:
    """(x0, y0, x1, y1) pieces of a ``width`` x ``height`` frame, each at most
    `SUBMIT_WORK` of work: bands of whole rows (`frame_bands`), and where one row is
    more than that (a traced pixel of many bounces in a wide frame), pieces of a row;
    one piece for any frame of the cheap models."""
    per_row = width * max(1, work_per_pixel)
    if per_row <= SUBMIT_WORK:
        return [(0, y0, width, y1) for y0, y1 in frame_bands(height, per_row)]
    cols = max(1, SUBMIT_WORK // max(1, work_per_pixel))
    return [
        (x, y, min(width, x + cols), y + 1) for y in range(height) for x in range(0, width, cols)
    ]


# -- the estimates ------------------------------------------------------------------------
# Each counts the arrays the work holds at its peak, in bytes, plus a margin for the
# temporaries numpy makes on the way; the factors are measured (bench_limits.py).

BAND_BYTES = 48 * MiB  # a procedural sky's float64 work on one band of rows, at most
MIP = 4 / 3  # a full mip chain over its level 0


def cube_upload_bytes(size: int, texel_bytes: int) -> int:
    """A cube's faces as uploaded (staging copy) and held on a device whose memory is the
    host's (lavapipe): level 0 in the staging buffer, the image with its chain."""
    return int(6 * size * size * texel_bytes * (1 + MIP))


def sky_bytes(size: int, hdr: bool) -> int:
    """A procedural sky of ``size``² faces: the faces in their final format (sRGB 8-bit
    or float32 RGBA), one band of float64 work, and the cube made from them."""
    faces = 6 * size * size * (16 if hdr else 4)
    return faces + BAND_BYTES + cube_upload_bytes(size, 8 if hdr else 4)


def image_bytes(width: int, height: int, hdr: bool) -> int:
    """A decoded image: for HDR the decoder's own buffer (half or float) and the float32
    RGB made from it, and for the RGBE reader its bytes (24 bytes a pixel; measured 12.6
    for a 16384x8192 EXR, 16 for the same as RGBE); for 8-bit images the decoded RGBA and
    its conversion (12)."""
    return width * height * (24 if hdr else 12)


def equirect_cube_bytes(width: int, height: int, size: int, hdr: bool) -> int:
    """An equirect's conversion to a ``size``² cube on the GPU: the decoded image, its
    sanitised copy, the staging copy and the device image (float32 RGBA or sRGB 8-bit:
    measured 62 bytes a pixel for a 16384x8192 EXR), and the cube."""
    px = width * height
    return px * (16 if hdr else 4) * 4 + cube_upload_bytes(size, 16 if hdr else 4)


def environment_image_bytes(width: int, height: int, size: int, hdr: bool) -> int:
    """One environment image file made into a cube: an equirect's conversion to ``size``²
    faces (whose estimate holds the decoded image), or a cross's or strip's decode, its
    faces in their final format and the cube of them."""
    decoded = image_bytes(width, height, hdr)
    if width == 2 * height:
        return max(decoded, equirect_cube_bytes(width, height, size, hdr))
    faces = width * height * (16 if hdr else 4)
    return decoded + faces + cube_upload_bytes(max(width, height) // 3, 8 if hdr else 4)


def face_files_bytes(sizes: list[tuple[int, int]], hdr: bool) -> int:
    """Six face files of (width, height) ``sizes``: each decoded, the six stacked in their
    final format, and the cube of them."""
    n = max(w for w, _ in sizes)
    decoded = sum(image_bytes(w, h, hdr) for w, h in sizes)
    return decoded + 6 * n * n * (16 if hdr else 4) + cube_upload_bytes(n, 8 if hdr else 4)


def array_environment_bytes(shape: tuple[int, ...], hdr: bool) -> int:
    """A numpy environment of ``shape`` ((6, N, N, C) faces or an (H, W, C) image): the
    float32 copy and RGBA faces made from it (the caller's array is theirs), and the cube."""
    px = 1
    for d in shape[:-1]:
        px *= d
    face = shape[1] if len(shape) == 4 else max(1, shape[1] // 4)
    copies = px * ((16 + 4 * shape[-1]) if hdr else 8)
    return copies + cube_upload_bytes(face, 8 if hdr else 4)


def ktx2_bytes(size: int, levels: int, texel_item: int) -> int:
    """A KTX2 cube of ``size``² faces read: its levels as stored (4 channels of
    ``texel_item`` bytes), level 0 converted to float32 RGBA, and the cube made of it."""
    stored = int(6 * size * size * 4 * texel_item * (MIP if levels > 1 else 1))
    return stored + 6 * size * size * 16 + cube_upload_bytes(size, 8 if texel_item > 1 else 4)


def mesh_file_bytes(path: Path) -> int:
    """A mesh file's load: measured 14.5 times the file for a 76 MB OBJ without normals
    (its text, the parsed arrays and the crease normals' float64 work); binary formats
    hold more triangles a byte, so they count more."""
    size = path.stat().st_size
    factor = 16 if path.suffix.lower() in (".obj", ".ply", ".off") else 48
    return size * factor


def shape_bytes(vertices: int, triangles: int) -> int:
    """A built-in shape: float64 construction (some 80 bytes a vertex), float32 positions
    and normals, uint32 indices, the interleaved upload and its device copy."""
    return vertices * (80 + 24 + 24 * 2) + triangles * (12 * 3 + 24)


def target_bytes(width: int, height: int, float_output: bool) -> int:
    """The host side of a picture of ``width`` x ``height`` (supersampled already): the
    read-back pixels and their float64 resolve."""
    px = width * height
    return px * ((16 if float_output else 4) + 32)


def convergence_bytes(width: int, height: int) -> int:
    """The host side of a still that stops by its estimated error (`vkenv.convergence`):
    its two half sums (float32 RGB), a pass's picture read each pass, the surfaces read
    once (two vec4s a pixel, decoded) and the estimate's temporaries (float32)."""
    return width * height * (24 + 16 + 64 + 48)


TRACED_TRIANGLE_BYTES = 560


def traced_bytes(triangles: int) -> int:
    """Traced reflections through ``triangles`` triangles: the triangle records made in
    float64 and kept in float32, their upload and device copy, and the BVH or the
    acceleration structures with their build's inputs (measured 515 bytes a triangle at
    0.5 M and 2 M triangles, with the meshes themselves, on either traversal)."""
    return triangles * TRACED_TRIANGLE_BYTES
