"""glTF files as a hostile user brings them: URIs that leave the model's folder, sizes that
lie, accessors and structures built to exhaust memory or time, broken containers and a
seeded fuzz of every field. Each must read right or be one line naming the file (no GPU)."""

from __future__ import annotations

import base64
import copy
import json
import os
import random
import struct
import warnings

import numpy as np
import pytest

from vkenv import geometry
from vkenv.errors import MemoryBudgetError, MeshError, VkenvError
from vkenv.gltf import read_gltf
from vkenv.gltf.document import OUTSIDE_ENV

# one triangle: three float32 positions, then three uint16 indices (padded to 4 bytes)
POSITIONS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
INDICES = np.array([0, 1, 2, 0], np.uint16)
BLOB = POSITIONS.tobytes() + INDICES.tobytes()


def _png(width: int, height: int) -> bytes:
    """A PNG whose header says ``width`` x ``height`` (its pixels are not all there: the
    budget must refuse it from the header alone)."""
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + data))
        return struct.pack(">I", len(data)) + kind + data + crc

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 8))


def _doc(uri: str = "tri.bin") -> dict:
    return {
        "asset": {"version": "2.0"},
        "buffers": [{"uri": uri, "byteLength": len(BLOB)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 6},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 0],
            },
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0.5, 0.2, 1]}}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }


def _write(folder, doc: dict, name: str = "model.gltf", blob: bytes = BLOB):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tri.bin").write_bytes(blob)
    path = folder / name
    path.write_text(json.dumps(doc))
    return path


def _one_line(exc: BaseException, path) -> str:
    text = str(exc)
    assert "\n" not in text, text
    assert path.name in text, text
    return text


def test_the_plain_file_reads(tmp_path):
    asset = read_gltf(_write(tmp_path, _doc()))
    assert len(asset.parts) == 1 and asset.parts[0].indices.tolist() == [[0, 1, 2]]


# -- the model's folder --------------------------------------------------------------------


@pytest.mark.parametrize(
    "uri",
    ["../outside/secret.bin", "../../outside/secret.bin", "..%2Foutside%2Fsecret.bin",
     "%2E%2E/outside/secret.bin", "sub/../../outside/secret.bin", "ABSOLUTE",
     "/etc/passwd", "/proc/self/environ", "link/secret.bin", "file:///etc/passwd",
     "http://example.invalid/tri.bin"],
)  # fmt: skip
def test_a_buffer_outside_the_models_folder_is_refused(tmp_path, uri, monkeypatch):
    monkeypatch.delenv(OUTSIDE_ENV, raising=False)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.bin").write_bytes(BLOB)
    model = tmp_path / "a" / "model"
    model.mkdir(parents=True)
    (model / "sub").mkdir()
    (model / "link").symlink_to(outside)  # a link inside that leads outside
    uri = str(outside / "secret.bin") if uri == "ABSOLUTE" else uri
    path = _write(model, _doc(uri))
    with pytest.raises(MeshError) as err:
        read_gltf(path)
    text = _one_line(err.value, path)
    assert "outside the model's folder" in text or "URI is not read" in text


