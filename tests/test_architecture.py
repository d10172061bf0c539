"""The package's import graph (scripts/rooms_table.py's, which also generates docs/architecture.md's Rooms table): no
cycles (function-level imports included), the one-way flow of docs/architecture.md, and the table's generator."""

from __future__ import annotations

import functools
import importlib.util
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "actuator_bench"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(f"_arch_{name}", ROOT.parent / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: scripts/rooms_table.py: the import graph (also the docs' Rooms table, generated from it at build)
ROOMS = _script("rooms_table")


@functools.cache
def _parsed() -> tuple[dict[str, frozenset[str]], dict[str, frozenset[str]]]:
    """``scripts/rooms_table.py``'s reading of the package: its import graph and each module's outside imports,
    parsed once per test session (the package does not change meanwhile; frozen, so no test can alter it)."""
    graph, external = ROOMS.imports()
    return ({m: frozenset(d) for m, d in graph.items()}, {m: frozenset(d) for m, d in external.items()})


def import_graph() -> dict[str, frozenset[str]]:
    """module -> the package modules it imports anywhere in its source (module level or inside functions)."""
    return _parsed()[0]


def _components(graph: Mapping[str, Iterable[str]]) -> dict[str, int]:
    """module -> the index of its strongly connected component (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    comp: dict[str, int] = {}
    stack: list[str] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        while work:
            node, it = work[-1]
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    work.append((nxt, iter(sorted(graph.get(nxt, ())))))
                    break
                if nxt not in comp:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    while True:
                        m = stack.pop()
                        comp[m] = index[node]
                        if m == node:
                            break
    return comp


def cycles(graph: Mapping[str, Iterable[str]]) -> list[list[str]]:
    """Every elementary cycle, each reported once from its smallest module name.

    A cycle never leaves a strongly connected component, so the walk follows only the edges inside one:
    the same cycles as walking every path, without enumerating the paths of the acyclic rest."""
    comp = _components(graph)
    inside = {m: sorted(n for n in graph[m] if comp.get(n) == comp[m]) for m in graph}
    found: list[list[str]] = []

    def walk(start: str, node: str, path: list[str]) -> None:
        for nxt in inside[node]:
            if nxt == start:
                found.append(path + [start])
            elif nxt > start and nxt not in path:
                walk(start, nxt, path + [nxt])

    for m in sorted(graph):
        walk(m, m, [m])
    return found


def reach(graph: Mapping[str, Iterable[str]], start: str) -> set[str]:
    """Every module reachable from ``start`` (itself excluded unless on a cycle)."""
    seen: set[str] = set()
    todo = list(graph.get(start, ()))
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(graph.get(m, ()))
    return seen


def test_the_cycle_finder_finds_a_planted_cycle() -> None:
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(g) == [["a", "b", "c", "a"]]
    # two cycles sharing a module, a self-loop, and a cycle reached only through an acyclic part
    g = {"a": {"b"}, "b": {"a", "c"}, "c": {"b", "c"}, "d": {"e"}, "e": {"f"}, "f": {"e"}}
    assert cycles(g) == [["a", "b", "a"], ["b", "c", "b"], ["c", "c"], ["e", "f", "e"]]


def test_the_import_graph_has_the_edges_the_code_states() -> None:
    g = import_graph()
    # positive controls: a module-level import, a "from . import sub", and one inside a function body
    assert "actuator_bench.runs.runner" in g["actuator_bench.env"]
    assert "actuator_bench.plant.native" in g["actuator_bench.runs.runner"]
    assert "actuator_bench.studies.bench" in g["actuator_bench.cli.bench"]    # imported inside handle()


def test_no_import_cycle_in_the_package() -> None:
    found = cycles(import_graph())
    assert not found, "import cycles: " + "; ".join(" -> ".join(c) for c in found)


#: rooms that must not reach the physics or the run machinery (the controller side, the schema)
NO_PHYSICS = ("actuator_bench.control.laws", "actuator_bench.control.ops", "actuator_bench.control.observers",
              "actuator_bench.control.base", "actuator_bench.control.registry", "actuator_bench.control.sensors",
              "actuator_bench.config.scenario", "actuator_bench.errors",
              *(f"actuator_bench.control.kinds.{p.stem}" for p in sorted((ROOT / "control" / "kinds").glob("[!_]*.py"))))
PHYSICS = {"actuator_bench.plant.builder", "actuator_bench.plant.stepper", "actuator_bench.plant.batch",
           "actuator_bench.plant.native", "actuator_bench.plant.mjlog", "actuator_bench.runs.runner", "actuator_bench.runs.batch",
           "actuator_bench.studies.probes", "actuator_bench.studies.drive_probes"}


@pytest.mark.parametrize("room", NO_PHYSICS)
def test_the_controller_side_and_the_schema_never_import_the_physics(room: str) -> None:
    seen = reach(import_graph(), room) | {room}
    assert not (seen & PHYSICS), f"{room} reaches {sorted(seen & PHYSICS)}"
    src = (ROOT.parent / (room.replace(".", "/") + ".py")).read_text()
    assert "import mujoco" not in src and "from mujoco" not in src


def test_the_rooms_import_one_way() -> None:
    # registry -> scenario -> runner -> api -> env -> cli: never imported backwards (control below config)
    g = import_graph()
    chain = ["control.registry", "config.scenario", "runs.runner", "api", "env", "cli.app"]
    for i, low in enumerate(chain):
        above = {f"actuator_bench.{m}" for m in chain[i + 1:]}
        assert not (reach(g, f"actuator_bench.{low}") & above), (low, sorted(reach(g, f"actuator_bench.{low}") & above))


def test_nothing_imports_the_cli() -> None:
    g = import_graph()
    cli = {m for m in g if m == "actuator_bench.cli" or m.startswith("actuator_bench.cli.")}   # the package and its modules
    importers = sorted(m for m, deps in g.items() if deps & cli and m not in cli and m != "actuator_bench.__main__")
    assert importers == []


def test_the_rooms_table_is_every_module_with_its_imports_and_refuses_an_undescribed_one() -> None:
    """scripts/rooms_table.py (the docs' Rooms table, rendered at build by scripts/docs_hooks.py): one row per
    module with exactly its graph edges; a module without a description, or a description of no module, raises."""
    g, external = _parsed()
    rows = ROOMS.rooms_table(g, external).splitlines()[2:]
    assert len(rows) == len(g) - 1                                  # every module but the package itself
    row = next(r for r in rows if "| `control.laws` |" in r)
    assert row.endswith("| `control.ops` |"), row                  # its one package import
    assert next(r for r in rows if "| `plant.native` |" in r).endswith("| `errors` (and mujoco, ctypes) |")
    holds = dict(ROOMS.HOLDS)
    del holds["control.laws"]
    with pytest.raises(ROOMS.RoomsError, match="without a description: control.laws"):
        ROOMS.rooms_table(g, external, holds=holds)
    with pytest.raises(ROOMS.RoomsError, match="of no module: control.gone"):
        ROOMS.rooms_table(g, external, holds=ROOMS.HOLDS | {"control.gone": "x"})


#: issue 18's ceiling on a module's size: a module over this many lines holds more than one concept
MAX_MODULE_LINES = 800


def test_no_module_of_the_package_is_over_800_lines() -> None:
    sizes = {str(p.relative_to(ROOT)): len(p.read_text().splitlines()) for p in sorted(ROOT.rglob("*.py"))}
    assert len(sizes) > 50                                          # the package's modules were found
    over = {name: n for name, n in sizes.items() if n > MAX_MODULE_LINES}
    assert over == {}, f"modules over {MAX_MODULE_LINES} lines: {over}"
