#!/usr/bin/env python3
"""Mutation testing: does the suite catch realistic one-line bugs?

Each mutant below is one edit a developer could plausibly make by mistake — an exponent,
an off-by-one, a swapped sign, a forgotten flag, a wrong default — in the Python side or in
a shader. For each, a copy of the repository gets that one edit (shaders are recompiled),
the whole suite runs on the copy, stopping at the first failure, and the
mutant is *caught* when some test fails. The copies are made from the last commit
(``git archive HEAD``; ``--worktree`` takes the working tree as it is instead), so a run
measures one consistent snapshot, and the working tree is never touched.

    .venv/bin/python tools/mutate.py               # all mutants, prints the caught share
    .venv/bin/python tools/mutate.py -k tonemap    # only those whose name contains it
    .venv/bin/python tools/mutate.py --list        # list them
    .venv/bin/python tools/mutate.py -k probe --worktree --tests tests/test_probes.py

Why a hand-made list rather than a generator such as mutmut: a generated mutant set for this
code base is thousands of edits, most of them equivalent or trivially caught, and with a
60-second suite on two cores it would take days; these are the bugs worth a test each, and
every shader edit needs a recompile a generic Python tool cannot do. Equivalent mutants
(edits that cannot change any output) are left out: removing the shader tone map's final
clamp, for one, changes nothing, since every 8-bit target clamps on store. Exit status 1 when
the caught share is below ``--target`` (95 % by default).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str
    old: str
    new: str


MUTANTS = (
    # -- the prefiltered map: how it is built and how it is read -------------------------
    Mutant(
        "prefilter level mapping exponent",
        "vkenv/ggx.py",
        "return (level / (levels - 1)) ** p if levels > 1 else 0.0",
        "return (level / (levels - 1)) ** (p * 0.8) if levels > 1 else 0.0",
    ),
    Mutant(
        "prefilter lookup exponent",
        "vkenv/ggx.py",
        "return (float(self.levels - 1), 1.0 / self.exponent, float(self.first), 0.0)",
        "return (float(self.levels - 1), 0.6, float(self.first), 0.0)",
    ),
    Mutant(
        "prefilter lookup level count",
        "shaders/glsl/reflect.frag",
        "vec3 c = textureLod(prefiltered, str, max(pow(rough, m.y) * m.x - m.z, 0.0)).rgb;",
        "vec3 c = textureLod(prefiltered, str, max(pow(rough, m.y) * m.x, 0.0)).rgb;",
    ),
    Mutant(
        "prefilter level roughness shifted",
        "vkenv/gpu/prefilter.py",
        "rough = self.layout.roughness(k)",
        "rough = self.layout.roughness(min(k + 1, self.layout.levels - 1))",
    ),
    Mutant(
        "FIS level bias dropped",
        "shaders/glsl/ggx.glsl",
        "return max(0.5 * log2(omega_s / omega_p) + 1.0, 0.0);",
        "return max(0.5 * log2(omega_s / omega_p), 0.0);",
    ),
    Mutant(
        "GGX half-vector distribution",
        "shaders/glsl/ggx.glsl",
        "float c2 = (1.0 - xi.y) / (1.0 + (alpha * alpha - 1.0) * xi.y);",
        "float c2 = (1.0 - xi.y) / (1.0 + (alpha - 1.0) * xi.y);",
    ),
    Mutant(
        "environment lookup transposed",
        "vkenv/transforms.py",
        "    m = CONVENTIONS[convention] @ UP_AXES[up] @ turned.T",
        "    m = CONVENTIONS[convention] @ UP_AXES[up] @ turned",
    ),
    Mutant(
        "prefiltered level count",
        "vkenv/ggx.py",
        "    return max(1, chain - 1)",
        "    return max(1, chain - 2)",
    ),
    Mutant(
        "prefiltered levels in the plan",
        "vkenv/ggx.py",
        "    return replace(full, first=first, last=max(b for _, b in reads))",
        "    return replace(full, first=first, last=max(a for a, _ in reads))",
    ),
    # -- conventions: faces, equirect, reflection ------------------------------------------
    Mutant(
        "cube face +Y orientation",
        "shaders/glsl/cube_faces.glsl",
        "if (face == 2) return vec3(c.x, 1.0, c.y);",
        "if (face == 2) return vec3(c.x, 1.0, -c.y);",
    ),
    Mutant(
        "cube face +Z orientation",
        "shaders/glsl/cube_faces.glsl",
        "if (face == 4) return vec3(c.x, -c.y, 1.0);",
        "if (face == 4) return vec3(-c.x, -c.y, 1.0);",
    ),
    Mutant(
        "equirect centre on the GPU",
        "shaders/glsl/equirect_to_cube.glsl",
        "vec2 uv = vec2(0.5 + atan(d.x, -d.z) / (2.0 * PI)",
        "vec2 uv = vec2(0.5 + atan(d.x, d.z) / (2.0 * PI)",
    ),
    Mutant(
        "equirect centre on the CPU",
        "vkenv/cubemap.py",
        "u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi)",
        "u = 0.5 + np.arctan2(d[..., 0], d[..., 2]) / (2.0 * np.pi)",
    ),
    Mutant(
        "reflection to world space",
        "vkenv/uniforms.py",
        "from_eye = lookup @ m.inv_view",
        "from_eye = lookup @ m.view",
    ),
    Mutant(
        "normal matrix",
        "shaders/glsl/reflect.vert",
        "eye_normal = transpose(inverse(mat3(model_view))) * in_normal;",
        "eye_normal = mat3(model_view) * in_normal;",
    ),
    Mutant(
        "grazing normal tilt",
        "shaders/glsl/reflection.glsl",
        "vec3 tilted = normalize(n - (nv + GRAZING) * v);",
        "vec3 tilted = normalize(n + (nv + GRAZING) * v);",
    ),
    Mutant(
        "geometric normal faces away",
        "shaders/glsl/reflection.glsl",
        "s = away ? flipped : s;",
        "s = away ? s : flipped;",
    ),
    Mutant(
        "skybox near plane",
        "shaders/glsl/skybox.frag",
        "vec4 p = camera.inv_proj * vec4(ndc, 1.0, 1.0);",
        "vec4 p = camera.inv_proj * vec4(ndc.x, -ndc.y, 1.0, 1.0);",
    ),
    # -- colour ------------------------------------------------------------------------
    Mutant(
        "HDR tone map default",
        "vkenv/prepare.py",
        'return "aces" if env_hdr else "none"',
        'return "reinhard" if env_hdr else "none"',
    ),
    Mutant(
        "Reinhard curve", "shaders/glsl/tonemap.glsl", "x = x / (1.0 + x);", "x = x / (0.5 + x);"
    ),
    Mutant(
        "ACES coefficient",
        "shaders/glsl/tonemap.glsl",
        "x = (x * (2.51 * x + 0.03))",
        "x = (x * (2.51 * x + 0.3))",
    ),
    Mutant(
        "sRGB encode threshold",
        "vkenv/colour.py",
        "c <= 0.0031308, c * 12.92",
        "c <= 0.0031308, c * 12.0",
    ),
    Mutant(
        "negative radiance kept",
        "vkenv/envdata.py",
        "neg = (rgb < 0) & ~bad",
        "neg = (rgb < -1) & ~bad",
    ),
    # -- the mip chain and samplers ------------------------------------------------------
    Mutant(
        "blit source size",
        "vkenv/gpu/cube.py",
        "sw, dw = max(1, image.width >> (level - 1)), max(1, image.width >> level)",
        "sw, dw = max(1, image.width >> level), max(1, image.width >> level)",
    ),
    Mutant(
        "trilinear off",
        "vkenv/gpu/resources.py",
        "mipmapMode=mip_nearest if nearest else vk.VK_SAMPLER_MIPMAP_MODE_LINEAR,",
        "mipmapMode=mip_nearest,",
    ),
    # -- the plan ------------------------------------------------------------------------
    Mutant(
        "plan's image bytes per sample",
        "vkenv/formats.py",
        "return texels * layers * samples * FORMATS[name].texel_bytes",
        "return texels * layers * FORMATS[name].texel_bytes",
    ),
    Mutant(
        "skybox footprint margin",
        "vkenv/plan.py",
        "min(full, math.ceil(lod) + 2)",
        "min(full, math.ceil(lod) + 1)",
    ),
    Mutant(
        "footprint of a pixel",
        "vkenv/plan.py",
        "return max(1, math.ceil((math.pi / 2) / pixel))",
        "return max(1, math.ceil((math.pi / 4) / pixel))",
    ),
    Mutant(
        "cube shrink too far",
        "vkenv/plan.py",
        "while size > 2 * fit and size % 2 == 0:",
        "while size > fit and size % 2 == 0:",
    ),
    Mutant(
        "depth dropped for two objects",
        "vkenv/plan.py",
        'return True, "objects can hide each other or themselves"',
        'return False, "objects can hide each other or themselves"',
    ),
    Mutant(
        "pass order inverted",
        "vkenv/passes/base.py",
        "if q is not p and writes[q.name] & reads[p.name]",
        "if q is not p and reads[q.name] & writes[p.name]",
    ),
    Mutant(
        "open meshes culled",
        "vkenv/prepare.py",
        'closed=o.shape != "mesh" or closed_mesh(shapes[index]),',
        "closed=True,",
    ),
    # -- materials, schema ---------------------------------------------------------------
    Mutant(
        "material record field order",
        "vkenv/models/base.py",
        "    return (*m.kr, m.roughness, m.lod, 0.0, 0.0, 0.0)",
        "    return (*m.kr, m.lod, m.roughness, 0.0, 0.0, 0.0)",
    ),
    Mutant(
        "open range check",
        "vkenv/schema.py",
        "(spec.lo_open and v == spec.lo)",
        "(spec.lo_open and v < spec.lo)",
    ),
    Mutant(
        "mc filtered constant",
        "vkenv/models/mc.py",
        'return {"samples": m.samples, "filtered": int(m.filtered)}',
        'return {"samples": m.samples, "filtered": 1}',
    ),
    # -- the accuracy report's own metric ------------------------------------------------
    Mutant(
        "report RMSE",
        "vkenv/accuracy/measure.py",
        "rmse = float(np.sqrt(np.mean(err**2)))",
        "rmse = float(np.mean(np.abs(err)))",
    ),
    Mutant(
        "report relative RMSE",
        "vkenv/accuracy/measure.py",
        '"rel_rmse": rmse / max(mean_ref, 1e-30),',
        '"rel_rmse": rmse / max(mean_ref, 1.0),',
    ),
    # -- analytic spheres ------------------------------------------------------------------
    Mutant(
        "analytic far hit",
        "shaders/glsl/analytic.glsl",
        "float s = sc - sqrt(max(h2, 0.0) / dot(d, d));",
        "float s = sc + sqrt(max(h2, 0.0) / dot(d, d));",
    ),
    Mutant(
        "analytic sample position",
        "shaders/glsl/analytic.glsl",
        "const vec2 at[4] = vec2[4](vec2(-0.125, -0.375), vec2(0.375, -0.125),",
        "const vec2 at[4] = vec2[4](vec2(-0.125, 0.375), vec2(0.375, -0.125),",
    ),
    Mutant(
        "analytic normal matrix transposed",
        "shaders/glsl/reflect.frag",
        "vec3 normal = mat3(normal_x, normal_y, normal_z) * hit;",
        "vec3 normal = transpose(mat3(normal_x, normal_y, normal_z)) * hit;",
    ),
    Mutant(
        "analytic depth of the hull",
        "shaders/glsl/reflect.frag",
        "gl_FragDepth = depth;",
        "gl_FragDepth = gl_FragCoord.z;",
    ),
    Mutant(
        "analytic hull inside the sphere",
        "vkenv/geometry.py",
        "positions = inner.positions / (plane.min() * (1 - 1e-5))",
        "positions = inner.positions * 1.0",
    ),
    Mutant(
        "analytic samples not passed",
        "vkenv/uniforms.py",
        "return self._replace(raster_samples=samples, encode=int(encoded))",
        "return self._replace(raster_samples=1, encode=int(encoded))",
    ),
    Mutant(
        "encoded target's pipelines not told",
        "vkenv/framegraph.py",
        "constants.for_target(target.samples, target.encoded)",
        "constants.for_target(target.samples)",
    ),
    Mutant(
        "encode's exponent",
        "shaders/glsl/frame.glsl",
        "vec3 curve = 1.055 * pow(x, vec3(1.0 / 2.4)) - 0.055;",
        "vec3 curve = 1.055 * pow(x, vec3(1.0 / 2.2)) - 0.055;",
    ),
    Mutant(
        "encoded clear not encoded",
        "vkenv/gpu/target.py",
        "float32=encoded_clear(stored) if self.encoded else stored",
        "float32=stored",
    ),
    # -- dynamic maps: what light their faces hold ---------------------------------------
    Mutant(
        "probe faces clipped",
        "vkenv/prepare.py",
        'FACE_TONEMAP = "linear"',
        'FACE_TONEMAP = "none"',
    ),
    Mutant(
        "probe faces take the intensity",
        "vkenv/uniforms.py",
        "gain = 1.0 if face else",
        "gain = scene.environment.intensity if face else",
    ),
    Mutant(
        "probe maps read turned",
        "vkenv/uniforms.py",
        "    if not world_maps:\n        lookup[:3, :3]",
        "    if True:\n        lookup[:3, :3]",
    ),
    # -- inputs people bring (issue 21's blind spots) -------------------------------------
    Mutant(
        "box projection from outside the box",
        "shaders/glsl/frame.glsl",
        "float t = max(min(min(far_t.x, far_t.y), far_t.z), 0.0);",
        "float t = min(min(far_t.x, far_t.y), far_t.z);",
    ),
    Mutant(
        "mirror before the rotation",
        "vkenv/transforms.py",
        "m = np.diag([-1.0, 1.0, 1.0]) @ m",
        "m = m @ np.diag([-1.0, 1.0, 1.0])",
    ),
    Mutant(
        "device budget's share",
        "vkenv/budget.py",
        'return int(heap * DEFAULT_SHARE), "half the device\'s largest heap"',
        'return int(heap), "half the device\'s largest heap"',
    ),
    Mutant(
        "KTX2 declares a linear transfer",
        "vkenv/ktx2.py",
        "2 if srgb else 1,  # transfer: sRGB or linear",
        "1,  # transfer: sRGB or linear",
    ),
    Mutant(
        "vertical cross -Z upright",
        "vkenv/environment/layouts.py",
        "(1, 1, 0), (3, 1, 2)),",
        "(1, 1, 0), (3, 1, 0)),",
    ),
    Mutant(
        "crease angle halved",
        "vkenv/normals.py",
        "cos_limit = np.cos(np.radians(angle))",
        "cos_limit = np.cos(np.radians(angle / 2))",
    ),
    Mutant(
        "16-bit grey clipped",
        "vkenv/images/read.py",
        'WIDE_MODES = {"I;16": 65535,',
        'WIDE_MODES = {"I;16": 255,',
    ),
    Mutant(
        "every bright area a light",
        "vkenv/ggx.py",
        "if area[r] <= source_sr and total + counts[r] <= limit:",
        "if total + counts[r] <= limit:",
    ),
    Mutant(
        "lights not counted as work",
        "vkenv/passes/scene.py",
        "shading = m.spec.work(m) + (lights if m.spec.prefiltered else 0)",
        "shading = m.spec.work(m)",
    ),
    Mutant(
        "a swallowed signal stays lost",
        "vkenv/signals.py",
        "if isinstance(exc, Interrupted) and seen:",
        "if False:",
    ),
    Mutant(
        "a dead worker unseen",
        "vkenv/batch/pools.py",
        "dead = [p for p in procs if p.exitcode not in (None, 0)]",
        "dead = []",
    ),
    Mutant(
        "a sweep's files not in its digest",
        "vkenv/batch/sweep.py",
        "described = repr((scenes, tuple(aovs), dataset, _input_files(scenes))).encode()",
        "described = repr((scenes, tuple(aovs), dataset)).encode()",
    ),
    Mutant(
        "an equirect's size not following the picture",
        "vkenv/plan.py",
        'size, why = min(max(need, SHIPPED_SIZE), max(detail, SHIPPED_SIZE), MAX_CUBE_SIZE), ""',
        'size, why = min(SHIPPED_SIZE, max(detail, SHIPPED_SIZE), MAX_CUBE_SIZE), ""',
    ),
    Mutant(
        "an equirect's size past its own detail",
        "vkenv/plan.py",
        'size, why = min(max(need, SHIPPED_SIZE), max(detail, SHIPPED_SIZE), MAX_CUBE_SIZE), ""',
        'size, why = min(max(need, SHIPPED_SIZE), MAX_CUBE_SIZE), ""',
    ),
    Mutant(
        "a magnified backdrop unsaid",
        "vkenv/plan.py",
        "if not env.background or not why or 2 * size > shown:",
        "if not env.background or not why or 4 * size > shown:",
    ),
    Mutant(
        "a negative value read as a flag",
        "vkenv/cli/parser.py",
        'if _NEGATIVE.match(a) and before.startswith("--") and "=" not in before:',
        "if False:",
    ),
    Mutant(
        "a dataset's depth rounded down",
        "vkenv/batch/dataset.py",
        "return np.where(covered, np.maximum(np.rint(steps), 1), 0).astype(np.uint16)",
        "return np.where(covered, np.maximum(np.floor(steps), 1), 0).astype(np.uint16)",
    ),
    Mutant(
        "instant-ngp's offset the wrong way",
        "vkenv/batch/dataset.py",
        "offset = 0.5 - scale * (lo + hi) / 2",
        "offset = 0.5 + scale * (lo + hi) / 2",
    ),
    Mutant(
        "a sky keeps instant-ngp's small box",
        "vkenv/batch/dataset.py",
        "(128 if scene.environment.background or box is None else 1)",
        "(128 if box is None else 1)",
    ),
    Mutant(
        "the 16-bit depth range unchecked",
        "vkenv/batch/dataset.py",
        "    if deepest > limit:",
        "    if False:",
    ),
    Mutant(
        "variants share one folder",
        "vkenv/batch/sweep.py",
        'return "" if len(self.scenes) == 1 else f"variant_{variant:03d}"',
        'return ""',
    ),
    Mutant(
        "a frame's own field of view left out",
        "vkenv/batch/manifest.py",
        "        if not shared:\n            entry.update(_intrinsics(w, h, c.fov_y))",
        "        if False:\n            entry.update(_intrinsics(w, h, c.fov_y))",
    ),
    Mutant(
        "the frame limit after the cameras",
        "vkenv/batch/sweep.py",
        '    too_many(n * len(elevations), "orbit")\n',
        "\n",
    ),
    Mutant(
        "the command pool shared unlocked",
        "vkenv/gpu/commands.py",
        "with ctx.exclusive():  # the pool is the context's, shared by threads",
        "if True:  # the pool is the context's, shared by threads",
    ),
    Mutant(
        "a mirror's suns at alpha 0",
        "shaders/glsl/lights.glsl",
        "    alpha = max(alpha, 1e-4);\n",
        "\n",
    ),
    # -- the frame as passes ---------------------------------------------------------------
    Mutant(
        "a dynamic map not read",
        "vkenv/passes/scene.py",
        'if "probe-maps" in TECHNIQUES[p.technique].reads:  # reads its own dynamic map',
        "if False:",
    ),
    Mutant(
        "left-out passes unlisted",
        "vkenv/plan.py",
        "i if p not in culled else _culled(i) for p in prepared.passes for i in p.items(prepared)",
        "i if p not in culled else _culled(i) for p in kept for i in p.items(prepared)",
    ),
    Mutant(
        "a pass new materials need not built",
        "vkenv/framegraph.py",
        "kept = {p.name for p in self.passes} | {p.name for p in prepared.plan.passes}",
        "kept = {p.name for p in self.passes}",
    ),
    # -- traced reflections -----------------------------------------------------------------
    Mutant(
        "a traced ray starts on the wrong side of its surface",
        "shaders/glsl/trace.glsl",
        "return p + (dot(ng, d) >= 0.0 ? off : -off) * ng;",
        "return p + (dot(ng, d) >= 0.0 ? -off : off) * ng;",
    ),
    Mutant(
        "a rough lobe's weight without Smith's masking",
        "shaders/glsl/trace.glsl",
        "weight *= smith_g1(l, s.n, s.alpha);",
        "weight *= 1.0;",
    ),
    Mutant(
        "a hit seen from where the ray came, not from the ray",
        "shaders/glsl/trace.glsl",
        "view = -d;",
        "view = d;",
    ),
    Mutant(
        "a non-convex object cannot be hit by its own rays",
        "vkenv/trace.py",
        "hit |= {i for i in traced if not flags[i]}",
        "hit |= set()",
    ),
    Mutant(
        "the BVH splits where the surface area heuristic is worst",
        "vkenv/bvh.py",
        "mid[big] = cut[np.arange(len(sb)), np.argmin(cost, axis=1)]",
        "mid[big] = cut[np.arange(len(sb)), np.argmax(cost, axis=1)]",
    ),
    Mutant(
        "the heuristic cuts however deep the tree grows",
        "vkenv/bvh.py",
        "    big = (n >= 2 * SAH_CHUNKS) & (level + 2 + halvings <= MAX_DEPTH)",
        "    big = n >= 2 * SAH_CHUNKS",
    ),
    Mutant(
        "the last chunk's box leaves the last triangle out",
        "vkenv/bvh.py",
        "    idx = np.concatenate([bounds, eb[:, None]], axis=1).reshape(-1)",
        "    idx = np.minimum(np.concatenate([bounds, eb[:, None]], axis=1).reshape(-1), "
        "len(lo) - 2)",
    ),
    Mutant(
        "equal costs cut at the first chunk",
        "vkenv/bvh.py",
        "    cost *= 1.0 + 1e-9 * np.abs(np.arange(1, SAH_CHUNKS) - SAH_CHUNKS / 2)",
        "    cost *= 1.0",
    ),
    Mutant(
        "the plan reserves the nodes of a halved tree",
        "vkenv/bvh.py",
        "return triangles - 1 if leaf >= 3 else 2 * triangles - 1",
        "return (2 * triangles) // 3 if leaf >= 3 else 2 * triangles - 1",
    ),
    Mutant(
        "the objects' BVHs share their first node",
        "vkenv/bvh.py",
        "refs += np.where(inner, n_nodes, n_leaves).astype(np.uint32)",
        "refs += np.where(inner, 0, n_leaves).astype(np.uint32)",
    ),
    Mutant(
        "a convex object's rays see only itself",
        "vkenv/trace.py",
        "rays = 0xFF & ~instance if i in own else 0xFF",
        "rays = instance if i in own else 0xFF",
    ),
    Mutant(
        "dynamic maps leave the sky out without a background",
        "vkenv/passes/probe_build.py",
        "            draws.append(FullScreenDraw(sky))",
        "            draws += [FullScreenDraw(sky)] if prepared.plan.skybox else []",
    ),
    # -- hostile files and long work (issue 32) -----------------------------------------
    Mutant(
        "a glTF URI may leave the model's folder",
        "vkenv/gltf/document.py",
        "if not outside_allowed() and not file.is_relative_to(self.folder):",
        "if False:",
    ),
    Mutant(
        "a glTF accessor's declared count not counted against the budget",
        "vkenv/gltf/document.py",
        "components += count * WIDTH[a.type]",
        "components += 0",
    ),
    Mutant(
        "a batch worker does not watch its parent",
        "vkenv/batch/worker.py",
        "    _watch_parent(parent)\n",
        "",
    ),
    Mutant(
        "a closed object culled with the eye inside it",
        "vkenv/framegraph.py",
        "return self.prepared.objects[index].closed and index not in self.uncull",
        "return self.prepared.objects[index].closed",
    ),
    Mutant(
        "an analytic sphere seen from inside keeps its nearer hit",
        "shaders/glsl/analytic.glsl",
        "    if (!front) {\n        s = sc + sqrt",
        "    if (false) {\n        s = sc + sqrt",
    ),
    Mutant(
        "traced paths drawn in one chunk however many",
        "vkenv/trace.py",
        "            if pixels * RAY_WORK * rays <= SUBMIT_WORK:",
        "            if True:",
    ),
    Mutant(
        "a multisampled edge reads the compute pass's light whatever its centre shows",
        "shaders/glsl/reflect.frag",
        "bool mine = int(seen.y) - 1 == at.object && (seen.w > 0.5) == front;",
        "bool mine = true;",
    ),
    Mutant(
        "the compute pass finds the point on the ray through the pixel's corner",
        "shaders/glsl/trace_surfaces.comp",
        "vec2 ndc = (vec2(p) + 0.5) / vec2(pc.size) * 2.0 - 1.0;",
        "vec2 ndc = vec2(p) / vec2(pc.size) * 2.0 - 1.0;",
    ),
    Mutant(
        "the compute pass moves a pixel's paths by the ray a pixel right only",
        "shaders/glsl/trace_surfaces.comp",
        "s.dpy = to_world * ((unit_depth_ray(ndc + vec2(0.0, step.y)) - ray) * id.x);",
        "s.dpy = s.dpx;",
    ),
    Mutant(
        "a mesh's paths start where its point moved along the pixel, not where the eye's "
        "ray through the point meets it",
        "shaders/glsl/trace_pixel.glsl",
        "            s = surface_of(eye, moved - eye, h);",
        "            s = surface_of(eye, moved - eye, h);\n            s.p = moved;\n"
        "            s.n = ps.n;",
    ),
    Mutant(
        "a rough object traced from the surfaces by one path from the centre",
        "vkenv/trace.py",
        "(FLAG_PATHS if trace_samples(scene, objects, i) > 1 else 0)",
        "0",
    ),
    Mutant(
        "a pass's traced samples numbered as if it held one path",
        "shaders/glsl/trace_pixel.glsl",
        "uint index = pass * uint(TRACE_SAMPLES) + uint(k);",
        "uint index = pass + uint(k);",
    ),
    Mutant(
        "the paths' points with one dimension on both axes",
        "vkenv/samples.py",
        "y = owen_scramble(sobol_second(i), seed_hash(seed + 2))",
        "y = owen_scramble(_rev(i), seed_hash(seed + 2))",
    ),
    Mutant(
        "the shader's paths' points with one dimension on both axes",
        "shaders/glsl/samples.glsl",
        "uint y = owen_scramble(sobol_second(i), seed_hash(seed + 2u));",
        "uint y = owen_scramble(bitfieldReverse(i), seed_hash(seed + 2u));",
    ),
    Mutant(
        "the paths' points not scrambled by the pixel",
        "vkenv/samples.py",
        "x = owen_scramble(_rev(i), seed_hash(seed + 1))",
        "x = owen_scramble(_rev(i), seed_hash(seed * 0 + 1))",
    ),
    Mutant(
        "the pass's jitter not taken back from the paths' points",
        "shaders/glsl/trace_pixel.glsl",
        "pixel_point(key, index) - 0.5 + frame.exposure.zw",
        "pixel_point(key, index) - 0.5",
    ),
    Mutant(
        "the passes' jitter with one base on both axes",
        "vkenv/uniforms.py",
        "return (_radical_inverse(k + 1, 2) - 0.5, _radical_inverse(k + 1, 3) - 0.5)",
        "return (_radical_inverse(k + 1, 2) - 0.5, _radical_inverse(k + 1, 2) - 0.5)",
    ),
    Mutant(
        "instant-ngp's scale from the box's shortest side",
        "vkenv/batch/dataset.py",
        "scale = 0.8 / max(float((hi - lo).max()), 1e-9)",
        "scale = 0.8 / max(float((hi - lo).min()), 1e-9)",
    ),
    Mutant(
        "a bouncing ray's room lookup from the first surface",
        "shaders/glsl/trace.glsl",
        "            sum += w * mw * environment_light(o, d);",
        "            sum += w * mw * environment_light(first.p, d);",
    ),
    # -- light sampling (render.light_sampling = mis) ---------------------------------------
    Mutant(
        "the light's density without the face's |q|^3",
        "shaders/glsl/env_sampling.glsl",
        "return share * s * s * 0.25 * l * l * l;",
        "return share * s * s * 0.25;",
    ),
    Mutant(
        "the light's draws not turned back into the world",
        "shaders/glsl/trace.glsl",
        "return normalize(transpose(mat3(frame.env_from_world)) * e);",
        "return normalize(mat3(frame.env_from_world) * e);",
    ),
    Mutant(
        "the lobe's draws counted whole where the light draws too",
        "shaders/glsl/trace.glsl",
        "? power_weight(bsdf_pdf(lobe, d, lobe_pdf(lobe, d)),",
        "? 1.0 + 0.0 * max(0.0,",
    ),
    Mutant(
        "a light sample's shadow ray never traced",
        "shaders/glsl/trace.glsl",
        "if (b == BOUNCES || !trace_any(o, l, skip)) {",
        "if (true) {",
    ),
    Mutant(
        "the light's table by the texels' own luminance, not their footprints'",
        "vkenv/envlight.py",
        "weight = (_blurred(lum) * texel_solid_angles(size)).reshape(-1)",
        "weight = (lum * texel_solid_angles(size)).reshape(-1)",
    ),
    # -- glTF files and the pbr model ------------------------------------------------------
    Mutant(
        "glTF node transforms composed child first",
        "vkenv/gltf/__init__.py",
        "world = parent @ _node_matrix(node)",
        "world = _node_matrix(node) @ parent",
    ),
    Mutant(
        "glTF normals turned by the matrix, not its inverse transpose",
        "vkenv/gltf/primitives.py",
        "n = n[:, :3] @ np.linalg.inv(m3)  # the inverse transpose",
        "n = n[:, :3] @ m3.T",
    ),
    Mutant(
        "glTF mirrored node keeps its winding",
        "vkenv/gltf/primitives.py",
        "flip = mirrors(m3)  # a mirroring transform turns the front face (§3.7.4)",
        "flip = False",
    ),
    Mutant(
        "glTF base colour texture read as linear",
        "vkenv/models/pbr.py",
        '("base_colour", "rgba8-srgb"),',
        '("base_colour", "rgba8"),',
    ),
    # (f_avg's 21 made 20 moves a pixel by at most 0.1%: within the rounding the tests allow)
    Mutant(
        "pbr multiple scattering left out",
        "shaders/glsl/pbr.glsl",
        "multiple = material_vec4(2).a * ems * single * f_avg / (1.0 - ems * f_avg);",
        "multiple = vec3(0.0);",
    ),
    Mutant(
        "pbr multiscatter switch ignored",
        "shaders/glsl/pbr.glsl",
        "multiple = material_vec4(2).a * ems * single * f_avg / (1.0 - ems * f_avg);",
        "multiple = ems * single * f_avg / (1.0 - ems * f_avg);",
    ),
    Mutant(
        "pbr metal and dielectric mixed the wrong way",
        "shaders/glsl/pbr.glsl",
        "return pbr_layers(ao * mix(dielectric, metal_light, metal), hit);",
        "return pbr_layers(ao * mix(metal_light, dielectric, metal), hit);",
    ),
    Mutant(
        "pbr split-sum table read at n.v, not its square root",
        "shaders/glsl/pbr.glsl",
        "vec2 x = vec2(sqrt(clamp(nv, 0.0, 1.0)), rough);",
        "vec2 x = vec2(clamp(nv, 0.0, 1.0), rough);",
    ),
    Mutant(
        "pbr diffuse not reduced by the specular",
        "shaders/glsl/pbr.glsl",
        "vec3 dielectric = single * radiance + (multiple + base * (1.0 - single - multiple)) * e;",
        "vec3 dielectric = single * radiance + (multiple + base) * e;",
    ),
    Mutant(
        "pbr irradiance read without the environment's turn",
        "shaders/glsl/pbr.glsl",
        "vec3 e = textureLod(irradiance, env_lookup(mat3(camera.inv_view) * n), 0.0).rgb;",
        "vec3 e = textureLod(irradiance, mat3(camera.inv_view) * n, 0.0).rgb;",
    ),
    Mutant(
        "split-sum Fresnel exponent",
        "vkenv/pbr.py",
        "fc = (1 - np.clip(v_h, 0, 1)) ** 5",
        "fc = (1 - np.clip(v_h, 0, 1)) ** 4",
    ),
    Mutant(
        "irradiance convolution without the cosine",
        "vkenv/pbr.py",
        "out[lo : lo + chunk] = np.maximum(n32[lo : lo + chunk] @ dirs32.T, 0.0) @ energy32",
        "out[lo : lo + chunk] = (n32[lo : lo + chunk] @ dirs32.T > 0.0) @ energy32",
    ),
    # -- the frame graph and its executor --------------------------------------------------
    Mutant(
        "a pass's declared reads not brought to their use",
        "vkenv/frameuses.py",
        "        if use is None or a.resource in written or a.resource in ATTACHMENTS:",
        "        if True:",
    ),
    Mutant(
        "a read after a write taken for a read after a read",
        "vkenv/gpu/sync.py",
        "        if last == name and not new.writes:",
        "        if last == name:",
    ),
    Mutant(
        "an image barrier makes no earlier access visible",
        "vkenv/gpu/sync.py",
        "srcAccessMask=old.access,  # what the last use did, made visible",
        "srcAccessMask=0,  # what the last use did, made visible",
    ),
    Mutant(
        "an undeclared read let through",
        "vkenv/passes/base.py",
        "        if not got:\n            raise UndeclaredAccessError(",
        "        if False:\n            raise UndeclaredAccessError(",
    ),
    Mutant(
        "the surfaces' view depth of the wrong sign",
        "shaders/glsl/gbuffer.frag",
        "out_ids = vec4(-position.z, obj.params.x + 1.0,",
        "out_ids = vec4(position.z, obj.params.x + 1.0,",
    ),
    Mutant(
        "the surfaces' normal left in eye space",
        "shaders/glsl/gbuffer.frag",
        "out_normal = vec4(normalize(mat3(camera.inv_view) * n), 1.0);",
        "out_normal = vec4(n, 1.0);",
    ),
    Mutant(
        "the coat does not dim the base under it",
        "shaders/glsl/models/clearcoat.glsl",
        "return light * (1.0 - factor * fresnel) + factor * coat * radiance;",
        "return light + factor * coat * radiance;",
    ),
    Mutant(
        "the coat's strength read from the texture's green",
        "shaders/glsl/models/clearcoat.glsl",
        "float factor = clamp(c.x * texture(clearcoat_map, h.uv).r, 0.0, 1.0);",
        "float factor = clamp(c.x * texture(clearcoat_map, h.uv).g, 0.0, 1.0);",
    ),
    Mutant(
        "the coat's lobe read at the base's roughness",
        "shaders/glsl/models/clearcoat.glsl",
        "    vec2 ab = split_sum_at(nv, rough);",
        "    vec2 ab = split_sum_at(nv, material_vec4(0).a);",
    ),
    Mutant(
        "the coat's roughness factor not read from glTF",
        "vkenv/models/clearcoat.py",
        '"clearcoat_roughness": min(1.0, max(0.0, float(ext.clearcoatRoughnessFactor or 0.0))),',
        '"clearcoat_roughness": 0.0,',
    ),
    Mutant(
        "the lod model reads level 0",
        "shaders/glsl/models/lod.glsl",
        "    return lit(textureLod(env, h.str, material_vec4(1).x).rgb);",
        "    return lit(textureLod(env, h.str, 0.0).rgb);",
    ),
    Mutant(
        "the blend model's weights swapped",
        "shaders/glsl/models/blend.glsl",
        "    vec3 c = texture(env, h.str).rgb * (1.0 - h.roughness)",
        "    vec3 c = texture(env, h.str).rgb * h.roughness",
    ),
    Mutant(
        "the depth AOV without the object's number",
        "shaders/glsl/models/diagnostics.glsl",
        "    return vec4(-h.p.z, obj.params.x + 1.0, 0.0, 1.0);",
        "    return vec4(-h.p.z, 1.0, 0.0, 1.0);",
    ),
    Mutant(
        "a culled pass's memory still counted",
        "vkenv/plan.py",
        "    return replace(item, present=False, why=why, bytes=0)",
        "    return replace(item, present=False, why=why)",
    ),
    # -- the surfaces, an averaged picture's sum, the graph's maps -----------------------
    Mutant(
        "the surfaces' normal without the normal map",
        "vkenv/passes/gbuffer.py",
        "            vertex = p.variant  # its geometry, and a pbr mesh's uv and tangent",
        "            vertex = p.aov_variant",
    ),
    Mutant(
        "the sum's compensation dropped",
        "shaders/glsl/accumulate.comp",
        "    c += mix(lost, vec4(0.0), isinf(t));",
        "    c += vec4(0.0);",
    ),
    Mutant(
        "the sum not started afresh",
        "shaders/glsl/accumulate.comp",
        "    if (uint(frame.exposure.y) == 0u) {",
        "    if (uint(frame.exposure.y) == 1u) {",
    ),
    Mutant(
        "the sum never started afresh",
        "shaders/glsl/accumulate.comp",
        "    if (uint(frame.exposure.y) == 0u) {",
        "    if (uint(frame.exposure.y) == 4096u) {",
    ),
    Mutant(
        "a mirrored object's winding not turned",
        "vkenv/framegraph.py",
        "            clockwise=clockwise,",
        "            clockwise=False,",
    ),
    Mutant(
        "a mirrored object's winding not turned in OpenGL",
        "vkenv/gl/renderer.py",
        'ctx.front_face = "ccw" if p.mirrored else "cw"',
        'ctx.front_face = "cw"',
    ),
    Mutant(
        "a mirrored object's traced triangles not wound back",
        "vkenv/transforms.py",
        "    return np.ascontiguousarray(indices[:, ::-1]) if mirrors(model) else indices",
        "    return indices",
    ),
    Mutant(
        "a closed mesh from a file not culled",
        "vkenv/prepare.py",
        '                closed=o.shape != "mesh" or closed_mesh(shapes[index]),',
        '                closed=o.shape != "mesh",',
    ),
    Mutant(
        "an inside-out mesh counted closed",
        "vkenv/trace.py",
        "    return bool(volume > 0.0)",
        "    return bool(volume != 0.0)",
    ),
    Mutant(
        "auto keeps a CPU device's ray queries for a big scene",
        "vkenv/passes/trace.py",
        "        big = cpu and triangles >= CPU_RAY_QUERY_TRIANGLES",
        "        big = False",
    ),
    Mutant(
        "no barrier before a buffer is read",
        "vkenv/frameuses.py",
        "        out.append(BufferUseRecord(buf, BUFFER_STATES[last], after))",
        "        pass",
    ),
    Mutant(
        "a graph image's usage not from the declared uses",
        "vkenv/frameuses.py",
        "{IMAGE_USAGE[u] for u in declared if u in IMAGE_USAGE}",
        "{IMAGE_USAGE[u] for u in declared if u in IMAGE_USAGE and u != 'sampled'}",
    ),
    Mutant(
        "the estimate's halves odd against even passes",
        "vkenv/convergence.py",
        "return (jitter_pass >> 1) & 1",
        "return jitter_pass & 1",
    ),
    Mutant(
        "the halves' spread taken for the still's error unscaled",
        "vkenv/convergence.py",
        "scale = math.sqrt(na * nb) / (na + nb)",
        "scale = 1.0",
    ),
    Mutant(
        "a still stopped early read as render.accumulate's passes",
        "vkenv/renderer.py",
        "pixels = total.mean(done, frame.target.height, frame.target.width)",
        "pixels = total.mean(passes, frame.target.height, frame.target.width)",
    ),
    # -- the lobe's and light's Sobol draws, the denoiser ------------------------------
    Mutant(
        "every bounce pattern seeded as the start point's",
        "shaders/glsl/samples.glsl",
        "    if (dim != 0u) {",
        "    if (dim == 99u) {",
    ),
    Mutant(
        "the lobe drawn by a hash again",
        "shaders/glsl/trace.glsl",
        "sample_lobe(lobe, sobol_pair(key, index, 1u + 2u * uint(b)), weight, lifted)",
        "sample_lobe(lobe, random2(uvec3(key, z)), weight, lifted)",
    ),
    Mutant(
        "the denoiser's picture over the environment's pixels too",
        "vkenv/denoise.py",
        "result[..., :3] = np.where(covered, out, np.asarray(picture)[..., :3])",
        "result[..., :3] = out",
    ),
    Mutant(
        "the albedo guide read from the next object",
        "vkenv/denoise.py",
        "index = np.rint(objects).astype(np.int64)",
        "index = np.rint(objects).astype(np.int64) + 1",
    ),
    # -- traced glTF metal-rough surfaces (tests/test_traced_pbr.py) ----------------------
    Mutant(
        "the traced metal-rough Fresnel at n.v instead of v.h",
        "shaders/glsl/trace.glsl",
        "float vh = clamp(dot(s.v, normalize(s.v + l)), 0.0, 1.0);",
        "float vh = clamp(dot(s.v, s.n), 0.0, 1.0);",
    ),
    Mutant(
        "the traced dielectric's diffuse not weighted by what its specular leaves",
        "shaders/glsl/trace.glsl",
        "ms_d + bm.rgb * (1.0 - ss_d - ms_d)",
        "ms_d + bm.rgb",
    ),
    Mutant(
        "the traced lobe choice's density without the specular lobe's share",
        "shaders/glsl/trace.glsl",
        "float p = s.p_spec * g + (1.0 - s.p_spec) * max(dot(l, s.n), 0.0) / PI;",
        "float p = g + (1.0 - s.p_spec) * max(dot(l, s.n), 0.0) / PI;",
    ),
    Mutant(
        "the traced energy table read with its axes swapped",
        "shaders/glsl/trace.glsl",
        "vec2 ab = energy_ab(e, max(dot(n, v), 0.0), e.w);",
        "vec2 ab = energy_ab(e, e.w * e.w, sqrt(max(dot(n, v), 0.0)));",
    ),
    Mutant(
        "the traced metalness read from the texture's red channel",
        "shaders/glsl/trace.glsl",
        "bm.a = clamp(bm.a * mr.b, 0.0, 1.0);",
        "bm.a = clamp(bm.a * mr.r, 0.0, 1.0);",
    ),
    Mutant(
        "the traced metallic-roughness texture decoded as sRGB",
        "shaders/glsl/trace.glsl",
        "vec4 mr = map_read(objects.rec[OBJECT_VEC4 * i + 11], 0, at.uv, false);",
        "vec4 mr = map_read(objects.rec[OBJECT_VEC4 * i + 11], 0, at.uv, true);",
    ),
    Mutant(
        "the traced base colour texture read undecoded",
        "shaders/glsl/trace.glsl",
        "bm.rgb *= map_read(objects.rec[OBJECT_VEC4 * i + 10], 1, at.uv, true).rgb;",
        "bm.rgb *= map_read(objects.rec[OBJECT_VEC4 * i + 10], 1, at.uv, false).rgb;",
    ),
    Mutant(
        "a traced hit's texture coordinate from swapped barycentrics",
        "shaders/glsl/trace.glsl",
        "uv = (1.0 - h.bary.x - h.bary.y) * a.xy + h.bary.x * a.zw + h.bary.y * c;",
        "uv = (1.0 - h.bary.x - h.bary.y) * a.xy + h.bary.y * a.zw + h.bary.x * c;",
    ),
    Mutant(
        "the traced shaders told no object reads textures",
        "vkenv/tracemaps.py",
        "return int(metal_rough(scene)) | (2 if textured else 0)",
        "return int(metal_rough(scene))",
    ),
    Mutant(
        "a normal map's bitangent sign ignored (raster and traced)",
        "shaders/glsl/reflection.glsl",
        "vec3 b = cross(n, t) * (tangent.w < 0.0 ? -1.0 : 1.0);",
        "vec3 b = cross(n, t);",
    ),
    Mutant(
        "a traced normal map's scale ignored",
        "shaders/glsl/trace.glsl",
        "m.xy *= at.w;",
        "m.xy *= 1.0;",
    ),
    Mutant(
        "a traced normal map decoded as sRGB",
        "shaders/glsl/trace.glsl",
        "vec3 m = map_read(at, 0, uv, false).xyz * 2.0 - 1.0;",
        "vec3 m = map_read(at, 0, uv, true).xyz * 2.0 - 1.0;",
    ),
    Mutant(
        "a traced normal map's tangents left in the object's frame",
        "vkenv/tracemaps.py",
        "out[:, :3] = tan[:, :3] @ m3.T",
        "out[:, :3] = tan[:, :3]",
    ),
    Mutant(
        "a path whose point misses the object dropped, not started from the raster's point",
        "shaders/glsl/trace_pixel.glsl",
        "            if (!centre_met) {",
        "            if (!centre_met || points) {",
    ),
    Mutant(
        "a traced hit's normal map not read",
        "shaders/glsl/trace.glsl",
        "        bend_normals(s, hit_tangent(h));\n",
        "",
    ),
    Mutant(
        "the traced light draws weighed against the lobe's density alone",
        "shaders/glsl/trace.glsl",
        "float pb = bsdf_pdf(lobe, l, g);",
        "float pb = g;",
    ),
    Mutant(
        "the own truth's diffuse not dimmed by what its specular reflects",
        "vkenv/truth_pbr.py",
        "albedo = base * (1.0 - (0.04 * a + b)) * (1.0 - metal)",
        "albedo = base * (1.0 - metal)",
    ),
    Mutant(
        "a ray-cast sphere's paths all from the pixel's centre (no moves)",
        "shaders/glsl/pixel_surface.glsl",
        "    s.dpx = to_world * (ray_dx * -position.z);\n"
        "    s.dpy = to_world * (ray_dy * -position.z);",
        "    s.dpx = vec3(0.0);\n    s.dpy = vec3(0.0);",
    ),
    Mutant(
        "a ray-cast sphere's paths that miss it counted (as its point nearest the eye)",
        "shaders/glsl/trace_pixel.glsl",
        "                met = sphere_surface(ps.object, eye, moved - eye, s);",
        "                met = sphere_surface(ps.object, eye, moved - eye, s) || true;",
    ),
    # -- the traced clear coat (trace.glsl coat_of; the own truth's coat) ----------------
    Mutant(
        "the traced coat does not dim the base",
        "shaders/glsl/trace.glsl",
        "        base = base * s.coat_dim + coat;",
        "        base = base + coat;",
    ),
    Mutant(
        "the traced coat's Fresnel from the base's F0",
        "shaders/glsl/trace.glsl",
        "        float f = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * schlick;",
        "        float f = s.f0.g + (1.0 - s.f0.g) * schlick;",
    ),
    Mutant(
        "the traced lobe choice's density without the coat's share",
        "shaders/glsl/trace.glsl",
        "        p = s.p_coat * coat_pdf(s, l) + (1.0 - s.p_coat) * p;",
        "        p = coat_pdf(s, l) + (1.0 - s.p_coat) * p;",
    ),
    Mutant(
        "the traced coat's strength read from the coat texture's green",
        "shaders/glsl/trace.glsl",
        "        c.x *= map_read(objects.rec[i + 14], 0, at.uv, false).r;",
        "        c.x *= map_read(objects.rec[i + 14], 0, at.uv, false).g;",
    ),
    Mutant(
        "the traced coat's own normal map not read (the coat on the smooth normal)",
        "shaders/glsl/trace.glsl",
        "    s.nc = COAT_ON ? normal_mapped(s.object, COAT_NORMAL_MAP_AT, s.n, tangent, s.uv)"
        " : s.n;",
        "    s.nc = s.n;",
    ),
    Mutant(
        "the own truth's coat does not dim the base",
        "vkenv/truth_pbr.py",
        'value = s["kr"] * (value * s["coat_dim"] + coat)',
        'value = s["kr"] * (value + coat)',
    ),
    # -- the metal-rough BRDF one-sided, as the path tracer's (trace.glsl) ---------------
    Mutant(
        "a traced normal map turned from the viewer still reflects",
        "shaders/glsl/trace.glsl",
        "        s.facing = dot(back ? -at.n : at.n, v) > 0.0 ? 1.0 : 0.0;",
        "        s.facing = 1.0;",
    ),
    Mutant(
        "a metal-rough draw into the surface is lifted above it",
        "shaders/glsl/trace.glsl",
        "        weight = pdf > 0.0 ? bsdf_value(s, l, g) / pdf : vec3(0.0);",
        "        weight = pdf > 0.0 ? metal_rough_value(s, l, g) / pdf : vec3(0.0);",
    ),
    Mutant(
        "a mesh pixel's paths all start from the raster's point",
        "shaders/glsl/trace_pixel.glsl",
        "                met = trace_closest(eye, moved - eye, -1, h) && h.object == ps.object;",
        "                met = false;",
    ),
    Mutant(
        "tangents made from the uv only for the base's normal map, not the coat's",
        "vkenv/gltf/__init__.py",
        "        if material.bends_normals() and part.uv is not None:",
        "        if material.normal_map is not None and part.uv is not None:",
    ),
)

IGNORE = shutil.ignore_patterns(
    ".git", ".venv", "__pycache__", "test-output", ".pytest_cache", ".ruff_cache", "*.egg-info"
)


def snapshot(dest: Path, worktree: bool) -> Path:
    """The tree the mutants are made from: the last commit, or the working tree."""
    if not worktree:
        dest.mkdir(parents=True)
        archive = subprocess.run(
            ["git", "archive", "--format=tar", "HEAD"], cwd=ROOT, capture_output=True
        )
        if archive.returncode == 0:
            subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
            return dest
        shutil.rmtree(dest)
        print("mutate: not a git checkout; using the working tree", file=sys.stderr)
    shutil.copytree(ROOT, dest, ignore=IGNORE)
    return dest


def apply(copy: Path, m: Mutant) -> None:
    path = copy / m.path
    text = path.read_text()
    if text.count(m.old) != 1:
        raise SystemExit(f"mutant {m.name!r}: {m.path} holds its line {text.count(m.old)} times")
    path.write_text(text.replace(m.old, m.new))
    if m.path.startswith("shaders/glsl/"):
        res = subprocess.run(
            [sys.executable, "tools/compile_shaders.py"], cwd=copy, capture_output=True, text=True
        )
        if res.returncode != 0:
            raise SystemExit(f"mutant {m.name!r}: does not compile:\n{res.stdout}{res.stderr}")


def run_suite(copy: Path, timeout: float, tests: list[str]) -> tuple[bool, str]:
    """(caught, the first failing test or why); ``tests`` the pytest paths (all if empty)."""
    env = {**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1"}
    # the check that every mutant's line is still there fails in any mutant's copy (its
    # line is gone): left in, it "caught" every mutant the suite reached it with
    skip = "tests/test_architecture.py::test_every_mutant_still_applies"
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           "--deselect", skip, *tests]  # fmt: skip
    try:
        res = subprocess.run(
            cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return True, "timed out (counted as caught: the suite did not pass)"
    if res.returncode == 0:
        return False, "every test passed"
    failed = [ln for ln in res.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))]
    return True, failed[0] if failed else f"exit {res.returncode}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-k", default="", help="only mutants whose name contains this")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--target", type=float, default=0.95, help="caught share required")
    ap.add_argument("--timeout", type=float, default=600, help="seconds per mutant")
    ap.add_argument(
        "--worktree", action="store_true", help="mutate the working tree, not the last commit"
    )
    ap.add_argument(
        "--tests", nargs="*", default=[], help="run only these test paths (a quick look)"
    )
    args = ap.parse_args()
    chosen = [m for m in MUTANTS if args.k in m.name]
    if args.list:
        for m in chosen:
            print(f"{m.path}: {m.name}")
        return 0
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    caught, t0 = 0, time.perf_counter()
    survivors = []
    with tempfile.TemporaryDirectory(prefix="vkenv-mutants-") as tmp:
        base = snapshot(Path(tmp) / "base", args.worktree)
        for i, m in enumerate(chosen, 1):
            copy = Path(tmp) / f"m{i}"
            shutil.copytree(base, copy, ignore=IGNORE)
            apply(copy, m)
            hit, why = run_suite(copy, args.timeout, args.tests)
            caught += hit
            if not hit:
                survivors.append(m)
            print(
                f"[{i}/{len(chosen)}] {'caught  ' if hit else 'SURVIVED'} {m.name}: {why}",
                flush=True,
            )
            shutil.rmtree(copy, ignore_errors=True)
    share = caught / max(1, len(chosen))
    print(
        f"caught {caught} of {len(chosen)} mutants ({100 * share:.1f}%) in "
        f"{time.perf_counter() - t0:.0f} s"
    )
    for m in survivors:
        print(f"  survived: {m.name} ({m.path})")
    return 0 if share >= args.target else 1


if __name__ == "__main__":
    sys.exit(main())