def test_an_image_outside_the_folder_is_refused_and_the_opt_in_reads_both(tmp_path, monkeypatch):
    monkeypatch.delenv(OUTSIDE_ENV, raising=False)
    (tmp_path / "common").mkdir()
    from PIL import Image

    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(tmp_path / "common" / "t.png")
    doc = _doc("../common/tri.bin")
    doc["images"] = [{"uri": "../common/t.png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    (tmp_path / "common" / "tri.bin").write_bytes(BLOB)
    path = _write(tmp_path / "model", doc)
    with pytest.raises(MeshError, match="outside the model's folder") as err:
        read_gltf(path)
    _one_line(err.value, path)
    doc["buffers"][0]["uri"] = "tri.bin"
    path.write_text(json.dumps(doc))
    with pytest.raises(MeshError, match=r"images\[0\].*outside the model's folder"):
        read_gltf(path)
    monkeypatch.setenv(OUTSIDE_ENV, "1")
    asset = read_gltf(path)
    assert asset.materials[0].base_colour_map.texels[0, 0, 0] == 200


def test_a_file_inside_a_subfolder_reads(tmp_path):
    (tmp_path / "m" / "data").mkdir(parents=True)
    (tmp_path / "m" / "data" / "a b.bin").write_bytes(BLOB)
    path = _write(tmp_path / "m", _doc("data/a%20b.bin"))
    assert len(read_gltf(path).parts) == 1


# -- what the file declares, against the budget --------------------------------------------


def test_a_huge_sparse_accessor_is_refused_before_it_is_made(tmp_path, monkeypatch):
    monkeypatch.setenv("VKENV_MEMORY_BUDGET", "1G")
    doc = _doc()
    doc["accessors"][0] = {
        "componentType": 5126, "count": 10**8, "type": "VEC3",
        "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                   "values": {"bufferView": 0}},
    }  # fmt: skip
    del doc["meshes"][0]["primitives"][0]["indices"]
    path = _write(tmp_path, doc)
    with pytest.raises(MemoryBudgetError, match="300,000,003 accessor values") as err:
        read_gltf(path)
    _one_line(err.value, path)


@pytest.mark.parametrize("count", [2**31, 2**32, 10**15])
def test_an_accessor_count_past_memory_is_one_line(tmp_path, count):
    doc = _doc()
    doc["accessors"][0]["count"] = count
    path = _write(tmp_path, doc)
    with pytest.raises(MemoryBudgetError) as err:
        read_gltf(path)
    _one_line(err.value, path)


def test_a_huge_external_buffer_is_refused_unread(tmp_path, monkeypatch):
    monkeypatch.setenv("VKENV_MEMORY_BUDGET", "1G")
    doc = _doc("big.bin")
    doc["buffers"][0]["byteLength"] = 1536 * 2**20
    path = _write(tmp_path, doc)
    with open(tmp_path / "big.bin", "wb") as f:  # sparse: takes no disk
        f.write(BLOB)
        f.truncate(1536 * 2**20)
    with pytest.raises(MemoryBudgetError, match=r"1536\.0 MiB of buffers"):
        read_gltf(path)


def test_a_buffer_that_declares_more_than_its_file_holds_is_one_line(tmp_path):
    doc = _doc()
    doc["buffers"][0]["byteLength"] = 10**6
    path = _write(tmp_path, doc)
    with pytest.raises(MeshError, match=r"declares 1000000 bytes; tri\.bin holds 44"):
        read_gltf(path)


@pytest.mark.parametrize("side", [12000, 16384, 40000])
def test_a_huge_texture_is_refused_from_its_header(tmp_path, monkeypatch, side):
    monkeypatch.setenv("VKENV_MEMORY_BUDGET", "1G")
    doc = _doc()
    (tmp_path / "big.png").write_bytes(_png(side, side))
    doc["images"] = [{"uri": "big.png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    path = _write(tmp_path, doc)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no Pillow bomb warning before the one line
        with pytest.raises(MemoryBudgetError, match="Mpixel of images") as err:
            read_gltf(path)
    _one_line(err.value, path)


def test_a_texture_within_the_budget_is_read_past_pillows_bomb_limit(tmp_path, monkeypatch):
    """Pillow refuses images over twice its MAX_IMAGE_PIXELS (a 16384² texture, whatever
    the memory); the budget counted this one from its header, so it is read (here with
    Pillow's limit set to 1000 pixels and a 64² texture)."""
    from PIL import Image

    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 1000)
    doc = _doc()
    Image.fromarray(np.full((64, 64, 3), 77, np.uint8)).save(tmp_path / "t.png")
    doc["images"] = [{"uri": "t.png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    asset = read_gltf(_write(tmp_path, doc))
    assert asset.materials[0].base_colour_map.texels.shape == (64, 64, 4)
    assert asset.materials[0].base_colour_map.texels[5, 5, 0] == 77


# -- structures and containers -------------------------------------------------------------


@pytest.mark.parametrize(
    ("mode", "indices"),
    [(4, []), (4, [0]), (4, [0, 1]), (5, [0]), (6, [0]), (5, [0, 1]), (6, [])],
)
def test_too_few_indices_are_a_note_or_one_line(tmp_path, mode, indices):
    doc = _doc()
    idx = np.array(indices + [0] * (len(indices) % 2), np.uint16).tobytes()
    blob = POSITIONS.tobytes() + idx
    doc["buffers"][0]["byteLength"] = len(blob)
    if indices:
        doc["bufferViews"][1]["byteLength"] = 2 * len(indices)
    else:
        del doc["bufferViews"][1]
    doc["accessors"][1]["count"] = len(indices)
    if not indices:
        del doc["accessors"][1]["bufferView"]  # an empty accessor: no view
    doc["meshes"][0]["primitives"][0]["mode"] = mode
    path = _write(tmp_path, doc, blob=blob)
    with pytest.raises(MeshError, match="holds no triangles") as err:
        read_gltf(path)
    _one_line(err.value, path)


def test_a_normal_accessor_shorter_than_positions_is_one_line(tmp_path):
    doc = _doc()
    doc["accessors"].append({"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"})
    doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 2
    path = _write(tmp_path, doc)
    with pytest.raises(MeshError, match="NORMAL has 2 items where POSITION has 3"):
        read_gltf(path)


def test_json_nested_past_recursion_is_one_line(tmp_path):
    path = tmp_path / "deep.gltf"
    deep = "[" * 100_000 + "]" * 100_000
    path.write_text('{"asset": {"version": "2.0"}, "extras": ' + deep + "}")
    with pytest.raises(MeshError, match="nested too deeply") as err:
        read_gltf(path)
    _one_line(err.value, path)


@pytest.mark.slow
def test_a_deep_hierarchy_and_many_primitives_read_quickly(tmp_path):
    # a chain of 20 000 nodes (each its parent's only child) and 20 000 primitives
    doc = _doc()
    n = 20_000
    doc["nodes"] = [{"children": [i + 1], "translation": [0, 0, 1e-4]} for i in range(n)]
    doc["nodes"].append({"mesh": 0})
    prim = doc["meshes"][0]["primitives"][0]
    doc["meshes"].append({"primitives": [prim] * n})
    doc["nodes"][0]["mesh"] = 1
    path = _write(tmp_path, doc)
    asset = read_gltf(path)
    # more than 256 primitives: those of one material are one part, each in its place
    assert len(asset.parts) == 1 and len(asset.parts[0].indices) == n + 1
    assert any("20001 primitives, merged by material into 1 parts" in t for t in asset.notes)
    part = asset.parts[0]
    z = part.positions[part.indices[:, 0], 2]
    assert z[0] == pytest.approx(1e-4) and z[-1] == pytest.approx(n * 1e-4, rel=1e-6)


def test_primitives_of_many_materials_past_the_limit_are_one_line(tmp_path):
    from vkenv.gltf import MAX_PARTS

    doc = _doc()
    prim = doc["meshes"][0]["primitives"][0]
    doc["meshes"][0]["primitives"] = [dict(prim, material=i) for i in range(MAX_PARTS + 1)]
    doc["materials"] = [{}] * (MAX_PARTS + 1)
    path = _write(tmp_path, doc)
    with pytest.raises(MeshError, match=f"{MAX_PARTS + 1} parts of distinct materials") as err:
        read_gltf(path)
    _one_line(err.value, path)


def _glb(doc: dict, blob: bytes, version: int = 2) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    body += struct.pack("<II", len(blob), 0x004E4942) + blob
    return b"glTF" + struct.pack("<II", version, 12 + len(body)) + body


@pytest.mark.parametrize("version", [1, 3, 0])
def test_a_glb_container_of_another_version_is_one_line(tmp_path, version):
    doc = _doc()
    del doc["buffers"][0]["uri"]
    path = tmp_path / "v.glb"
    path.write_bytes(_glb(doc, BLOB, version))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(MeshError, match=f"version {version}; vkenv reads version 2") as err:
            read_gltf(path)
    _one_line(err.value, path)
    path.write_bytes(_glb(doc, BLOB, 2))
    assert len(read_gltf(path).parts) == 1


@pytest.mark.parametrize(
    "ext", ["KHR_texture_basisu", "EXT_unknown_thing", "KHR_materials_variants"]
)
def test_a_required_extension_vkenv_lacks_is_refused(tmp_path, ext):
    doc = _doc()
    doc["extensionsUsed"] = doc["extensionsRequired"] = [ext]
    path = _write(tmp_path, doc)
    with pytest.raises(MeshError, match=f"extensionsRequired names '{ext}'"):
        read_gltf(path)
    del doc["extensionsRequired"]  # only used: read, with a note at most
    path.write_text(json.dumps(doc))
    assert len(read_gltf(path).parts) == 1


def test_data_uris_read_and_a_bad_one_is_one_line(tmp_path):
    doc = _doc("data:application/octet-stream;base64," + base64.b64encode(BLOB).decode())
    path = _write(tmp_path, doc)
    assert len(read_gltf(path).parts) == 1
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64"
    path.write_text(json.dumps(doc))
    with pytest.raises(MeshError) as err:
        read_gltf(path)
    _one_line(err.value, path)


# -- a seeded fuzz of every field ----------------------------------------------------------

HOSTILE = [None, -1, 0, 1, 3, 2**31, 2**63, -(2**63), 1.5, float("nan"), float("inf"),
           "x", "", "../x", [], [0], [None], {}, {"a": 1}, True, False]  # fmt: skip


def _paths(node, at=()):
    """Every place in the document: (path of keys and indices)."""
    yield at
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*at, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*at, i))


def _set(doc, path, value):
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


@pytest.mark.parametrize("seed", range(4))
def test_every_field_fuzzed_reads_or_is_one_line(tmp_path, seed, monkeypatch):
    """Each field of the document set to values of every wrong kind (seeded): the file
    reads and makes a mesh, or fails in one line naming it, never with a traceback or a
    warning (Pillow's, numpy's and pygltflib's came before the one line in 13 cases)."""
    monkeypatch.setenv("VKENV_MEMORY_BUDGET", "256M")
    monkeypatch.delenv(OUTSIDE_ENV, raising=False)
    rng = random.Random(seed)
    base = _doc()
    from PIL import Image

    Image.fromarray(np.full((2, 2, 3), 9, np.uint8)).save(tmp_path / "t.png")
    base["images"] = [{"uri": "t.png"}]
    base["textures"] = [{"source": 0, "sampler": 0}]
    base["samplers"] = [{"magFilter": 9729}]
    base["materials"][0]["normalTexture"] = {"index": 0, "scale": 1}
    base["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}]
    base["nodes"].append({"camera": 0, "translation": [0, 0, 3]})
    base["scenes"][0]["nodes"].append(1)
    places = [p for p in _paths(base) if p]
    tried = 0
    for place in places:
        for value in rng.sample(HOSTILE, 6):
            doc = copy.deepcopy(base)
            _set(doc, place, value)
            path = _write(tmp_path, doc, f"f{tried}.gltf")
            tried += 1
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                try:
                    read_gltf(path)
                    geometry.load_mesh(path)  # its parts made meshes: normals, tangents
                except VkenvError as exc:
                    _one_line(exc, path)
                except Exception as exc:  # the defect this test is for
                    pytest.fail(f"{place} = {value!r}: {type(exc).__name__}: {exc}")
            os.remove(path)
    assert tried > 300


# -- the command line ----------------------------------------------------------------------


def _textured(folder):
    from PIL import Image

    doc = _doc()
    Image.fromarray(np.full((4, 4, 3), 100, np.uint8)).save(folder / "tex.png")
    doc["images"] = [{"uri": "tex.png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    return _write(folder, doc, "t.gltf")


@pytest.mark.vulkan
@pytest.mark.parametrize("how", ["model", "scene", "scene-from-inside"])
def test_a_models_own_texture_is_never_the_output(tmp_path, how):
    """`vkenv render x.gltf -o tex.png` overwrote the model's texture (also through a
    scene's mesh = "x.gltf", whose relative path the check read from the wrong folder)."""
    from helpers import run_vkenv

    (tmp_path / "m").mkdir()
    _textured(tmp_path / "m")
    (tmp_path / "s.toml").write_text('[[objects]]\nmesh = "m/t.gltf"\n')
    before = (tmp_path / "m" / "tex.png").read_bytes()
    source, out, cwd = {
        "model": ("m/t.gltf", "m/tex.png", tmp_path),
        "scene": ("s.toml", "m/tex.png", tmp_path),
        "scene-from-inside": ("../s.toml", "tex.png", tmp_path / "m"),
    }[how]
    res = run_vkenv("render", source, "--size", "16x12", "-o", out, cwd=cwd)
    assert res.returncode == 1 and "is an input of this render" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert (tmp_path / "m" / "tex.png").read_bytes() == before


@pytest.mark.slow
@pytest.mark.vulkan
def test_the_command_line_refuses_outside_files_and_reads_them_when_asked(tmp_path):
    from helpers import run_vkenv

    (tmp_path / "common").mkdir()
    (tmp_path / "common" / "tri.bin").write_bytes(BLOB)
    _write(tmp_path / "m", _doc("../common/tri.bin"))
    env = {k: v for k, v in os.environ.items() if k != OUTSIDE_ENV}
    res = run_vkenv("render", "m/model.gltf", "--size", "16x12", "-o", "a.png", cwd=tmp_path,
                    env=env)  # fmt: skip
    assert res.returncode == 1 and "outside the model's folder" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "a.png").exists()
    res = run_vkenv("render", "m/model.gltf", "--size", "16x12", "-o", "a.png",
                    "--allow-outside-files", cwd=tmp_path, env=env)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "a.png").exists()
