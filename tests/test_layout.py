"""The package layout: layers import only downwards, no cycles, no ``benchmarks`` or ``sys.path``.

Every import counts, module-level or inside a function, so a cycle cannot hide behind a
lazy import.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "harvest_plan"

#: Layers from the bottom; a module may import its own layer and the ones below it.
LAYERS = (
    ("exceptions", "paths", "_validation", "_io", "_argparse", "_core"),
    ("robot",),
    ("scene",),
    ("collision",),
    ("planning",),
    ("harvest",),
    ("executive",),
    ("bench",),
    ("app",),
)
MAX_TOP_LEVEL_MODULES = 8


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every harvest_plan/benchmarks module a file imports, anywhere in it."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return {n for n in names if n.split(".")[0] in ("harvest_plan", "benchmarks")}


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for mod, path in files.items():
        deps = set()
        for name in _imports(path):
            # `from harvest_plan.x import y`: y is a module or a name in x.
            while name and name not in files and "." in name:
                name = name.rsplit(".", 1)[0]
            if name in files and name != mod and name != "harvest_plan":
                deps.add(name)
            elif name.startswith("benchmarks"):
                deps.add(name)
        graph[mod] = deps
    return graph


def _layer(mod: str) -> int:
    part = mod.split(".")[1] if mod.count(".") else ""
    for i, layer in enumerate(LAYERS):
        if part in layer:
            return i
    raise AssertionError(f"{mod} is in no layer of tests/test_layout.py")


def import_floors(graph: dict[str, set[str]]) -> dict[str, int]:
    """Height of each module in the import graph (0: imports nothing of the package)."""
    floor: dict[str, int] = {}

    def visit(m: str) -> int:
        if m not in floor:
            floor[m] = 0  # placeholder breaks a cycle (reported by the cycle test)
            floor[m] = 1 + max((visit(d) for d in graph.get(m, ()) if d in graph), default=-1)
        return floor[m]

    for m in graph:
        visit(m)
    return floor


def test_the_package_never_imports_benchmarks_or_edits_sys_path() -> None:
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        assert "sys.path.insert" not in text and "sys.path.append" not in text, path
        assert not any(n.startswith("benchmarks") for n in _imports(path)), path


def test_no_import_cycles() -> None:
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                cycle = stack[stack.index(d) :] + [d]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if d in graph and d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_lower_layers_never_import_higher_ones() -> None:
    graph = _graph()
    bad = [
        f"{m} -> {d}"
        for m, deps in graph.items()
        if m != "harvest_plan"
        for d in deps
        if d.startswith("harvest_plan.") and _layer(d) > _layer(m)
    ]
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def test_few_modules_directly_in_the_package() -> None:
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(top) <= MAX_TOP_LEVEL_MODULES, top


def test_every_subpackage_says_what_it_holds() -> None:
    for init in PACKAGE.glob("*/__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and len(doc) > 20, init


def test_the_floor_count_is_computed_from_a_real_graph() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": set(), "d": {"c"}}
    assert import_floors(graph) == {"a": 2, "b": 1, "c": 0, "d": 1}
