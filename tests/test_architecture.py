"""The layers, checked on the import graph (every import statement, function-level ones
included): only `vkenv.gpu` reaches the Vulkan bindings, and the GPU layer never reaches
up into the loaders, the scene or the renderer."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "vkenv"
VULKAN = ("vulkan", "vkenv.gpu.vk")
# What the GPU layer may import from the rest of vkenv: plain data and pure tables.
# Leaf modules the GPU layer may use: errors, formats, host data, GGX maths, progress bars.
GPU_MAY_IMPORT = {
    "vkenv.errors",
    "vkenv.formats",
    "vkenv.envdata",
    "vkenv.ggx",
    "vkenv.cubemap",
    "vkenv.progress",
    "vkenv.budget",  # the memory budget: a policy on numbers, no scene or loader
}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    return imports_of(path.read_text(), module_name(path), path.name == "__init__.py")


def imports_of(source: str, module: str, is_package: bool = False) -> set[str]:
    """Absolute names of every module ``source`` (the text of ``module``) imports
    (``from x import y`` gives both x and x.y, since y may be a module)."""
    package = module if is_package else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports(p) for p in PACKAGE.rglob("*.py")}


def reaches(name: str, targets: tuple[str, ...]) -> bool:
    return any(name == t or name.startswith(t + ".") for t in targets)


def test_only_the_gpu_package_imports_the_vulkan_bindings():
    offenders = {
        mod: sorted(n for n in names if reaches(n, VULKAN))
        for mod, names in graph().items()
        if not reaches(mod, ("vkenv.gpu",))
    }
    assert not {m: n for m, n in offenders.items() if n}


def test_the_gpu_layer_imports_no_loader_scene_or_renderer():
    bad = {}
    for mod, names in graph().items():
        if not reaches(mod, ("vkenv.gpu",)):
            continue
        up = {
            n.rsplit(".", 1)[0] if n.rsplit(".", 1)[0] in GPU_MAY_IMPORT else n
            for n in names
            if n.startswith("vkenv.") and not reaches(n, ("vkenv.gpu",))
        }
        up -= GPU_MAY_IMPORT
        if up:
            bad[mod] = sorted(up)
    assert not bad


def test_the_check_sees_a_violation():
    """The checker itself: a function-level relative import of the bindings' wrapper, as
    renderer.py had, and an absolute one."""
    hidden = "def close(self):\n    from .gpu.vk import vk\n    vk.vkDeviceWaitIdle(d)\n"
    assert reaches_any(imports_of(hidden, "vkenv.renderer"), VULKAN)
    assert reaches_any(imports_of("import vulkan as vk\n", "vkenv.plan"), VULKAN)
    assert not reaches_any(imports_of("from .gpu import Context\n", "vkenv.renderer"), VULKAN)
    assert "vkenv.environment" in imports_of("from ..environment import x\n", "vkenv.gpu.cube")


def reaches_any(names: set[str], targets: tuple[str, ...]) -> bool:
    return any(reaches(n, targets) for n in names)


def test_every_mutant_still_applies():
    """Each of tools/mutate.py's one-line bugs names a line its file holds exactly once:
    seven had gone stale as the code moved on (the run stops at a mutant that does not
    apply), so the mutation score quoted was not measuring them."""
    import importlib.util
    import sys

    root = PACKAGE.parent
    spec = importlib.util.spec_from_file_location("vkenv_mutate", root / "tools" / "mutate.py")
    mutate = importlib.util.module_from_spec(spec)
    sys.modules["vkenv_mutate"] = mutate  # dataclasses look their module up by name
    try:
        spec.loader.exec_module(mutate)
    finally:
        del sys.modules["vkenv_mutate"]
    stale = [
        (m.name, m.path) for m in mutate.MUTANTS if (root / m.path).read_text().count(m.old) != 1
    ]
    assert not stale, stale
