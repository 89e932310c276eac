"""The package's structure, measured from its source (docs/architecture.md).

The layers and their order are held by import-linter's contracts (``lint-imports``, configured
in pyproject.toml and run by CI); this file measures what import-linter does not: import
circles between modules, the number of floors, module and function sizes, self-imports by the
absolute name, and the places that compare against a beam theory's name.

Every import counts, function-local ones included. A module's *floor* is one more than the
highest floor among the modules it imports (floor 1 imports nothing of the package); a
subpackage's ``__init__.py`` is see-through (an import of ``efn_jax._core`` is an import of
nothing, since those files only hold a docstring). Floors are counted twice: between modules
(every file a room), and between the layers (each subpackage one room, as the layers contract
sees them).

``python tests/test_architecture.py`` prints the figures.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "efn_jax"
#: Limits of the architecture issue (#21).
MAX_MODULE_LINES = 700
MAX_FUNCTION_LINES = 100
MAX_LAYER_FLOORS = 7
#: Strings that name a beam theory; comparing against them belongs to the parse layer only.
BEAM_THEORY_NAMES = {"euler-bernoulli", "timoshenko", "eb"}
MAX_BEAM_NAME_COMPARISONS = 2


def _modules() -> dict[str, Path]:
    """Dotted module name -> path, for every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (package ``__init__`` files see-through)."""
    modules = _modules()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(name, is_package, node)
                targets = [f"{base}.{alias.name}" for alias in node.names] + [base]
            for target in targets:
                if not target.startswith("efn_jax"):
                    continue
                # the longest module name that the target is or lies in
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    # see-through package files: an edge to a package means nothing (they hold no code),
    # except the top-level efn_jax/__init__.py, which re-exports the public surface.
    for name in graph:
        graph[name] = {t for t in graph[name] if t == "efn_jax" or not _is_package(modules[t])}
    return graph


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm: the import circles (components of more than one module)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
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
                out.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for v in graph:
        if v not in index:
            visit(v)
    return out


def floors(graph: dict[str, set[str]]) -> dict[str, int]:
    """Each node's floor, circles collapsed into one room."""
    component_of = {v: v for v in graph}
    for component in strongly_connected(graph):
        for v in component:
            component_of[v] = component[0]
    collapsed: dict[str, set[str]] = defaultdict(set)
    for v, targets in graph.items():
        collapsed[component_of[v]] |= {component_of[t] for t in targets} - {component_of[v]}
    memo: dict[str, int] = {}

    def floor(v: str) -> int:
        if v not in memo:
            memo[v] = 1 + max((floor(t) for t in collapsed[v]), default=0)
        return memo[v]

    return {v: floor(component_of[v]) for v in graph}


def layer_of(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else module


def layer_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = defaultdict(set)
    for v, targets in graph.items():
        out[layer_of(v)] |= {layer_of(t) for t in targets} - {layer_of(v)}
        out.setdefault(layer_of(v), set())
    return dict(out)


def function_lengths() -> list[tuple[int, str]]:
    """(lines, 'module:qualified.name') of every function and method, docstring included."""
    out = []
    for name, path in _modules().items():
        tree = ast.parse(path.read_text(encoding="utf-8"))

        def walk(node: ast.AST, prefix: str) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                    qualified = f"{prefix}{child.name}"
                    out.append((child.end_lineno - child.lineno + 1, f"{name}:{qualified}"))
                    walk(child, qualified + ".")
                elif isinstance(child, ast.ClassDef):
                    walk(child, f"{prefix}{child.name}.")

        walk(tree, "")
    return sorted(out, reverse=True)


def module_lengths() -> list[tuple[int, str]]:
    return sorted(
        (
            (len(path.read_text(encoding="utf-8").splitlines()), name)
            for name, path in _modules().items()
        ),
        reverse=True,
    )


def _names_a_theory(node: ast.AST) -> bool:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value.lower() in BEAM_THEORY_NAMES
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return any(_names_a_theory(element) for element in node.elts)
    return False


def beam_name_comparisons() -> list[str]:
    """Places (module:line) that compare a value against a beam theory's name."""
    out = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Compare) and any(
                _names_a_theory(side) for side in [node.left, *node.comparators]
            ):
                out.append(f"{name}:{node.lineno}")
            elif isinstance(node, ast.match_case) and _names_a_theory(
                getattr(node.pattern, "value", None) or ast.Constant(None)
            ):
                out.append(f"{name}:{node.pattern.lineno}")
    return sorted(out)


def self_imports() -> list[str]:
    """Modules of the package that import ``efn_jax`` by its absolute name."""
    out = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            absolute = (
                isinstance(node, ast.Import)
                and any(a.name.startswith("efn_jax") for a in node.names)
            ) or (
                isinstance(node, ast.ImportFrom)
                and node.level == 0
                and (node.module or "").startswith("efn_jax")
            )
            if absolute:
                out.append(f"{name}:{node.lineno}")
    return out


def figures() -> dict[str, object]:
    graph = import_graph()
    module_floors = floors(graph)
    layers = layer_graph(graph)
    return {
        "modules": len(graph),
        "circles": strongly_connected(graph),
        "module floors": max(module_floors.values()),
        "layer floors": max(floors(layers).values()),
        "layer circles": strongly_connected(layers),
        "largest modules": module_lengths()[:5],
        "longest functions": function_lengths()[:5],
        "functions over limit": sum(1 for n, _ in function_lengths() if n > MAX_FUNCTION_LINES),
        "beam-theory name comparisons": beam_name_comparisons(),
        "self-imports": self_imports(),
    }


def test_no_import_circle():
    assert strongly_connected(import_graph()) == []


def test_layer_floors():
    layers = layer_graph(import_graph())
    assert strongly_connected(layers) == []
    assert max(floors(layers).values()) <= MAX_LAYER_FLOORS


def test_no_self_import_by_absolute_name():
    assert self_imports() == []


def test_module_sizes():
    assert [m for m in module_lengths() if m[0] > MAX_MODULE_LINES] == []


def test_function_sizes():
    assert [f for f in function_lengths() if f[0] > MAX_FUNCTION_LINES] == []


def test_beam_theory_names_are_parsed_once():
    assert len(beam_name_comparisons()) <= MAX_BEAM_NAME_COMPARISONS


if __name__ == "__main__":
    for key, value in figures().items():
        print(f"{key}: {value}")
