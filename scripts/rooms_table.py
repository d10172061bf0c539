"""The Rooms table of docs/architecture.md, generated from the package's import graph.

``python scripts/rooms_table.py`` prints the table (Markdown). The documentation site renders it at build
(``scripts/docs_hooks.py`` puts it where ``<!-- rooms-table -->`` stands in docs/architecture.md), so the
site's table cannot drift from the code: the rooms are the package's modules, each one's imports the
package modules its source imports anywhere (module level or inside functions, read with :mod:`ast`),
and only the "holds" column is written by hand, in :data:`HOLDS` below. A module of the package without
a description there, or a description of no module, is an error (:class:`RoomsError`), which fails
``mkdocs build --strict`` and this script.

:func:`import_graph` is also the graph ``tests/test_architecture.py`` checks (no cycles, the one-way rooms,
nothing imports the cli).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

#: the package the table describes
PACKAGE = Path(__file__).resolve().parents[1] / "actuator_bench"

#: the layers, bottom up, as the table groups them: a room's layer is its first dotted part (``control``,
#: ``config``, ...), ``bottom`` for the top-level helpers every layer may use, ``top`` for the rest of the
#: top level (``api``, ``env``, ``cli``, ``__main__``)
LAYERS = ("bottom", "control", "config", "plant", "judge", "outputs", "runs", "studies", "top")
BOTTOM = ("errors", "fields")

#: libraries outside the package whose import the table notes, "(and mujoco)": the physics engine, the
#: native callbacks' loader, the optional tuner
NOTED = ("mujoco", "ctypes", "optuna")

#: what each room holds (the hand-written column), in the table's order within each layer; keyed by the
#: module's name without the ``actuator_bench.`` prefix
HOLDS: dict[str, str] = {
    # bottom
    "errors": (
        "the exceptions that carry key, value and what is allowed (`ScenarioError`, `InputFileError`, "
        "`SimulationDiverged`)"),
    "fields": (
        "the field helper `param` every section is written with (default, unit, doc, bounds, choices, optional) and "
        "the numeric limits its bounds name"),

    # control
    "control": "the layer (its docstring)",
    "control.ops": "the elementwise operations, typed by a `Protocol`, for floats (one run) and arrays (a batch)",
    "control.laws": "the paper's equations (and LuGre, Archard) as pure functions of floats or arrays",
    "control.observers": (
        "μ̂ (eq 19–20, 46), ĵ (eq 22), ŵ (eq 25/34) and the compensators' observers: state + exact ZOH update"),
    "control.sensors": "the `sensors` section (`SensorsConfig`) and the encoders → `Measurement`",
    "control.reference": (
        "the `reference` section (one frozen dataclass per `reference.kind`) and the trajectory with exact "
        "derivatives; the `table` kind's CSV"),
    "control.nominal": "the `nominal` section (`NominalModel`): the designer's beliefs a controller may use",
    "control.base": (
        "what every kind is built on: the shared controller keys (`ControllerKeys`), `ControllerContext`, the "
        "controller protocol, `BuiltIn`, the linear-law terms (`LinearLaw`, `NoLinearModel`) and the `Kind` object"),
    "control.plugins": "plug-in controllers: `module:Name`, `file.py:Name`, entry points (`docs/api.md`)",
    "control.kinds": "the package of the built-in kinds, one module per family",
    "control.kinds.pd": "kinds `pd`, `coulomb_ff` and the compensators' PD base",
    "control.kinds.eq42": (
        "the paper's eq (42) kinds `paper`, `paper_smooth`, `paper_smooth_w` and `pd_equiv`; their observer and eq42 "
        "sections"),
    "control.kinds.pid": "kinds `pid`, `pid_ff` (`PID`, `PIDFF`) and their tuning rule",
    "control.kinds.lugre": "kind `lugre`: PD + the LuGre observer",
    "control.kinds.friedland_park": "kind `friedland_park`: PD + the adaptive Coulomb observer",
    "control.kinds.dob": "kind `dob`: PD + the disturbance observer",
    "control.kinds.backlash_inverse": "kind `backlash_inverse`: PD + the smooth dead-zone inverse",
    "control.kinds.backlash_servo": (
        "kind `backlash_servo`: the backlash-aware dual-encoder servo (dead-zone inverse + collocated motor servo + "
        "speed-gated integral)"),
    "control.kinds.identification": "the experiment kind `identification`: the servo `actuator-bench identify` runs",
    "control.kinds.emps": "kind `emps`: the EMPS benchmark's loop (the one implementation of its law)",
    "control.registry": (
        "**the** list of kinds: `BUILT_IN` (one line per kind), `register` (refuses duplicates), the controller "
        "section `ControllerConfig` derived from it, who reads which key, compare's kinds, the docs' table"),

    # config
    "config": "the layer (its docstring: what it holds and may import)",
    "config.yamlio": "YAML in and out: the safe loader/dumper (no tags, timestamps, aliases; size limits)",
    "config.sections": (
        "the typed sections (`SimConfig`, `PlantConfig`, `MetricsConfig`, ...) and `ScenarioSections` composing them "
        "with the sections control owns (sensors, reference, nominal, controller)"),
    "config.keys": "the `controller.*` keys a scenario sets, checked against the kinds that read them (from the registry)",
    "config.overrides": "the `--set KEY=VALUE` language applied to a raw mapping",
    "config.validation": (
        "a raw mapping built into typed sections (types, bounds, choices), then the checks across keys (the kind's "
        "own `check`)"),
    "config.context": (
        "`context_of`: the one place a scenario is read for a controller (`ControllerContext`), `make_controller`"),
    "config.scenario": (
        "the `Scenario` (load_scenario, scenario_from_dict, dump, the nominal filled from the plant as written, "
        "`with_kind`); the built-in scenarios in `config/scenarios/`"),

    # plant
    "plant": "the layer (its docstring)",
    "plant.builder": "`models/actuator.xml` + a scenario through `MjSpec`: values, K calibration, probe variants, drives",
    "plant.native": (
        "the native callbacks (Stribeck/LuGre force, the voltage drive's current limit, the gear's mesh loss, "
        "first-substep force record, wear integral) from `plant/csrc/passive.c`: build, install, verify"),
    "plant.mjlog": (
        "MuJoCo's log file off (never `MUJOCO_LOG.TXT` in the working directory), its warnings kept (any thread) and "
        "the divergence reason written from them (`warning_text`)"),
    "plant.drives": "the motor drives: DC-motor constants, spread, torque→drive conversion",
    "plant.faults": "the fault schedule",
    "plant.physics": (
        "the backend interface the loop is written over (`Physics`), the names of what it returns (`STATE`, "
        "`FORCES`) and F of eq (2) as applied (`applied_friction`)"),
    "plant.handles": "the model and data of one run: its `MjData` and the addresses the stepper reads (`mj_handles`)",
    "plant.command": (
        "the drive's command bookkeeping (`DriveCommand`): the output-shaft torque split over the motors' ctrl "
        "through the nominal conversion, the per-motor factors and Kt now"),
    "plant.fault_switch": (
        "the motor faults (`open`, `short`, `weak`) switched in one run's model at their step, and their log "
        "(`MotorFaultSwitch`)"),
    "plant.drive_record": (
        "the dcmotor drives' per-step record (first-substep actuator forces, ctrl or the voltage drive's limited "
        "voltage) and the per-motor torque, current, voltage traces derived from it (`DriveRecord`)"),
    "plant.wear": "gear wear's per-period hook: the slack joint's range follows j0 + the wear integral (`WearSync`)",
    "plant.stepper": (
        "the physics backend of one run, `Plant` (one `MjData`, floats): read state, apply the command, step a "
        "control period in one call, first-substep forces, warnings; built from the helpers above in named steps"),
    "plant.batch": "the physics backend of a lane of a sweep, `BatchPlant` (one `mujoco.batch.Batch`, (nsim,) arrays)",

    # judge
    "judge": "the layer (its docstring)",
    "judge.metrics": "scores and the physical-acceptability verdict, chunked (the traces may be memory-mapped)",
    "judge.analysis": "the package: `analyze` and the public names (its docstring: the model)",
    "judge.analysis.model": "the two-mass mechanics and ZOH, the controller's linear part from its kind's `linear`",
    "judge.analysis.loops": "loops L(z), unit-circle poles, margins checked against L (`margins_of`, `loop_margins`)",
    "judge.analysis.describing": "describing functions and the harmonic balance (limit cycles)",
    "judge.analysis.report": "the verdict (`analyze`), summary lines, the measured oscillation, `jsonable`",
    "judge.analysis.eq47": "the paper's eq (43)-(50): eq (47), the Lyapunov matrix, the SPR obstruction",

    # outputs
    "outputs": "`--rerun` mode parsing, `write_figures` (lazy)",
    "outputs.files": (
        "the files a run/compare/sweep writes: `--out` checked first, streamed traces, atomic writes, directory "
        "reuse; `human_bytes`"),
    "outputs.report": (
        "the suite's self-contained report.html (embedded PNG figures) and its Markdown tables, from suite.json's "
        "content"),
    "outputs.figures": (
        "the package: the paper's figures and the probes' plots (PNG); re-exports the public names (`write_figures`, "
        "`make_figures`, `write_probe_plot`, `RunData`, ...)"),
    "outputs.figures.reading": (
        "a run or compare directory read back (`RunData`, `load_runs`, `select_pair`); corrupt input refused naming "
        "the file"),
    "outputs.figures.common": (
        "the style, a data line with its gid, legends with notes and kept off the data, the atomic PNG write, the eq "
        "(2) curve"),
    "outputs.figures.paper": "the paper's figures 7-11 and 14 of a run or a compare",
    "outputs.figures.probes": "the probes' plots: measured, model, residual (`PROBE_PLOTS`)",
    "outputs.rerun_sink": "live traces / `.rrd` with a blueprint per paper figure (rerun's public API)",

    # runs
    "runs": "the layer (its docstring)",
    "runs.runner": (
        "**the** control-step loop (`step_loop`, one implementation for a run and a batch) and a single run built on "
        "it"),
    "runs.recorder": "rows staged per step → traces a block at a time",
    "runs.batch": "many runs on `mujoco.batch`",
    "runs.compare": "one run per kind, the ranking and compare's loop margins",
    "runs.sweep": "grid/Monte Carlo variants, Dask, sweep.csv/summary/plot",
    "runs.suite": (
        "the standard task suite: tasks, every (kind, task) run batched where it can, the score and ranking, "
        "suite.json's content"),
    "runs.stop": "the SIGINT/SIGTERM flag, imports ahead",

    # studies
    "studies": "the layer (its docstring)",
    "studies.probes": "friction, backlash and presliding measured through the physics against their equations",
    "studies.drive_probes": "the drive train's probes: the gear's efficiency both ways and the motors' torque-speed line",
    "studies.identify": "identification from measurements: the experiment and its estimator",
    "studies.identified": "what `identify` estimated (`Estimate`, `Identified`); `identified.json`, `nominal.yaml`",
    "studies.check": "time-step accuracy",
    "studies.bench": "speed against bare MuJoCo (`bench()`: the figures; `actuator-bench bench` is `cli.bench`)",
    "studies.recording": "reading and validating a recording: the EMPS `.mat` layout, the CSV and `.npz` schemas",
    "studies.idim": "the EMPS benchmark's IDIM-LS and `idim_lag` on a recording; `identified.json`, `nominal.yaml`",
    "studies.synthetic": "a known rigid axis in the EMPS loop, integrated exactly: the estimators' test truth",
    "studies.replay": (
        "`replay`: a scenario in a recording's closed loop, scored as the EMPS benchmark does; the pulses' plant"),
    "studies.lugre1995": (
        "the LuGre 1995 paper's experiments (stick-slip, presliding, frictional lag, break-away vs rate, PID "
        "hunting) on a 1-DOF slide-joint mass with the plant's native LuGre element (`docs/lugre1995.md`)"),
    "studies.tune": (
        "a kind's declared tunable keys tuned with Optuna's TPE (seeded): trial 0 the defaults, acceptable first, on "
        "the plant built from the nominal model or on the plant, robust over plant draws; tune.json, trials.csv, "
        "history.png, tuned.yaml (`docs/tune.md`)"),

    # top
    "api": "the public Python API (`docs/api.md`)",
    "env": "the Gymnasium environment",
    "cli": (
        "the package: re-exports `main`, `entry` (the console script `actuator_bench.cli:entry`); nothing but "
        "`__main__` imports the CLI"),
    "cli.app": "`main` (argv → exit status, SIGINT/SIGTERM a flag from the start) and `entry`",
    "cli.parser": (
        "the parser: `--version`, one argparse sub-parser per command, each made by its command's module "
        "(`register`: options + `set_defaults(func=handle)`)"),
    "cli.exits": (
        "**the** exit-status mapping: 0, 2 (bad input, one line), 3 (diverged), 130/143 (SIGINT/SIGTERM); a "
        "command's exceptions and its recording's failure → status"),
    "cli.argparsing": "the parser class: a usage error is one line with a did-you-mean, exit 2",
    "cli.options": (
        "the option groups several commands share (SCENARIO/`--set`/`--nominal`, `--out`, "
        "`--rerun`/`--rerun-url`/`--figures`, `--quiet`) and what they need before the handler runs"),
    "cli.common": (
        "what the handlers share: the scenario loaded, the progress reporter, `--set` refusals, the lines of a "
        "stopped command"),
    "cli.live": "`--rerun`/`--rerun-url` checked, the rerun sinks of `run` and `compare`, `serve` held open",
    "cli.progress": (
        "the one progress reporter of the long commands: a bar with ETA on a terminal, a line every 10 s on stderr "
        "off it, `--quiet`"),
    "cli.run": "`run`",
    "cli.compare": "`compare`",
    "cli.suite": "`suite` (its refusals, the scorecard, the stop line)",
    "cli.sweep": "`sweep` (its refusals of flags without effect, the summary line)",
    "cli.analyze": "`analyze`",
    "cli.tune": "`tune` (its options, the summary line; the study is `studies.tune`)",
    "cli.figures": "`figures`",
    "cli.identify": "`identify`: its two modes, SCENARIO (its own experiment) and `--data FILE` (a recording)",
    "cli.replay": "`replay`: a recording's closed loop on the bench, scored",
    "cli.probe": "`probe` (and the scenario keys the probes read)",
    "cli.reproduce": "`reproduce SET` (the published experiment sets: `lugre1995`), `--experiments` checked, a stop's line",
    "cli.check": "`check`",
    "cli.bench": "`bench`: its options and output; the measurement is `studies.bench`",
    "__main__": "`python -m actuator_bench`",
}


class RoomsError(ValueError):
    """The rooms of :data:`HOLDS` are not the package's modules."""


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file of ``package`` (``__init__`` as its package)."""
    out = {}
    for f in package.rglob("*.py"):
        parts = f.relative_to(package.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def _imports(m: str, f: Path, mods: dict[str, Path]) -> tuple[set[str], set[str]]:
    """What module ``m`` (file ``f``) imports anywhere in its source: the package modules, and the top-level
    names of the modules outside the package."""
    package = m if f.name == "__init__.py" else m.rsplit(".", 1)[0]
    inside: set[str] = set()
    outside: set[str] = set()
    for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"), str(f))):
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
        inside |= {n for n in names if n in mods and n != m}
        outside |= {n.split(".")[0] for n in names if n.split(".")[0] != PACKAGE.name}
    return inside, outside


def imports(package: Path = PACKAGE) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """module -> the package modules it imports anywhere in its source (module level or inside functions), and
    module -> the top-level names of the modules outside the package it imports: the package parsed once."""
    mods = modules(package)
    both = {m: _imports(m, f, mods) for m, f in mods.items()}
    return {m: inside for m, (inside, _) in both.items()}, {m: outside for m, (_, outside) in both.items()}


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """module -> the package modules it imports anywhere in its source (module level or inside functions)."""
    return imports(package)[0]


def layer_of(room: str) -> str:
    """The table's layer of ``room`` (a module name without the package prefix)."""
    first = room.split(".")[0]
    if first in BOTTOM:
        return "bottom"
    return first if first in LAYERS else "top"


