"""glTF 2.0 files: parts, node transforms, authored normals and tangents, materials,
textures, cameras, and the errors of bad files (no GPU)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vkenv import geometry
from vkenv.errors import MeshError, SceneError
from vkenv.gltf import read_gltf
from vkenv.gltf.write import GlbWriter, Primitive


def _quat(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(a * math.sin(h)), math.cos(h)]


def _rotation(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _sphere_primitive(material=0, up_normals=False, tangents=True):
    s = geometry.sphere(24, 12)
    n = np.tile([0.0, 1.0, 0.0], (len(s.positions), 1)) if up_normals else s.normals
    uv = np.stack([s.positions[:, 0] * 0.5 + 0.5, s.positions[:, 1] * 0.5 + 0.5], 1)
    attrs = {"POSITION": s.positions, "NORMAL": n, "TEXCOORD_0": uv}
    if tangents:
        t = np.cross([0.0, 1.0, 0.0], s.normals)
        t[np.linalg.norm(t, axis=1) < 1e-6] = [1.0, 0.0, 0.0]
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        attrs["TANGENT"] = np.concatenate([t, np.ones((len(t), 1))], 1)
    return s, Primitive(attrs, s.indices, material)


def _two_node_file(path, up_normals=False):
    """A parent (translated, turned 30° about z, scaled unevenly) holding a sphere child
    (turned 90° about y, moved) and a mirrored sphere child (x scaled by -1), two
    materials, a texture, and two cameras."""
    w = GlbWriter()
    s, prim = _sphere_primitive(0, up_normals)
    _, prim2 = _sphere_primitive(1, up_normals)
    w.meshes += [[prim], [prim2]]
    checker = np.zeros((8, 8, 4), np.uint8)
    checker[::2, ::2] = checker[1::2, 1::2] = 255
    checker[..., 3] = 255
    w.images.append(checker)
    w.materials += [
        {
            "name": "red",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.8, 0.1, 0.1, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.4,
                "baseColorTexture": {"index": 0},
            },
        },
        {"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1, 0.78, 0.34, 1]}},
    ]
    parent_q = _quat([0, 0, 1], 30)
    child_q = _quat([0, 1, 0], 90)
    w.nodes = [
        {"name": "parent", "translation": [1, 2, 3], "rotation": parent_q,
         "scale": [2, 1, 0.5], "children": [1, 2]},
        {"name": "child", "mesh": 0, "rotation": child_q, "translation": [0, 1, 0]},
        {"name": "mirror", "mesh": 1, "scale": [-1, 1, 1], "translation": [3, 0, 0]},
        {"name": "front", "camera": 0, "translation": [0, 0, 10]},
        {"name": "side", "camera": 1, "translation": [10, 0, 0], "rotation": _quat([0, 1, 0], 90)},
    ]  # fmt: skip
    w.cameras = [
        {"name": "front", "type": "perspective", "perspective": {"yfov": 0.6, "znear": 0.1}},
        {"name": "side", "type": "perspective",
         "perspective": {"yfov": 0.5, "znear": 0.2, "zfar": 100}},
    ]  # fmt: skip
    w.roots = [0, 3, 4]
    w.save(path)
    parent = np.eye(4)
    parent[:3, :3] = _rotation(parent_q) * np.array([2, 1, 0.5])
    parent[:3, 3] = [1, 2, 3]
    child = np.eye(4)
    child[:3, :3] = _rotation(child_q)
    child[:3, 3] = [0, 1, 0]
    mirror = np.diag([-1.0, 1, 1, 1])
    mirror[:3, 3] = [3, 0, 0]
    return s, (parent @ child, parent @ mirror)


def test_parts_carry_their_nodes_world_transforms_and_authored_normals(tmp_path):
    """Each primitive's positions are its node chain's transform of the file's (parent TRS
    with uneven scale times the child's); its normals the inverse transpose's of the
    file's normals, unit; tangents turn with the matrix and stay in the surface."""
    path = tmp_path / "two.glb"
    s, worlds = _two_node_file(path)
    asset = read_gltf(path)
    assert [p.name for p in asset.parts] == ["child/meshes[0]", "mirror/meshes[1]"]
    for part, world in zip(asset.parts, worlds, strict=True):
        want = s.positions @ world[:3, :3].T + world[:3, 3]
        np.testing.assert_allclose(part.positions, want, atol=1e-5)
        n = s.normals @ np.linalg.inv(world[:3, :3])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        np.testing.assert_allclose(part.normals, n, atol=1e-5)
        assert np.abs(np.sum(part.tangents[:, :3] * part.normals, 1)).max() < 1e-5


