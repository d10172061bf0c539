"""The package's import graph: no cycles (function-level imports included) and the one-way flow of docs/architecture.md."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "actuator_bench"


def _modules() -> dict[str, Path]:
    out = {}
    for f in ROOT.rglob("*.py"):
        parts = f.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = f
    return out


def import_graph() -> dict[str, set[str]]:
    """module -> the package modules it imports anywhere in its source (module level or inside functions)."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        package = m if f.name == "__init__.py" else m.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                # "from pkg import sub" is an edge to the submodule; "from mod import name" to the module
                names = [f"{target}.{a.name}" if f"{target}.{a.name}" in mods else target for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            graph[m] |= {n for n in names if n in mods and n != m}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every elementary cycle, each reported once from its smallest module name."""
    found: list[list[str]] = []

    def walk(start: str, node: str, path: list[str]) -> None:
        for nxt in sorted(graph[node]):
            if nxt == start:
                found.append(path + [start])
            elif nxt > start and nxt not in path:
                walk(start, nxt, path + [nxt])

    for m in sorted(graph):
        walk(m, m, [m])
    return found


def reach(graph: dict[str, set[str]], start: str) -> set[str]:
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
PHYSICS = {"actuator_bench.plant.builder", "actuator_bench.plant.stepper", "actuator_bench.plant.native",
           "actuator_bench.plant.mjlog", "actuator_bench.runs.runner", "actuator_bench.runs.batch",
           "actuator_bench.studies.probes"}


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


def _room_table() -> list[tuple[set[str], set[str] | None]]:
    """(rooms, the imports the table lists or None for "everything") per row of docs/architecture.md's Rooms table."""
    text = (ROOT.parent / "docs" / "architecture.md").read_text()
    section = text.split("## Rooms", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 4 or not cells[1].startswith("`"):
            continue
        rooms = {f"actuator_bench.{m}" for m in re.findall(r"`([\w.]+)`", cells[1])}
        listed = None if "everything" in cells[3] else {f"actuator_bench.{m}" for m in re.findall(r"`([\w.]+)`", cells[3])}
        rows.append((rooms, listed))
    return rows


def test_the_room_table_lists_every_module_and_exactly_its_imports() -> None:
    g = import_graph()
    rows = _room_table()
    listed_rooms = set().union(*(r for r, _ in rows))
    assert listed_rooms == set(g) - {"actuator_bench"}, sorted(listed_rooms ^ (set(g) - {"actuator_bench"}))
    for rooms, listed in rows:
        if listed is None:
            continue
        actual = set().union(*(g[m] for m in rooms)) - rooms
        assert listed == actual, (sorted(rooms), "listed but not imported:", sorted(listed - actual),
                                  "imported but not listed:", sorted(actual - listed))
