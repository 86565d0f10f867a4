"""The package keeps its layer order: every import, also those inside functions, goes down.

The order is the table of ``docs/architecture.md``: a room (a subpackage of ``cartpend_ocp``)
imports only the rooms listed for it, and no module imports another in a cycle. The top-level
``cartpend_ocp/__init__.py`` (the public API) and ``__main__`` may import any room; no room
imports the top-level package.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "cartpend_ocp"

BELOW = {
    "physics": set(),
    "scenario": {"physics"},
    "seed": {"physics", "scenario"},
    "nlp": {"physics", "scenario"},
    "check": {"physics", "scenario"},
    "solve": {"physics", "scenario", "seed", "nlp", "check"},
    "control": {"physics", "scenario", "nlp", "check", "solve"},
    "identify": {"physics", "scenario", "nlp", "check"},
    "viz": {"physics", "scenario", "seed", "check", "solve", "control", "identify"},
    "explore": {"physics", "scenario", "seed", "nlp", "check", "solve", "control", "viz"},
    "runs": {"physics", "scenario", "seed", "nlp", "check", "solve", "control", "identify", "viz"}
    | {"explore"},
    "cli": {"physics", "scenario", "seed", "nlp", "check", "solve", "control", "identify", "viz"}
    | {"explore", "runs"},
}
"""Each room and the rooms it may import (the rest of its own room aside)."""


def module_name(path: Path) -> str:
    """``cartpend_ocp.solve.api`` for ``cartpend_ocp/solve/api.py`` (packages by ``__init__``)."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path) -> list[tuple[int, str]]:
    """Every ``cartpend_ocp`` module ``path`` imports, with the line: top level and inside
    functions alike (``from cartpend_ocp.solve import api`` names ``cartpend_ocp.solve.api``
    when ``api`` is a module, else ``cartpend_ocp.solve``)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [
                (node.lineno, a.name) for a in node.names if a.name.startswith("cartpend_ocp")
            ]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] != "cartpend_ocp":
                continue
            for alias in node.names:
                target = f"{node.module}.{alias.name}"
                found.append((node.lineno, target if _is_module(target) else node.module))
    return found


def _is_module(name: str) -> bool:
    relative = Path(*name.split(".")[1:])
    return (PACKAGE / relative).with_suffix(".py").is_file() or (PACKAGE / relative).is_dir()


def room_of(name: str) -> str | None:
    """The room of a module name (None for the top-level package itself)."""
    parts = name.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in BELOW else None


MODULES = sorted(p for p in PACKAGE.rglob("*.py"))


def test_every_room_is_in_the_table():
    rooms = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert rooms == set(BELOW), "a room is missing from BELOW (and docs/architecture.md)"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_imports_go_down_the_layers(path: Path):
    mine = room_of(module_name(path))
    if mine is None:  # the public API and __main__
        return
    wrong = []
    for line, target in imported(path):
        theirs = room_of(target)
        if theirs is None:
            wrong.append(f"line {line}: imports the top-level package ({target})")
        elif theirs != mine and theirs not in BELOW[mine]:
            wrong.append(f"line {line}: {mine} imports {theirs} ({target})")
    assert not wrong, "\n".join(wrong)


def test_no_module_imports_in_a_cycle():
    graph = {module_name(p): {t for _, t in imported(p)} for p in MODULES}
    graph = {m: {t for t in targets if t in graph and t != m} for m, targets in graph.items()}
    cycles = [c for c in _strongly_connected(graph) if len(c) > 1]
    assert not cycles, f"import cycles: {cycles}"


def _strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's components of ``graph`` (module -> modules it imports)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_checker_sees_an_import_inside_a_function(tmp_path: Path):
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from cartpend_ocp.solve.api import solve_scenario\n")
    assert imported(source) == [(2, "cartpend_ocp.solve.api")]
