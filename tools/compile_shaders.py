#!/usr/bin/env python3
"""Compile shaders/glsl/ to shaders/spv/ with glslang, validate with spirv-val.

    python3 tools/compile_shaders.py           # compile what changed
    python3 tools/compile_shaders.py --force   # compile everything
    python3 tools/compile_shaders.py --check   # exit 1 if any .spv is stale or missing

`shaders/spv/manifest.json` records, for each program, the SHA-256 of its sources (the
stage file and the files it includes) and of the SPIR-V made from them, and the program's
interface as SPIR-V reflection (`spirv-cross --reflect`) sees it: descriptor bindings,
push-constant bytes, uniform block sizes and specialisation constant ids. tests/test_shaders.py
holds the Python side against that interface. `--check` needs neither glslang nor
spirv-cross, so CI can run it anywhere.

The renderer's graphics stages (reflect, skybox, gbuffer) are also compiled as the variants
`vkenv.variants` tables, each with its defines (``-DLAYERED -DLAYERED_VERT`` for
``NAME.layered.vert``): the sphere ray-cast per pixel (``analytic``, analytic.glsl), the
glTF material (``pbr``), traced reflections (``traced``, ``traced.rq`` by ray queries), and
the six faces of a dynamic cube map drawn in one render pass over a six-layer target
(``layered``: each draw instanced once a face, instance f to layer f; ``multiview``: the
faces as the six views of a multiview pass, for a device without layered drawing).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
GLSL = ROOT / "shaders" / "glsl"
SPV = ROOT / "shaders" / "spv"
MANIFEST = SPV / "manifest.json"
STAGE_SUFFIXES = (".vert", ".frag", ".comp")
TARGET_ENV = "vulkan1.1"
_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


class Program:
    """One SPIR-V program: a stage file compiled with some defines (each also as
    DEFINE_VERT or DEFINE_FRAG by stage), named ``name``."""

    def __init__(self, stage: Path, name: str | None = None, defines: tuple[str, ...] = ()):
        self.stage = stage
        suffix = stage.suffix[1:].upper()
        self.defines = tuple(x for d in defines for x in (d, f"{d}_{suffix}"))
        self.name = name or stage.name
        # ray queries need SPIR-V 1.4 (Vulkan 1.2)
        self.target_env = "vulkan1.2" if "RAY_QUERY" in defines else TARGET_ENV


def programs() -> list[Program]:
    """Every stage file as it is, and the variants of `vkenv.variants` (the one table the
    renderer names its programs from)."""
    from vkenv.variants import compiled

    stages = sorted(p for p in GLSL.iterdir() if p.suffix in STAGE_SUFFIXES)
    out = {s.name: Program(s) for s in stages}
    for name, (stage, defines) in compiled().items():
        if name not in out:
            out[name] = Program(GLSL / stage, name, defines)
    return sorted(out.values(), key=lambda p: p.name)


def sources(stage: Path) -> list[Path]:
    """The stage file and everything it includes, transitively, in a stable order."""
    seen: list[Path] = []
    todo = [stage]
    while todo:
        p = todo.pop(0)
        if p in seen:
            continue
        seen.append(p)
        todo += [p.parent / inc for inc in _INCLUDE.findall(p.read_text())]
    return seen


def source_hash(prog: Program) -> str:
    h = hashlib.sha256()
    for d in prog.defines:
        h.update(b"-D" + d.encode() + b"\0")
    for p in sources(prog.stage):
        h.update(p.relative_to(GLSL).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def compile_one(prog: Program, out: Path) -> None:
    glslang = shutil.which("glslangValidator")
    if glslang is None:
        sys.exit("glslangValidator not found: apt-get install glslang-tools")
    defines = [f"-D{d}" for d in prog.defines]
    env = prog.target_env
    cmd = [glslang, "-V", "--target-env", env, *defines, "-o", str(out), str(prog.stage)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        sys.exit(f"{prog.name}: glslang failed:\n{res.stdout}{res.stderr}")
    val = shutil.which("spirv-val")
    if val:
        res = subprocess.run(
            [val, "--target-env", env, str(out)], capture_output=True, text=True, check=False
        )
        if res.returncode != 0:
            sys.exit(f"{prog.name}: spirv-val failed:\n{res.stdout}{res.stderr}")


# spirv-cross's reflection lists, and vkenv's name of each descriptor kind.
DESCRIPTOR_KINDS = {
    "ubos": "uniform",
    "textures": "sampler",
    "images": "storage-image",
    "ssbos": "storage-buffer",
}
TYPE_BYTES = {
    "mat4": 64,
    "vec4": 16,
    "vec3": 12,
    "vec2": 8,
    "ivec2": 8,
    "float": 4,
    "int": 4,
    "uint": 4,
}


def interface(spv: Path) -> dict:
    """The program's interface from SPIR-V reflection."""
    cross = shutil.which("spirv-cross")
    if cross is None:
        sys.exit("spirv-cross not found: apt-get install spirv-cross")
    res = subprocess.run([cross, str(spv), "--reflect"], capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"{spv.name}: spirv-cross failed:\n{res.stdout}{res.stderr}")
    data = json.loads(res.stdout)
    bindings = sorted(
        [r["set"], r["binding"], kind, r["name"]]
        for key, kind in DESCRIPTOR_KINDS.items()
        for r in data.get(key, [])
    )
    push = 0
    for block in data.get("push_constants", []):
        last = data["types"][block["type"]]["members"][-1]
        push = max(push, last["offset"] + TYPE_BYTES[last["type"]])
    return {
        "bindings": bindings,
        "push_bytes": push,
        "uniform_blocks": {u["name"]: u["block_size"] for u in data.get("ubos", [])},
        "specialization": {c["name"]: c["id"] for c in data.get("specialization_constants", [])},
    }


