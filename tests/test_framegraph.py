"""The frame graph's rules, each made to fail: a pass reaches only what it declared, and
writes only what it declared written; a pass whose outputs nothing reads is culled (from
the plan, its memory and the frame); what a pass makes is what the plan describes; the
AOV frame holds only the passes it reads from."""

from __future__ import annotations

import numpy as np
import pytest

from vkenv import Renderer
from vkenv.passes import PASSES, Item, Pass
from vkenv.passes.base import Access, UndeclaredAccessError
from vkenv.passes.blocks import FrameBlocksPass
from vkenv.prepare import prepare
from vkenv.scenefile import scene_from_dict


def scene(objects, render=None):
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2]},
            "environment": {"source": "sky", "prefilter_samples": 32},
            "render": {"width": 32, "height": 24, "samples": 1, **(render or {})},
            "objects": objects,
        }
    )


class Peeker(Pass):
    """A frame pass after the picture that copies it out (so it is kept) and, in its
    records, reaches the environment it did not declare."""

    name = "peeker"

    def uses(self, prepared):
        return (Access("colour", "transfer-src"), Access("readback", "transfer-dst"))

    def items(self, prepared):
        return [Item("peeker", True, "a test's pass")]

    def records(self, frame):
        frame.res["environment"]
        return []


class Scribbler(Peeker):
    """Declares the environment sampled, then writes it."""

    name = "scribbler"

    def uses(self, prepared):
        return (*super().uses(prepared), Access("environment", "sampled"))

    def build(self, frame):
        frame.res["environment"] = None


def test_a_pass_reaching_what_it_did_not_declare_is_refused_by_name(ctx):
    sc = scene([{}])
    prepared = prepare(sc, passes=(*PASSES, Peeker()))
    with (
        pytest.raises(UndeclaredAccessError) as err,
        Renderer(sc, context=ctx, prepared=prepared) as r,
    ):
        r.render()
    assert "pass 'peeker' reached 'environment', which it does not declare" in str(err.value)
    assert "colour" in str(err.value)  # what it does declare


def test_a_pass_writing_what_it_declared_read_only_is_refused(ctx):
    sc = scene([{}])
    prepared = prepare(sc, passes=(*PASSES, Scribbler()))
    with pytest.raises(UndeclaredAccessError, match=r"'scribbler' writes 'environment'.*sampled"):
        Renderer(sc, context=ctx, prepared=prepared)


def test_an_unknown_use_is_refused():
    with pytest.raises(ValueError, match="'environment': unknown use 'read'"):
        Access("environment", "read")


class Orphan(Pass):
    """Writes the dynamic maps in a scene where no object reads them."""

    name = "orphan"
    stage = "build"

    def uses(self, prepared):
        return (Access("probe-maps", "transfer-dst"),)

    def items(self, prepared):
        return [Item("orphan maps", True, "a test's pass", 1 << 20)]

    def build(self, frame):
        raise AssertionError("a culled pass was built")


def test_a_pass_whose_outputs_nothing_reads_is_culled(ctx):
    sc = scene([{}])
    alone = prepare(sc)
    prepared = prepare(sc, passes=(*PASSES, Orphan()))
    assert "orphan" not in [p.name for p in prepared.plan.passes]
    assert "orphan" in prepared.plan.order  # placed, then culled
    (item,) = [i for i in prepared.plan.items if i.name == "orphan maps"]
    assert not item.present and item.bytes == 0 and item.why.startswith("culled")
    assert prepared.plan.memory == alone.plan.memory
    with Renderer(sc, context=ctx, prepared=prepared) as r:
        r.render()  # Orphan.build would raise


class SmallBlocks(FrameBlocksPass):
    """Makes the Frame block smaller than the plan counts."""

    def build(self, frame):
        from vkenv.gpu.resources import Buffer

        frame.res["frame-uniforms"] = frame.own(
            Buffer(frame.ctx, "frame-uniforms", 64, ("uniform",), host=True)
        )


def test_what_a_pass_makes_is_checked_against_the_plans_description(ctx):
    sc = scene([{}])
    passes = tuple(SmallBlocks() if p.name == "frame blocks" else p for p in PASSES)
    prepared = prepare(sc, passes=passes)
    with pytest.raises(ValueError) as err:
        Renderer(sc, context=ctx, prepared=prepared)
    msg = str(err.value)
    assert "pass 'frame blocks' made 'frame-uniforms' as a buffer of 64 bytes" in msg
    assert "the plan describes a buffer of at least" in msg


def test_an_aov_frame_holds_only_the_passes_it_reads_from(ctx):
    """With dynamic maps the picture's frame renders them first; the AOVs read only the
    environment, so their frame culls the maps' pass."""
    sc = scene(
        [{}, {"shape": "cube", "position": [2, 0, 0]}],
        render={"bounces": 1, "probe_size": 16},
    )
    with Renderer(sc, context=ctx, float_output=True) as r:
        r.render()
        r.aovs()
        picture = [c.label for c in r._frame.commands()]
        normal = [c.label for c in r._frame.commands("normal")]
    assert picture[0] == "dynamic cube maps"
    assert not any("dynamic" in label for label in normal), normal