def check_rooms(graph: dict[str, set[str]], holds: dict[str, str] = HOLDS) -> None:
    """Raise :class:`RoomsError` unless ``holds`` describes exactly the modules of ``graph`` (the package itself aside)."""
    prefix = f"{PACKAGE.name}."
    rooms = {m.removeprefix(prefix) for m in graph if m != PACKAGE.name}
    missing, stale = sorted(rooms - set(holds)), sorted(set(holds) - rooms)
    if missing or stale:
        raise RoomsError("scripts/rooms_table.py HOLDS: " + "; ".join(
            ([f"modules without a description: {', '.join(missing)}"] if missing else [])
            + ([f"descriptions of no module: {', '.join(stale)}"] if stale else [])))


def rooms_table(graph: dict[str, set[str]] | None = None, external: dict[str, set[str]] | None = None,
                holds: dict[str, str] = HOLDS) -> str:
    """The Rooms table (Markdown): one row per module, grouped by layer bottom up, with what it holds and the
    package modules it imports (and the :data:`NOTED` libraries). Raises :class:`RoomsError` if
    ``holds`` and the package's modules differ."""
    if graph is None or external is None:
        parsed = imports()
        graph = parsed[0] if graph is None else graph
        external = parsed[1] if external is None else external
    check_rooms(graph, holds)
    prefix = f"{PACKAGE.name}."
    lines = ["| layer | room | holds | imports |", "|---|---|---|---|"]
    for layer in LAYERS:
        rooms = [r for r in holds if layer_of(r) == layer]
        for i, room in enumerate(rooms):
            name = prefix + room
            cell = ", ".join(f"`{m.removeprefix(prefix)}`" for m in sorted(graph[name]))
            noted = ", ".join(x for x in NOTED if x in external.get(name, ()))
            if noted:
                cell += f" (and {noted})" if cell else f"— ({noted})"
            lines.append(f"| {layer if i == 0 else ''} | `{room}` | {holds[room]} | {cell or '—'} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    try:
        sys.stdout.write(rooms_table())
    except RoomsError as exc:
        sys.exit(f"rooms_table.py: {exc}")