def test_a_mirroring_node_keeps_the_front_face_and_turns_the_tangent_sign(tmp_path):
    """A node with a negative determinant flips the winding back (glTF §3.7.4: the front
    face is then clockwise), so the triangles still face along their normals; the
    bitangent's sign turns with it."""
    path = tmp_path / "two.glb"
    _two_node_file(path)
    for k, sign in ((0, 1.0), (1, -1.0)):
        mesh = geometry.load_mesh(path, k)
        p, t = mesh.positions.astype(np.float64), mesh.indices.astype(np.int64)
        face = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
        assert np.all(np.sum(face * mesh.normals[t[:, 0]], 1) > 0)
        assert np.all(mesh.tangents[:, 3] == sign)


def test_authored_normals_are_kept_merged_or_in_parts(tmp_path):
    """A file whose every normal is +Y comes back +Y, merged and a part at a time (the
    reader used to recompute them from the faces)."""
    path = tmp_path / "up.glb"
    w = GlbWriter()
    _, prim = _sphere_primitive(None, up_normals=True)
    w.meshes.append([prim])
    w.nodes = [{"mesh": 0, "translation": [0, 5, 0]}, {"mesh": 0, "scale": [3, 3, 3]}]
    w.save(path)
    for part in (None, 0, 1):
        n = geometry.load_mesh(path, part).normals
        np.testing.assert_allclose(n, np.tile([0, 1, 0], (len(n), 1)), atol=1e-6)


def test_a_file_without_normals_gets_crease_normals_and_keeps_its_uv(tmp_path):
    """No NORMAL: a cube's faces come out flat (vertices split at its edges), each new
    vertex keeping the texture coordinate of the one it was split from."""
    cube = geometry.cube()
    uv = cube.positions[:, :2] * 0.1 + 0.5
    w = GlbWriter()
    w.meshes.append([Primitive({"POSITION": cube.positions, "TEXCOORD_0": uv}, cube.indices)])
    w.nodes = [{"mesh": 0}]
    w.save(tmp_path / "cube.glb")
    mesh = geometry.load_mesh(tmp_path / "cube.glb", 0)
    assert len(mesh.positions) == 24
    face = np.abs(mesh.normals).max(1)
    np.testing.assert_allclose(face, 1.0, atol=1e-6)
    np.testing.assert_allclose(mesh.uv, mesh.positions[:, :2] * 0.1 + 0.5, atol=1e-6)


def test_tangents_are_made_from_uv_where_a_normal_map_needs_them(tmp_path):
    """A normal-mapped primitive without TANGENT gets unit tangents orthogonal to its
    normals, pointing along +u (here u = x on a flat grid facing +z)."""
    k = np.arange(4, dtype=np.float32)
    gx, gy = np.meshgrid(k, k)
    pos = np.stack([gx.ravel(), gy.ravel(), np.zeros(16)], 1).astype(np.float32)
    uv = pos[:, :2] / 3
    cells = [(i, j) for j in range(3) for i in range(3)]
    idx = np.array([[i + 4 * j, i + 1 + 4 * j, i + 4 * (j + 1)] for i, j in cells])
    w = GlbWriter()
    attrs = {"POSITION": pos, "NORMAL": np.tile([0, 0, 1.0], (16, 1)), "TEXCOORD_0": uv}
    w.meshes.append([Primitive(attrs, idx, 0)])
    w.images.append(np.full((2, 2, 4), 128, np.uint8))
    w.materials.append({"normalTexture": {"index": 0, "scale": 0.5}})
    w.nodes = [{"mesh": 0}]
    w.save(tmp_path / "grid.glb")
    mesh = geometry.load_mesh(tmp_path / "grid.glb", 0)
    used = np.unique(mesh.indices)  # (the last corner is in no triangle)
    want = np.tile([1, 0, 0], (len(used), 1))
    np.testing.assert_allclose(mesh.tangents[used, :3], want, atol=1e-6)
    assert mesh.surface.normal_scale == 0.5 and mesh.surface.normal_map is not None


