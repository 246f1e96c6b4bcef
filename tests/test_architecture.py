"""The package's structure: layers without back edges, no import circles, files of one concept.

The import graph is read from the source with :mod:`ast` (every ``import`` statement, at module
level or inside a function), so the test sees the dependencies that a reader of the files sees.
docs/architecture.md draws the same layers.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: Each top-level part of the package and its layer. A module may import from a lower layer and
#: from its own part, never from a higher layer or a part beside it on the same layer. results/
#: sits above mlac/: it stores what the agent's part decides (``mlac.decision.Decision``), and the
#: agent's part never imports it.
LAYERS: dict[str, int] = {
    "flexhdp._version": 0,
    "flexhdp._lazy": 0,
    "flexhdp._types": 0,
    "flexhdp._kernel_cache": 0,
    "flexhdp._validation": 0,
    "flexhdp.errors": 0,
    "flexhdp.formats": 0,
    "flexhdp.argtypes": 0,
    "flexhdp.paper": 0,
    "flexhdp.provenance": 0,
    "flexhdp.config": 1,
    "flexhdp.envs": 1,
    "flexhdp.llr": 1,
    "flexhdp.seeds": 1,
    "flexhdp.mlac": 2,
    "flexhdp.reference": 2,
    "flexhdp.greedy": 2,
    "flexhdp.held_out": 2,
    "flexhdp.results": 3,
    "flexhdp.trial_state": 4,
    "flexhdp.training": 5,
    "flexhdp.baselines": 5,
    "flexhdp.experiment": 6,
    "flexhdp.agents": 7,
    "flexhdp.plotting": 7,
    "flexhdp.comparison": 7,
    "flexhdp.report": 8,
    "flexhdp.tuning": 9,
    "flexhdp.flying": 9,
    "flexhdp.cli": 10,
    "flexhdp.__main__": 11,
    "flexhdp": 12,
}

#: Source files allowed past MAX_LINES, each one concept that reads better whole.
LONG_FILES: dict[str, str] = {
    "flexhdp/mlac/agent.py": (
        "MLACAgent alone: its step's parts already live in step, settings, learning, targets,"
        " equations, episode, memories and imagination; what is left is the class that ties"
        " them together, and a part of it moved elsewhere would be read back through it"
    ),
}

MAX_LINES = 500


def _modules() -> dict[str, Path]:
    mods = {}
    for path in SRC.rglob("*.py"):
        parts = path.relative_to(SRC).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = path
    return mods


def _imports(name: str, path: Path, mods: dict[str, Path]) -> set[str]:
    """The project modules that ``name`` imports (a package's ``__init__`` counts as the package;
    ``from pkg import sub`` counts as an import of ``pkg.sub`` only)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name in mods)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            subs = {f"{module}.{a.name}" for a in node.names} & mods.keys()
            if subs:
                found.update(subs)
            if len(subs) < len(node.names) and module in mods:
                found.add(module)
    found.discard(name)
    return found


def _part(module: str) -> str:
    """The entry of LAYERS that ``module`` belongs to (its longest matching prefix)."""
    best = ""
    for part in LAYERS:
        if (module == part or module.startswith(part + ".")) and len(part) > len(best):
            best = part
    return best


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    mods = _modules()
    return {name: _imports(name, path, mods) for name, path in mods.items()}


def test_every_module_has_a_layer(graph: dict[str, set[str]]) -> None:
    assert [m for m in graph if not _part(m)] == []


def test_no_back_edges(graph: dict[str, set[str]]) -> None:
    bad = []
    for module, targets in graph.items():
        for target in targets:
            a, b = _part(module), _part(target)
            if a != b and LAYERS[a] <= LAYERS[b]:
                bad.append(f"{module} -> {target}")
    assert sorted(bad) == []


def _components(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of the import graph (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            found.append(_pop_component(stack, v))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def _pop_component(stack: list[str], root: str) -> list[str]:
    """The component ``root`` heads: the stack down to it, popped."""
    at = len(stack) - 1 - stack[::-1].index(root)
    component = sorted(stack[at:])
    del stack[at:]
    return component


def test_no_circles(graph: dict[str, set[str]]) -> None:
    # A module that imports its own package's __init__ closes a circle through the re-exports.
    circles = [c for c in _components(graph) if len(c) > 1]
    assert circles == []


def test_every_kernel_module_stamps_its_cache(graph: dict[str, set[str]]) -> None:
    # numba's stamp of a cached kernel is its own file; flexhdp._kernel_cache adds the sources
    # it can depend on, for the kernels defined after it was first imported
    kernels = {
        name
        for name, path in _modules().items()
        if "cache=True" in path.read_text(encoding="utf-8") and name != "flexhdp._kernel_cache"
    }
    assert len(kernels) > 20
    assert sorted(k for k in kernels if "flexhdp._kernel_cache" not in graph[k]) == []


def test_file_sizes() -> None:
    long = {
        str(p.relative_to(SRC)): n
        for p in SRC.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert {f: n for f, n in long.items() if f not in LONG_FILES} == {}
