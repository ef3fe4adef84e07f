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
    "vkenv.colour",  # the sRGB transfer functions on arrays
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


# The decisions of the host stage: what prepare() and the plan compute, and the pass
# modules' own policy (which objects get dynamic maps, the box they are read in, ...).
# Once a `Prepared` exists, the frame reads its fields; it never asks again.
DECISION_MODULES = ("vkenv.prepare", "vkenv.plan", "vkenv.techniques", "vkenv.probing")
PASS_DECISIONS = {"split_of"}
# The methods that run after prepare(): building, updating and recording a frame; and
# every method of the classes that hold a prepared record (the frame, the facade).
FRAME_METHODS = {"check", "build", "update", "records", "draw_list", "per_frame", "work"}
HOLDERS = {"Frame", "Renderer"}


def _decision_names() -> set[str]:
    names = set(PASS_DECISIONS)
    for mod in DECISION_MODULES:
        path = PACKAGE.parent / (mod.replace(".", "/") + ".py")
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef):
                names.add(node.name)
    return names


def calls_after_prepare(source: str, decisions: set[str]) -> list[str]:
    """Calls of ``decisions`` inside the frame-building methods of ``source``'s classes,
    and anywhere in a module that is wholly below prepare() (``whole``)."""
    found = []
    tree = ast.parse(source)
    held = {
        id(f)
        for c in ast.walk(tree)
        if isinstance(c, ast.ClassDef) and c.name in HOLDERS
        for f in c.body
        if isinstance(f, ast.FunctionDef)
    }
    for node in ast.walk(tree):
        if not isinstance(node, ast.FunctionDef):
            continue
        if node.name in FRAME_METHODS | {"__init__"} or id(node) in held:
            for call in ast.walk(node):
                if isinstance(call, ast.Call):
                    f = call.func
                    name = f.id if isinstance(f, ast.Name) else getattr(f, "attr", "")
                    if name in decisions:
                        found.append(f"{node.name} calls {name}")
    return found


def test_nothing_after_prepare_calls_back_into_prepare_or_the_plan():
    """The frame (vkenv/framegraph.py), the passes' device side and the GPU layer read the
    `Prepared` record: no call of prepare()'s or the plan's functions, nor of the passes'
    own policy, once it exists (the renderer called back about a dozen times). The
    facade calls prepare() itself only to make a record: for a new scene, or new
    materials."""
    decisions = _decision_names()
    assert {"prepare", "make_plan", "shader_constants", "probed_objects"} <= decisions
    offenders = {}
    below = [
        PACKAGE / "framegraph.py",
        PACKAGE / "frameuses.py",
        *sorted((PACKAGE / "passes").glob("*.py")),
    ]
    for path in below:
        bad = calls_after_prepare(path.read_text(), decisions)
        if bad:
            offenders[path.name] = bad
    assert not offenders
    for path in [*below, *sorted((PACKAGE / "gpu").glob("*.py"))]:
        names = imports(path)
        up = {n for n in names if reaches(n, DECISION_MODULES)}
        # the record's types may be named (for annotations); nothing else
        allowed = {"vkenv.prepare", "vkenv.prepare.Prepared", "vkenv.plan", "vkenv.plan.Plan"}
        allowed |= {"vkenv.techniques", "vkenv.techniques.TECHNIQUES"}  # the registry's table
        assert up <= allowed, (path.name, up - allowed)
    renderer = (PACKAGE / "renderer.py").read_text()
    makes = ("calls prepare", "calls with_materials")  # a record for a new scene, materials
    calls = [c for c in calls_after_prepare(renderer, decisions) if not c.endswith(makes)]
    assert not calls, calls


def test_the_after_prepare_check_sees_a_violation():
    """The checker itself, on the call the renderer used to make when it built its
    light list."""
    snippet = (
        "class LightListPass:\n"
        "    def build(self, frame):\n"
        "        rows = lights_rows(frame.scene, frame.env, 64, True)\n"
    )
    assert calls_after_prepare(snippet, {"lights_rows"}) == ["build calls lights_rows"]
    assert not calls_after_prepare(snippet.replace("def build", "def items"), {"lights_rows"})
    # any method of the facade or the frame (the renderer's render() once called the
    # tone map's decision, resolve_tonemap)
    facade = snippet.replace("LightListPass", "Renderer").replace("def build", "def render")
    assert calls_after_prepare(facade, {"lights_rows"}) == ["render calls lights_rows"]


def test_modules_and_functions_stay_small():
    """No module of the package over 450 lines, no function over 60 (the renderer was
    one class of 724 lines, and its frame assembly one function of 88)."""
    big, long = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        src = path.read_text()
        if src.count("\n") > 450:
            big.append((path.name, src.count("\n")))
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 60:
                    long.append((path.name, node.name, n))
    assert not big and not long, (big, long)


def test_every_pass_lists_its_plan_items_and_declares_what_it_touches():
    """Each pass of the registry gives the plan at least one item whether kept or not (a
    pass added without items fails here, not silently in `vkenv plan`), and names only
    known resources; a pass without items is refused by the plan."""
    import pytest

    from vkenv import default_scene
    from vkenv.passes import PASSES, Pass
    from vkenv.passes.base import RESOURCES
    from vkenv.prepare import prepare

    prepared = prepare(default_scene())
    for p in PASSES:
        assert p.items(prepared), p.name
        assert set(p.reads(prepared)) | set(p.writes(prepared)) <= set(RESOURCES), p.name

    class Forgotten(Pass):
        name = "forgotten"

    with pytest.raises(NotImplementedError, match="forgotten"):
        prepare(default_scene(), passes=(*PASSES, Forgotten()))


def import_cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The circles of ``edges`` (module -> modules it imports): each strongly connected
    set of more than one module, sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def module_edges() -> dict[str, set[str]]:
    """The package's modules and what each imports of it, every import counted (at the
    top, in a function, under TYPE_CHECKING), a name resolved to the module holding it;
    the package's own root (its re-exports) left out."""
    g = graph()

    def module(name: str) -> str:
        while name and name not in g:
            name = name.rpartition(".")[0]
        return name

    return {
        m: {module(n) for n in names if module(n) not in ("", "vkenv", m)} for m, names in g.items()
    }


def test_no_module_of_the_package_imports_its_way_back_to_itself():
    """No circle in the import graph, lazy and type-only imports included (bvh and trace
    imported each other through a function's import; the passes, the planner, prepare
    and the techniques through the policy of dynamic maps and the types they share)."""
    assert not import_cycles(module_edges())


def test_the_cycle_check_sees_a_circle():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(edges) == [["a", "b", "c"]]
    assert not import_cycles({"a": {"b"}, "b": set()})


def test_the_gpu_layer_takes_no_prepared_record():
    """vkenv/gpu builds from plain data (sizes, arrays, instances), never from the host's
    `Prepared` record (the acceleration structures took it typed Any)."""
    found = []
    for path in sorted((PACKAGE / "gpu").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                names = [a.arg for a in (*node.args.args, *node.args.kwonlyargs)]
                if "prepared" in names:
                    found.append(f"{path.name}: {node.name}")
    assert not found