def test_materials_textures_and_cameras_come_from_the_file(tmp_path):
    path = tmp_path / "two.glb"
    _two_node_file(path)
    asset = read_gltf(path)
    red = asset.material(asset.parts[0])
    assert red.name == "red" and red.base_colour == (0.8, 0.1, 0.1, 1.0)
    assert (red.metallic, red.roughness) == (0.0, 0.4)
    assert red.base_colour_map.texels.shape == (8, 8, 4)
    gold = asset.material(asset.parts[1])
    assert (gold.metallic, gold.roughness) == (1.0, 1.0)  # glTF's defaults
    front, side = asset.cameras
    assert front.eye == (0.0, 0.0, 10.0) and front.target == (0.0, 0.0, 9.0)
    assert math.isinf(front.far) and front.fov_y == pytest.approx(math.degrees(0.6))
    np.testing.assert_allclose(side.target, (9.0, 0.0, 0.0), atol=1e-12)  # turned to -x


def test_a_scene_file_makes_an_object_a_part_with_the_files_materials(tmp_path):
    from vkenv.scenefile import load_scene

    _two_node_file(tmp_path / "two.glb")
    (tmp_path / "s.toml").write_text(
        '[[objects]]\nmesh = "two.glb"\nposition = [0, 1, 0]\n'
        '[[objects]]\nmesh = "two.glb"\nmaterial = { model = "mirror", kr = "gold" }\n'
    )
    scene = load_scene(tmp_path / "s.toml")
    assert [(o.part, o.material.model, o.position) for o in scene.objects] == [
        (0, "pbr", (0, 1, 0)),
        (1, "pbr", (0, 1, 0)),
        (0, "mirror", (0.0, 0.0, 0.0)),
        (1, "mirror", (0.0, 0.0, 0.0)),
    ]
    red = scene.objects[0].material
    assert red.base_colour == pytest.approx((0.8, 0.1, 0.1)) and red.metallic == 0.0


def test_a_gltf_scene_uses_the_named_camera_or_frames_the_parts(tmp_path):
    from vkenv.scenefile import load_scene

    path = tmp_path / "two.glb"
    _two_node_file(path)
    assert load_scene(path).camera.eye == (0.0, 0.0, 10.0)
    side = load_scene(path, camera="side").camera
    assert side.eye == (10.0, 0.0, 0.0) and side.far == 100.0
    names = "no camera named 'top'; the file's cameras: 'front', 'side'"
    with pytest.raises(MeshError, match=names):
        load_scene(path, camera="top")
    w = GlbWriter()
    w.meshes.append([_sphere_primitive(None)[1]])
    w.nodes = [{"mesh": 0, "translation": [100, 0, 0], "scale": [10, 10, 10]}]
    w.save(tmp_path / "nocam.glb")
    cam = load_scene(tmp_path / "nocam.glb").camera
    assert cam.target == pytest.approx((100.0, 0.0, 0.0), abs=1e-6)
    half = math.radians(cam.fov_y) / 2
    assert math.dist(cam.eye, cam.target) * math.sin(half) > 10.0  # the sphere in view


def test_with_mesh_puts_a_file_where_the_scenes_objects_were(tmp_path):
    from vkenv.scenefile import default_scene, with_mesh

    path = tmp_path / "two.glb"
    _two_node_file(path)
    scene = with_mesh(default_scene(), path)
    assert len(scene.objects) == 2 and {o.material.model for o in scene.objects} == {"pbr"}
    assert len({o.scale for o in scene.objects}) == 1


