"""The package's floors (docs/architecture.md): no import cycle, no import from a floor above.

The import graph is read from the source with `ast` (every `import` and `from ... import`,
module level and inside functions alike), so a lazy import cannot hide an upward edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "nauts_drake"

FLOORS = [
    ["signals", "io"],
    ["shipped"],
    ["negotiation"],
    ["spec"],
    ["world", "prediction"],
    ["sensors", "data"],
    ["estimation"],
    ["control"],
    ["baselines", "policies"],
    ["evaluation", "recording", "video", "mcap_logs"],
    ["diagram"],
    ["run"],
    ["jobs"],
    ["cli"],
]
"""Bottom first. A module may import from its own part (subject to the cycle check) and from
the parts on floors below its own; parts on one floor do not import each other."""
FLOOR = {part: k for k, parts in enumerate(FLOORS) for part in parts}


def ModuleName(path: Path) -> str:
    relative = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(relative.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def ImportGraph() -> dict[str, set[str]]:
    """module -> the package's modules it imports (a `from pkg import name` that names a
    submodule counts as importing that submodule)."""
    modules = {ModuleName(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
            else:
                continue
            edges.update(t for t in targets if t in modules and t != name)
        graph[name] = edges
    return graph


def Part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def Cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle():
    assert Cycles(ImportGraph()) == []


def test_every_part_has_a_floor():
    parts = {Part(m) for m in ImportGraph()} - {""}
    assert parts <= set(FLOOR), f"parts without a floor: {sorted(parts - set(FLOOR))}"


def test_no_import_reaches_up_or_sideways():
    wrong = []
    for module, edges in ImportGraph().items():
        if not Part(module):
            continue
        for target in edges:
            if Part(target) == Part(module) or not Part(target):
                continue
            if FLOOR[Part(target)] >= FLOOR[Part(module)]:
                wrong.append(f"{module} -> {target}")
    assert wrong == []


def test_the_cycle_finder_finds_a_cycle():
    """The check above could not pass by construction."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert Cycles(graph) == [["a", "b", "c"]]
