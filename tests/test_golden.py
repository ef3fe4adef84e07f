"""Every picture of the golden matrix (tests/golden.py) renders the bytes recorded in
tests/golden-hashes.json: a refactor that changes a picture fails here, and writes the
picture to test-output/golden/ so it can be looked at."""

from __future__ import annotations

import golden
import numpy as np
import pytest
from helpers import save_failure

from vkenv import Renderer
from vkenv.images import read_image

pytestmark = pytest.mark.vulkan

RECORD = golden.load()


@pytest.fixture(scope="module")
def equirects(tmp_path_factory):
    return golden.write_equirects(tmp_path_factory.mktemp("golden"))


@pytest.fixture(scope="module")
def same_machine(gpu_session):
    here = {**golden.machine(), "device": golden.device_name(gpu_session.info)}
    recorded = {k: RECORD[k] for k in here}
    if here != recorded:
        pytest.skip(f"hashes were recorded on {recorded}, this is {here}")


def test_the_matrix_is_the_recorded_one(equirects):
    assert [n for n, _, _ in golden.cases(equirects)] == list(RECORD["hashes"])


# Generating a 512² procedural sky takes seconds.
SLOW = {"big source, small image"}


@pytest.mark.parametrize(
    "index",
    [
        pytest.param(i, marks=[pytest.mark.slow] if n in SLOW else [])
        for i, n in enumerate(RECORD["hashes"])
    ],
    ids=list(RECORD["hashes"]),
)
def test_picture_bytes_are_unchanged(index, ctx, equirects, same_machine):
    name, scene, options = golden.cases(equirects)[index]
    with Renderer(scene, context=ctx, **options) as r:
        pixels = r.render()
    got = golden.digest(pixels)
    if got != RECORD["hashes"][name]:
        where = save_failure(f"golden/{name.replace(' ', '_').replace('/', '_')}", actual=pixels)
        pytest.fail(f"{name}: picture changed (written to {where})")


def test_reference_integrator_output_is_unchanged(ctx, same_machine):
    assert golden.digest(golden.reference_output(ctx)) == RECORD["compute"]["reference integrator"]


def test_docs_default_picture_is_what_the_renderer_makes(ctx, same_machine):
    """docs/default.png is what `vkenv render` makes today, pixel for pixel."""
    from vkenv import default_scene

    with Renderer(default_scene(), context=ctx) as r:
        pixels = r.render()
    on_disk = read_image(golden.HASHES.parent.parent / "docs" / "default.png")
    assert np.array_equal(pixels[..., : on_disk.shape[-1]], on_disk)
