"""The size an equirect environment is made at (`vkenv.plan.environment_size`): what the
picture resolves, at least 256, at most the image's own detail and the memory budget; a
one-line note when the backdrop is shown magnified though the source holds more."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import run_vkenv

from vkenv.images.encode import encode_rgbe
from vkenv.plan import environment_size, footprint_size
from vkenv.prepare import prepare_environment
from vkenv.scene import Environment, Scene
from vkenv.scenefile import scene_from_dict


@pytest.fixture(scope="module")
def hdri(tmp_path_factory) -> str:
    """A 2048x1024 HDR equirect of fine checks (its faces hold 512² texels of detail)."""
    y, x = np.mgrid[0:1024, 0:2048]
    c = ((x // 4 + y // 4) % 2).astype(np.float32)
    img = np.stack([0.2 + 0.6 * c, 0.2 + 0.5 * c, 0.3 + 0.3 * c], -1)
    path = tmp_path_factory.mktemp("hdri") / "checks.hdr"
    path.write_bytes(encode_rgbe(img))
    return str(path)


def scene(source: str, width: int, height: int, **env) -> Scene:
    return scene_from_dict(
        {
            "environment": {"source": source, **env},
            "render": {"width": width, "height": height, "samples": 1},
            "camera": {"fov_y": 40},
        }
    )


@pytest.mark.parametrize(
    "size, want",
    [
        ((64, 48), 256),  # a small picture: never below the 256 of before
        ((240, 180), 405),  # between: the picture's own (pi/2 over its pixels' angle)
        ((1280, 720), 512),  # a big one: the image's detail (2048 / 4) is all there is
        ((3840, 2160), 512),
    ],
)
def test_an_equirect_is_made_at_what_the_picture_resolves_up_to_its_detail(hdri, size, want):
    s = scene(hdri, *size)
    if want not in (256, 512):
        assert footprint_size(s) == want
    assert environment_size(s, (2048, True)) == (want, ())


def test_the_size_follows_the_picture_through_the_load(hdri):
    """What the GPU converts the image into: the size chosen, with no note."""
    host = prepare_environment(scene(hdri, 1280, 720))
    assert host.size == 512 and host.notes() == []
    assert prepare_environment(scene(hdri, 1280, 720, size=300)).size == 300  # given wins


def test_a_procedural_sky_keeps_its_shipped_size_and_says_nothing():
    for source in ("sky", "studio", "sky-hdr"):
        s = scene(source, 3840, 2160)
        assert environment_size(s, None) == (256, ())


def test_a_given_size_that_magnifies_a_detailed_backdrop_is_a_note(hdri):
    """Given 256 behind a 1280x720 shot of a 2048-wide image (whose pixels resolve 1620²
    texels a face): magnified 6.3x where the file holds twice as much; no note where no
    backdrop is drawn, or where the size shows what the file holds."""
    s = scene(hdri, 1280, 720, size=256)
    size, notes = environment_size(s, (2048, True))
    assert size == 256 and len(notes) == 1
    assert "backdrop is magnified 6.3x" in notes[0] and "--env-size 512" in notes[0]
    assert "(environment.size)" in notes[0] and "\n" not in notes[0]
    assert (
        environment_size(scene(hdri, 1280, 720, size=256, background=False), (2048, True))[1] == ()
    )
    assert environment_size(scene(hdri, 1280, 720, size=300), (2048, True))[1] == ()


def test_the_memory_budget_halves_the_size_and_says_so(hdri, monkeypatch):
    from vkenv import budget

    s = scene(hdri, 3840, 2160)
    need = budget.environment_image_bytes(2048, 1024, 512, True)
    monkeypatch.setenv(budget.HOST_ENV, str(need - 1))
    size, notes = environment_size(s, (2048, True))
    assert size == 256 and "(the memory budget)" in notes[0]


@pytest.mark.slow
@pytest.mark.vulkan
def test_the_note_is_one_line_of_the_render_and_the_picture_is_written(hdri, tmp_path):
    out = tmp_path / "x.png"
    res = run_vkenv("render", "--env", hdri, "--env-size", "128", "--size", "640x360", "-o", out)
    assert res.returncode == 0, res.stderr
    notes = [line for line in res.stderr.splitlines() if "magnified" in line]
    assert len(notes) == 1 and notes[0].startswith("vkenv: note: environment: the backdrop")
    assert out.is_file()
    res = run_vkenv("render", "--env", hdri, "--size", "640x360", "-o", out)
    assert res.returncode == 0 and "magnified" not in res.stderr


def test_the_environment_default_is_auto():
    assert Environment().size is None