def load_manifest() -> dict:
    return json.loads(MANIFEST.read_text()) if MANIFEST.is_file() else {}


MODELS_GLSL = GLSL / "models.glsl"


def models_text() -> str:
    from vkenv.models.glsl import models_glsl

    return models_glsl()


def check() -> int:
    manifest = load_manifest()
    stale = []
    if not MODELS_GLSL.is_file() or MODELS_GLSL.read_text() != models_text():
        stale.append("shaders/glsl/models.glsl: not what the material models make")
    names = {p.name for p in programs()}
    for prog in programs():
        entry = manifest.get(prog.name)
        spv = SPV / f"{prog.name}.spv"
        if entry is None or not spv.is_file():
            stale.append(f"{prog.name}: no compiled SPIR-V")
        elif entry["source_sha256"] != source_hash(prog):
            stale.append(f"{prog.name}: source changed since it was compiled")
        elif entry["spv_sha256"] != hashlib.sha256(spv.read_bytes()).hexdigest():
            stale.append(f"{prog.name}.spv: edited by hand or corrupt")
    stale += [f"{n}: compiled program has no source" for n in manifest if n not in names]
    for line in stale:
        print(f"stale: {line}")
    if stale:
        print("run: python3 tools/compile_shaders.py")
        return 1
    print(f"{len(names)} shader programs up to date")
    return 0


def build(force: bool) -> int:
    if not MODELS_GLSL.is_file() or MODELS_GLSL.read_text() != models_text():
        MODELS_GLSL.write_text(models_text())
        print("wrote shaders/glsl/models.glsl from vkenv/models")
    SPV.mkdir(parents=True, exist_ok=True)
    manifest = load_manifest()
    fresh = {}
    for prog in programs():
        digest = source_hash(prog)
        spv = SPV / f"{prog.name}.spv"
        old = manifest.get(prog.name)
        if not force and old and old["source_sha256"] == digest and spv.is_file():
            fresh[prog.name] = old
            continue
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / spv.name
            compile_one(prog, out)
            shutil.copyfile(out, spv)
        fresh[prog.name] = {
            "sources": [p.relative_to(GLSL).as_posix() for p in sources(prog.stage)],
            "defines": list(prog.defines),
            "source_sha256": digest,
            "spv_sha256": hashlib.sha256(spv.read_bytes()).hexdigest(),
            "interface": interface(spv),
        }
        print(f"compiled {prog.name} -> shaders/spv/{spv.name}")
    for name in set(manifest) - set(fresh):
        (SPV / f"{name}.spv").unlink(missing_ok=True)
    MANIFEST.write_text(json.dumps(fresh, indent=2, sort_keys=True) + "\n")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only report stale SPIR-V")
    ap.add_argument("--force", action="store_true", help="recompile every program")
    args = ap.parse_args()
    return check() if args.check else build(args.force)


if __name__ == "__main__":
    sys.exit(main())