@pytest.mark.parametrize(
    ("mangle", "message"),
    [
        (lambda b: b[: len(b) // 2], "cannot read glTF|reaches past its buffer|header declares"),
        (lambda b: b"not a gltf", "cannot read glTF"),
    ],
    ids=["truncated", "garbage"],
)
def test_a_broken_file_is_one_line_naming_it(tmp_path, mangle, message):
    path = tmp_path / "two.glb"
    _two_node_file(path)
    bad = tmp_path / "bad.glb"
    bad.write_bytes(mangle(path.read_bytes()))
    with pytest.raises(MeshError, match=message) as err:
        geometry.load_mesh(bad, 0)
    assert str(bad) in str(err.value) and "\n" not in str(err.value)


def test_what_cannot_be_decoded_is_refused_by_name(tmp_path):
    import pygltflib

    path = tmp_path / "two.glb"
    _two_node_file(path)
    doc = pygltflib.GLTF2().load(str(path))
    doc.extensionsRequired = ["KHR_draco_mesh_compression"]
    doc.save_binary(str(tmp_path / "draco.glb"))
    with pytest.raises(MeshError, match="requires KHR_draco_mesh_compression"):
        read_gltf(tmp_path / "draco.glb")
    doc = pygltflib.GLTF2().load(str(path))
    doc.accessors[doc.meshes[0].primitives[0].indices].count += 3  # past its buffer
    doc.save_binary(str(tmp_path / "long.glb"))
    with pytest.raises(MeshError, match="reaches past its buffer"):
        read_gltf(tmp_path / "long.glb")
    with pytest.raises(SceneError, match="part needs a glTF mesh"):
        from vkenv.scene import SceneObject
        from vkenv.scenefile import scene_from_dict

        scene_from_dict({"objects": [{"mesh": "x.obj", "part": 1}]})
        SceneObject()


def test_normalised_and_strided_accessors_decode_as_the_specification_says(tmp_path):
    """TEXCOORD_0 as normalised unsigned shorts, interleaved with a byte stride: decoded
    to [0, 1] and read at its stride."""
    import pygltflib

    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    uv16 = np.array([[0, 0], [65535, 0], [0, 32768]], np.uint16)
    inter = np.zeros(3, dtype=[("uv", "<u2", 2), ("pad", "<u4")])
    inter["uv"] = uv16
    blob = pos.tobytes() + inter.tobytes()
    attributes = pygltflib.Attributes(POSITION=0, TEXCOORD_0=1)
    doc = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0"),
        buffers=[pygltflib.Buffer(byteLength=len(blob))],
        bufferViews=[
            pygltflib.BufferView(buffer=0, byteOffset=0, byteLength=36),
            pygltflib.BufferView(buffer=0, byteOffset=36, byteLength=24, byteStride=8),
        ],
        accessors=[
            pygltflib.Accessor(
                bufferView=0, componentType=5126, count=3, type="VEC3", min=[0] * 3, max=[1] * 3
            ),
            pygltflib.Accessor(
                bufferView=1, componentType=5123, count=3, type="VEC2", normalized=True
            ),
        ],
        meshes=[pygltflib.Mesh(primitives=[pygltflib.Primitive(attributes=attributes)])],
        nodes=[pygltflib.Node(mesh=0)],
        scenes=[pygltflib.Scene(nodes=[0])],
    )
    doc.set_binary_blob(blob)
    doc.save_binary(str(tmp_path / "strided.glb"))  # (attributes: POSITION 0, TEXCOORD_0 1)
    part = read_gltf(tmp_path / "strided.glb").parts[0]
    np.testing.assert_allclose(part.uv, [[0, 0], [1, 0], [0, 32768 / 65535]], atol=1e-9)


def test_the_shipped_asset_has_its_nodes_textures_and_cameras():
    """assets/models/showcase.glb (tools/make_gltf_asset.py): four parts under a node
    hierarchy, the tiles' three maps, the gold's metallic-roughness, two cameras; the knot,
    which has no TANGENT, gets tangents made from its UVs."""
    from vkenv.environment import assets_dir

    path = assets_dir() / "models" / "showcase.glb"
    asset = read_gltf(path)
    assert [p.name.split("/")[0] for p in asset.parts] == [
        "pedestal", "gold ball", "copper knot", "red ball"
    ]  # fmt: skip
    tiles = asset.material(asset.parts[0])
    assert set(tiles.maps()) == {"base_colour", "normal", "occlusion"}
    assert set(asset.material(asset.parts[1]).maps()) == {"metallic_roughness"}
    assert [c.name for c in asset.cameras] == ["front", "above"]
    knot = geometry.load_mesh(path, 2)
    assert knot.tangents is not None and np.all(np.isfinite(knot.tangents))
    # the knot is a child of "group" (turned -25° about y, scaled 0.8): its centre moved
    assert np.linalg.norm(knot.positions.mean(0) - [0.75, 0.14, -0.1]) < 0.1


def test_a_gltf_json_file_reads_its_buffers_and_images_beside_it_or_in_data_uris(tmp_path):
    """The .gltf form: a buffer in a .bin file whose name needs URI escaping, an image as a
    PNG beside it, and the same file with the buffer as a base64 data URI: the same part,
    normals and texture as the GLB."""
    import base64
    import io
    import json

    from PIL import Image

    glb = tmp_path / "two.glb"
    _two_node_file(glb)
    import pygltflib

    doc = pygltflib.GLTF2().load(str(glb))
    blob = doc.binary_blob()
    (tmp_path / "my data.bin").write_bytes(blob)
    view = doc.bufferViews[doc.images[0].bufferView]
    png = blob[view.byteOffset : view.byteOffset + view.byteLength]
    Image.open(io.BytesIO(png)).save(tmp_path / "tex.png")
    data = json.loads(doc.to_json())
    data["images"] = [{"uri": "tex.png"}]
    data["buffers"] = [{"byteLength": len(blob), "uri": "my%20data.bin"}]
    (tmp_path / "two.gltf").write_text(json.dumps(data))
    data["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
        blob
    ).decode("ascii")
    (tmp_path / "inline.gltf").write_text(json.dumps(data))
    want = read_gltf(glb)
    for name in ("two.gltf", "inline.gltf"):
        got = read_gltf(tmp_path / name)
        np.testing.assert_array_equal(got.parts[1].positions, want.parts[1].positions)
        np.testing.assert_array_equal(got.parts[1].normals, want.parts[1].normals)
        tex = got.material(got.parts[0]).base_colour_map.texels
        np.testing.assert_array_equal(tex, want.material(want.parts[0]).base_colour_map.texels)
    (tmp_path / "tex.png").unlink()
    with pytest.raises(MeshError, match=r"images\[0\]: tex.png: no such file"):
        read_gltf(tmp_path / "two.gltf")


def test_what_is_ignored_is_said_once_in_a_note(tmp_path):
    """Emission, alpha blending, a texture transform, an animation: each a note naming the
    material or file (the render prints them), the rest of the file read."""
    import pygltflib

    path = tmp_path / "two.glb"
    _two_node_file(path)
    doc = pygltflib.GLTF2().load(str(path))
    doc.materials[0].emissiveFactor = [1.0, 0.5, 0.0]
    doc.materials[1].alphaMode = "BLEND"
    doc.materials[0].pbrMetallicRoughness.baseColorTexture.extensions = {
        "KHR_texture_transform": {"scale": [2, 2]}
    }
    doc.save_binary(str(tmp_path / "noted.glb"))
    notes = read_gltf(tmp_path / "noted.glb").notes
    assert "red: emission ignored (vkenv lights by the environment only)" in notes
    assert "gold: alphaMode BLEND drawn opaque" in notes
    assert "baseColor: KHR_texture_transform ignored" in notes
    mesh = geometry.load_mesh(tmp_path / "noted.glb", 0)
    assert "red: emission ignored (vkenv lights by the environment only)" in mesh.notes


def test_references_past_their_lists_are_one_line_not_a_traceback(tmp_path):
    """A node naming a mesh that is not there, a primitive's material past the list, a
    texture past the list: each one line naming the file; a node scaled to 0 is skipped
    with a note."""
    import pygltflib

    path = tmp_path / "two.glb"
    _two_node_file(path)
    edits = {
        "mesh": lambda d: setattr(d.nodes[1], "mesh", 9),
        "material": lambda d: setattr(d.meshes[0].primitives[0], "material", 7),
        "texture": lambda d: setattr(d.materials[0].pbrMetallicRoughness.baseColorTexture,
                                     "index", 5),
    }  # fmt: skip
    for name, edit in edits.items():
        doc = pygltflib.GLTF2().load(str(path))
        edit(doc)
        bad = tmp_path / f"{name}.glb"
        doc.save_binary(str(bad))
        with pytest.raises(MeshError) as err:
            read_gltf(bad)
        assert str(bad) in str(err.value) and "\n" not in str(err.value), name
    doc = pygltflib.GLTF2().load(str(path))
    doc.nodes[2].scale = [0, 0, 0]
    doc.save_binary(str(tmp_path / "flat.glb"))
    asset = read_gltf(tmp_path / "flat.glb")
    assert len(asset.parts) == 1 and any("collapses it" in n for n in asset.notes)