class Copier(Pass):
    """Uses the environment as a copy source before the objects sample it (a pass that
    reads it back, say), leaving it in that use."""

    name = "copier"

    def uses(self, prepared):
        return (Access("environment", "transfer-src"), Access("readback", "transfer-dst"))

    def items(self, prepared):
        return [Item("copier", True, "a test's pass")]

    def records(self, frame):
        from vkenv.gpu.frame import UseRecord

        return [UseRecord(frame.res["environment"].image, "transfer-src")]


def test_the_graph_brings_what_a_pass_reads_to_the_use_it_declared(ctx):
    """The objects declare the environment sampled: after a pass that left it a copy
    source, the graph records the barrier back (without it the frame would sample an
    image in the wrong layout, and leave it there for the next submission); the picture
    is the same bytes as without that pass."""
    import numpy as np

    sc = scene([{}])
    at = [p.name for p in PASSES].index("objects")
    passes = (*PASSES[:at], Copier(), *PASSES[at:])
    with Renderer(sc, context=ctx) as r:
        plain = r.render()
    with Renderer(sc, context=ctx, prepared=prepare(sc, passes=passes)) as r:
        first, second = r.render(), r.render()
        lines = r.info.passes
    assert "use environment as transfer-src" in lines
    sampled, copied = "use environment as sampled", "use environment as transfer-src"
    assert lines.index(sampled) > lines.index(copied)
    assert np.array_equal(first, plain) and np.array_equal(second, plain)


def test_the_graph_allocates_the_host_buffers_the_plan_describes(ctx):
    """The Frame and Capture blocks and the material records are made by the graph at
    their described size (the pass that writes them only fills them), and made anew when
    new materials' records outgrow them."""
    from pathlib import Path

    import vkenv.passes.blocks as blocks
    from vkenv.materials import Material
    from vkenv.passes.resources import RESOURCES

    assert "Buffer(" not in Path(blocks.__file__).read_text()
    sc = scene([{}, {"shape": "cube", "position": [2, 0, 0]}])
    with Renderer(sc, context=ctx, everything=True) as r:  # new materials may be pbr
        res = r._frame.res
        for name in ("frame-uniforms", "capture", "material-records"):
            want = RESOURCES[name].describe(r.prepared)
            assert want.host and res.peek(name).size == want.bytes, name
        small = res.peek("material-records").size
        r.set_materials(Material(model="pbr", base_colour=(0.9, 0.2, 0.1)))
        grown = res.peek("material-records")
        assert grown.size > small  # a pbr record is four vec4s, a mirror's two
        assert grown.size == RESOURCES["material-records"].describe(r.prepared).bytes
        r.render()


@pytest.mark.parametrize("source", ["sky-hdr", "equirect"])
def test_the_graph_makes_the_maps_from_their_descriptions_and_the_uses_declared(
    ctx, source, tmp_path
):
    """The environment's cube and the prefiltered map are images the graph made (owned
    by the frame, the passes' cubes only fill them) of the described size, levels and
    format, their usage the uses the passes declare of them (storage only where an
    equirect source is converted into the cube by a compute pass) and transfer-src for
    the host's read-back; the light list is the graph's buffer at its described bytes."""
    from vkenv.images.encode import write_float
    from vkenv.passes.resources import RESOURCES

    env = {"source": source, "prefilter": "sun", "prefilter_samples": 16}
    if source == "equirect":
        rng = np.random.default_rng(3)
        sky = rng.uniform(0.1, 1.0, (32, 64, 3)).astype(np.float32)
        sky[8, 20] = 4000.0  # a small bright source the prefilter splits off
        write_float(tmp_path / "sky.exr", sky)
        env = {**env, "source": str(tmp_path / "sky.exr"), "size": 32}
    sc = scene_from_dict(
        {"camera": {"eye": [0, 0.3, 3.2]}, "environment": env,
         "render": {"width": 32, "height": 24, "samples": 1},
         "objects": [{"material": {"model": "prefiltered", "roughness": 0.4}}]}
    )  # fmt: skip
    with Renderer(sc, context=ctx) as r:
        frame, prepared = r._frame, r.prepared
        for name in ("environment", "prefiltered"):
            held = frame.res.peek(name)
            want = RESOURCES[name].describe(prepared)
            image = held.image
            assert want.graph and image in frame.parts and image not in held._parts, name
            shape = (image.format, image.width, image.levels, image.layers)
            assert shape == (want.format, want.width, want.levels, 6), name
        usage = set(frame.res.peek("environment").image.usage)
        storage = {"storage"} if source == "equirect" else set()
        assert usage == {"sampled", "transfer-src", "transfer-dst"} | storage
        pre = frame.res.peek("prefiltered")
        assert set(pre.image.usage) == {"sampled", "storage", "transfer-src"}
        lights = frame.res.peek("light-list")
        assert lights in frame.parts
        assert lights.size == RESOURCES["light-list"].describe(prepared).bytes
        assert pre.sun_texels > 0  # the buffer holds the sources split off
        r.render()


def test_a_cube_given_an_image_of_another_shape_refuses_it(ctx):
    from vkenv.envdata import host_environment
    from vkenv.environment.skies import generate_faces
    from vkenv.gpu.cube import CubeMap
    from vkenv.gpu.resources import Image

    env = host_environment(generate_faces("sky", 16))
    wrong = Image(ctx, "wrong", 8, 8, env.format, ("sampled", "transfer-dst"), layers=6,
                  levels=4, cube=True)  # fmt: skip
    try:
        with pytest.raises(ValueError, match="the image given is"):
            CubeMap(ctx, env, into=wrong)
    finally:
        wrong.destroy()
