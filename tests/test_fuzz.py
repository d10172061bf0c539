"""Property-based fuzzing of the scenario loader, ``--set`` and the command line (Hypothesis).

Scenarios are drawn from the schema itself (the dataclass fields of ``actuator_bench.config.scenario``,
their types, bounds and choices): random subsets of every section's keys with valid values, values
of the wrong type, out of range, non-finite, huge, unknown keys, sections that are not mappings.
Malformed YAML: random bytes, truncations and character edits of valid files, wrong indentation.
The properties: validation either returns a Scenario or raises ScenarioError with a one-line
message (never another exception); the CLI exits 0, 2 or 3, an exit 2 prints exactly one line on
stderr, nothing prints a traceback, and nothing is written outside the output directory.

About 1300 cases per run, most in-process (validation only, or ``cli.main`` with a 3 ms
simulation), a few through the real executable.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import tempfile
import typing
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from actuator_bench.config.scenario import BUILTIN_DIR, Scenario, key_types, load_scenario, scenario_from_dict
from actuator_bench.config.validation import SECTION_TYPES, type_hints
from actuator_bench.control.reference import REFERENCE_KINDS
from actuator_bench.control.registry import REGISTRY, users_of
from actuator_bench.errors import ScenarioError, one_line

FUZZ = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
#: the fuzz of the command line in-process calls tests/conftest.py's ``cli_in_process`` once per example: a
#: function-scoped fixture, which Hypothesis warns is not reset between examples; it keeps no state from one
#: call to the next (each call reads its own output and moves into its own directory)
FUZZ_CLI = FUZZ | dict(suppress_health_check=[*FUZZ["suppress_health_check"], HealthCheck.function_scoped_fixture])

BUILTIN_TEXTS = [p.read_text() for p in sorted(BUILTIN_DIR.glob("*.yaml"))]
RESOLVED_TEXT = load_scenario("paper_simulation").to_yaml()

# ----------------------------------------------------------------------------------------------- strategies

JUNK = st.one_of(
    st.none(), st.booleans(), st.text(max_size=12), st.integers(-(2 ** 70), 2 ** 70),
    st.floats(allow_nan=True, allow_infinity=True), st.lists(st.integers(-5, 5), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(-5, 5), max_size=2),
)
KEYS = st.one_of(st.text(max_size=10), st.sampled_from(["sim.duration", "kind", "__class__", "ü", "a b", "1", ""]))


def _valid(ftype: Any, meta: dict[str, Any], name: str) -> st.SearchStrategy:
    """Values inside the field's type and bounds (they may still fail a cross-key check)."""
    if meta.get("choices"):
        return st.sampled_from(meta["choices"])
    if name == "kind":
        return st.sampled_from(list(REGISTRY))
    tname = getattr(ftype, "__name__", str(ftype))
    if tname == "bool":
        return st.booleans()
    if tname == "str":
        return st.text(alphabet="abcdefgh_-0123456789", min_size=1, max_size=12)
    lo = meta.get("gt") if meta.get("gt") is not None else meta.get("ge")
    hi = meta.get("lt") if meta.get("lt") is not None else meta.get("le")
    lo = -1e3 if lo is None else lo
    hi = 1e3 if hi is None else hi
    if tname == "int":
        return st.integers(int(lo) + (meta.get("gt") is not None), int(min(hi, 1e6)))
    return st.floats(lo, hi, exclude_min=meta.get("gt") is not None, exclude_max=meta.get("lt") is not None,
                     allow_nan=False)


def _field_value(cls: type, f: dataclasses.Field) -> st.SearchStrategy:
    ftype = type_hints(cls)[f.name]
    if ftype in SECTION_TYPES:
        return st.one_of(_section(ftype), JUNK)
    if cls is Scenario and f.name == "reference":
        return st.one_of(_reference(), JUNK)
    opt = st.none() if f.metadata.get("optional") else st.nothing()
    return st.one_of(_valid(ftype, dict(f.metadata), f.name), _valid(ftype, dict(f.metadata), f.name), opt, JUNK)


@st.composite
def _section_draw(draw, cls: type) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if draw(st.integers(0, 3)) == 0:        # each key present with probability 1/4
            out[f.name] = draw(_field_value(cls, f))
    if draw(st.integers(0, 9)) == 0:            # sometimes an unknown key
        out[draw(KEYS)] = draw(JUNK)
    return out


def _section(cls: type) -> st.SearchStrategy:
    return st.deferred(lambda: _section_draw(cls))


@st.composite
def _reference(draw) -> dict[str, Any]:
    kind = draw(st.one_of(st.sampled_from(list(REFERENCE_KINDS)), JUNK))
    cls = REFERENCE_KINDS.get(kind, REFERENCE_KINDS["sine"]) if isinstance(kind, str) else REFERENCE_KINDS["sine"]
    out = draw(_section_draw(cls))
    if draw(st.booleans()):
        out["kind"] = kind
    return out


SCENARIOS = _section(Scenario)


def _schema_keys(cls: type = Scenario, prefix: str = "") -> list[str]:
    keys = []
    for f in dataclasses.fields(cls):
        t = type_hints(cls)[f.name]
        if t in SECTION_TYPES:
            keys += _schema_keys(t, f"{prefix}{f.name}.")
        elif cls is Scenario and f.name == "reference":
            for rc in REFERENCE_KINDS.values():
                keys += [f"reference.{g.name}" for g in dataclasses.fields(rc)]
        else:
            keys.append(prefix + f.name)
    return sorted(set(keys))


SCHEMA_KEYS = _schema_keys()
YAML_SPECIALS = list(":[]{}-&*!|>'\"%@`#,? \t\n") + ["  ", "- ", ": ", "<<: ", "!!python/object ", "&a ", "*a", "\\x00",
                                                      "\ufeff", "\r\n"]
SET_VALUE = st.one_of(
    st.text(max_size=20), st.sampled_from(["1e400", "-0", ".nan", ".inf", "[1, 2]", "{a: 1}", "~", "", "yes", "0x1F",
                                             "1_000", "2**63", "9" * 30, "'3'", "!!binary aGk=", "2020-01-01"]),
    st.sampled_from(["2026-12-23", "2001-12-14t21:59:43.10-05:00", "!!timestamp 2001-12-14", "!!timestamp x",
                     "!!set {a, b}", "!!omap [a: 1]", "!!bool maybe", "{<<: 1}", "{<<: {a: 1}}"]),
    st.integers(-(2 ** 65), 2 ** 65).map(str), st.floats().map(repr),
    SCENARIOS.map(lambda d: yaml.safe_dump(d, default_flow_style=True, width=10_000).strip()),
)
SET_KEY = st.one_of(st.sampled_from(SCHEMA_KEYS), st.sampled_from(SCHEMA_KEYS).map(lambda k: k.rsplit(".", 1)[0]), KEYS)
ASSIGNMENTS = st.lists(st.one_of(st.builds(lambda k, v: f"{k}={v}", SET_KEY, SET_VALUE), st.text(max_size=15)), max_size=4)


@st.composite
def malformed_yaml(draw) -> bytes:
    base = draw(st.sampled_from(BUILTIN_TEXTS + [RESOLVED_TEXT]))
    how = draw(st.sampled_from(["bytes", "truncate", "indent", "edit", "dump"]))
    if how == "bytes":
        return draw(st.binary(max_size=300))
    if how == "dump":   # a drawn scenario, as YAML (valid syntax, arbitrary content)
        return yaml.safe_dump(draw(SCENARIOS), allow_unicode=draw(st.booleans())).encode()
    if how == "truncate":
        return base.encode()[: draw(st.integers(0, len(base)))]
    lines = base.splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        if how == "indent":
            delta = draw(st.integers(-4, 4))
            stripped = lines[i].lstrip(" ")
            lines[i] = " " * max(0, len(lines[i]) - len(stripped) + delta) + stripped
        else:
            j = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:j] + draw(st.sampled_from(YAML_SPECIALS)) + lines[i][j + draw(st.integers(0, 2)):]
    return "".join(lines).encode(draw(st.sampled_from(["utf-8", "utf-8", "utf-16", "latin-1"])), errors="replace")


# ----------------------------------------------------------------------------------------------- properties

def _validates_or_refuses(fn, *args) -> Scenario | None:
    try:
        sc = fn(*args)
    except ScenarioError as exc:
        msg = str(exc)
        assert msg.isprintable() and msg.startswith(f"{one_line(exc.key)}: expected ") and len(msg) < 2000, msg
        return None
    assert isinstance(sc, Scenario)
    return sc


@pytest.mark.slow
@settings(max_examples=400, **FUZZ)
@given(SCENARIOS)
def test_fuzz_scenario_mappings_validate_or_refuse_in_one_line(raw):
    sc = _validates_or_refuses(scenario_from_dict, raw)
    if sc is not None:   # a valid scenario round-trips through its resolved YAML
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "s.yaml"
            p.write_text(sc.to_yaml())
            assert load_scenario(p) == sc


@pytest.mark.slow
@settings(max_examples=350, **FUZZ)
@given(ASSIGNMENTS)
def test_fuzz_set_overrides(assignments):
    _validates_or_refuses(load_scenario, "paper_simulation", assignments)


@pytest.mark.slow
@settings(max_examples=350, **FUZZ)
@given(malformed_yaml(), ASSIGNMENTS)
def test_fuzz_malformed_yaml_files(data, assignments):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.yaml"
        p.write_bytes(data)
        _validates_or_refuses(load_scenario, str(p), assignments[:1])


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _check_outcome(status: int, err: str) -> None:
    assert status in (0, 2, 3), (status, err)
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    if status == 2:
        assert len(lines) == 1, err
    if status == 3:   # one line saying when (MuJoCo may print its own warning before it)
        assert "diverged" in lines[-1], err


COMMANDS = st.sampled_from([
    ["run"], ["run"], ["run"], ["run", "--figures"], ["compare", "--variants", "pd,coulomb_ff"],
    ["analyze", "--dtheta-dot-range", "0.01,1"], ["check", "--max-halvings", "2"],
    ["sweep", "--grid", "controller.kp=5,10"], ["probe", "backlash"],
])


@pytest.mark.slow
@settings(max_examples=60, **FUZZ_CLI)
@given(st.one_of(malformed_yaml(), SCENARIOS.map(lambda d: yaml.safe_dump(d).encode())), COMMANDS,
       st.lists(st.builds(lambda k, v: f"{k}={v}", st.sampled_from(SCHEMA_KEYS), SET_VALUE), max_size=2))
def test_fuzz_cli_in_process_exit_status_one_line_and_no_stray_files(cli_in_process, data, command, sets):
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        (root / "s.yaml").write_bytes(data)
        before = _tree(root)
        if command[0] == "probe":
            argv = ["probe", command[1], "s.yaml"]
            short: list[str] = []
        else:
            argv = [command[0], "s.yaml", *command[1:]]
            # the simulation is trivially short: 3 control periods at the default time base
            short = ["--set", "sim.duration=0.003", "--set", "sim.timestep=0.0005", "--set", "sim.control_period=0.001"]
        sets = [s for s in sets if not s.startswith("sim.")]
        if command[0] == "compare":
            sets = [s for s in sets if not s.startswith("controller.kind")]
        if command[0] == "sweep":
            sets = [s for s in sets if not s.startswith("controller.kp") and s.split("=")[0] not in ("controller",)]
        if command[0] in ("probe", "analyze"):
            sets = [s for s in sets if s.startswith("plant.")]
        argv += short + [x for s in sets for x in ("--set", s)] + ["--out", "out"]
        r = cli_in_process(*argv, cwd=root)
        _check_outcome(r.returncode, r.stderr)
        stray = {p for p in _tree(root) - before if p != "out" and not p.startswith("out" + os.sep)}
        assert not stray, (argv, stray)


@pytest.mark.slow
@settings(max_examples=8, **FUZZ)
@given(malformed_yaml())
def test_fuzz_real_executable(data):
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        (root / "s.yaml").write_bytes(data)
        p = subprocess.run([sys.executable, "-m", "actuator_bench", "run", "s.yaml", "--set", "sim.duration=0.003",
                            "--set", "sim.timestep=0.0005", "--set", "sim.control_period=0.001", "--out", "out"],
                           capture_output=True, text=True, timeout=120, cwd=root,
                           env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
        _check_outcome(p.returncode, p.stderr)
        assert {x for x in _tree(root) if not x.startswith("out")} == {"s.yaml"}


# ----------------------------------------------------------------------------------------- extremes

#: finite doubles at the edges of the double range and of MuJoCo's (mjMINVAL = 1e-15, mjMAXVAL = 1e10),
#: either sign, and any other finite double far from 1
EXTREME = st.one_of(
    st.sampled_from([5e-324, 1e-320, 2.2250738585072014e-308, 1e-300, 1e-200, 1e-100, 1e-30, 1e-16, 1e-15, 1e10, 1e11,
                     1e16, 1e30, 1e100, 1.4e154, 1e200, 1e300, 1.7976931348623157e308]
                    ).flatmap(lambda v: st.sampled_from([v, -v])),
    st.floats(allow_nan=False, allow_infinity=False).filter(lambda v: abs(v) > 1e6 or 0 < abs(v) < 1e-6),
)
#: every float key a run reads (the plant and time base reach MuJoCo; the reference, sensors,
#: nominal model and controller reach it through the commands)
FLOAT_KEYS = [k for k in SCHEMA_KEYS if key_types(k) == {"float"} and not k.startswith("metrics.")
              and not k.startswith("plant.faults")]
#: keys that reach MuJoCo's model itself: an extreme value there is refused (exit 2) or runs, never
#: diverges on the first control steps
MODEL_PREFIXES = ("plant.", "sim.")
#: what a key needs set beside it to be read (a dcmotor drive, LuGre friction, its reference kind)
_DCMOTOR = ("resistance", "torque_constant", "back_emf_constant", "inductance", "supply_voltage", "current_limit",
            "cogging", "thermal")


def _context_for(key: str) -> list[str]:
    parts = key.split(".")
    out: list[str] = []
    if key.startswith("plant.motors.") and parts[2] in _DCMOTOR:
        out.append("plant.motors.drive=voltage")
    if key.startswith("plant.friction.") and parts[2] in ("bristle_stiffness", "bristle_damping", "stribeck_velocity"):
        out.append("plant.friction.model=lugre")
    if key.startswith("reference."):
        kind = {"slope": "ramp", "start": "ramp", "time": "step", "f0": "chirp", "f1": "chirp", "sweep_time": "chirp"}
        if parts[1] in kind:
            out.append(f"reference.kind={kind[parts[1]]}")
    used = users_of(key)
    if key.startswith("controller.") and used:
        out.append(f"controller.kind={[u for u in used if u in REGISTRY][0]}")
    return out


@pytest.mark.slow   # Hypothesis; the corpus extremes are fast in tests/test_extremes.py
@settings(max_examples=250, **FUZZ_CLI)
@given(st.sampled_from(FLOAT_KEYS), EXTREME)
def test_fuzz_extreme_finite_values_are_refused_in_one_line_or_run(cli_in_process, key, value):
    # issue 17: 1e308 gear ratios, 1e-320 inertias, ... were tracebacks or MUJOCO_LOG.TXT in the cwd
    sets = ([] if key.startswith("sim.") else ["sim.duration=0.003"]) + _context_for(key) + [f"{key}={value!r}"]
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        r = cli_in_process("run", "paper_simulation", *[x for s in sets for x in ("--set", s)], "--out", "out", cwd=root)
        status, err = r.returncode, r.stderr
        _check_outcome(status, err)
        assert len(err.strip().splitlines()) <= 1, err
        if key.startswith(MODEL_PREFIXES):
            assert status in (0, 2), (sets, err)
        if status == 2:
            assert err.startswith(f"actuator-bench: error: {key}") or err.startswith("actuator-bench: error: "), err
        assert not (root / "MUJOCO_LOG.TXT").exists(), sets
        assert {x for x in _tree(root) if not x.startswith("out")} == set(), (sets, _tree(root))


TIMESTAMPS_AND_TAGS = st.sampled_from([
    "2026-12-23", "2001-12-14t21:59:43.10-05:00", "2001-12-14 21:59:43.10 -5", "!!timestamp 2001-12-14",
    "!!timestamp foo", "!!binary aGk=", "!!set {a, b}", "!!omap [a: 1, b: 2]", "!!pairs [a: 1]", "!!python/object:int 3",
    "!!python/name:os.system", "!!bool maybe", "!!int x", "!!float x", "!!map [1]", "!!seq {a: 1}", "!custom 3",
    "{<<: 1}", "{<<: [1]}", "{<<: {kp: 3}}", "!!merge x", "[!!timestamp 2020-01-01]", "{? a, ? b}",
])


@pytest.mark.slow   # Hypothesis; the corpus cases are fast in tests/test_extremes.py (dates as text, object tags refused)
@settings(max_examples=120, **FUZZ_CLI)
@given(st.sampled_from(SCHEMA_KEYS), TIMESTAMPS_AND_TAGS, st.sampled_from(["set", "file", "nominal"]))
def test_fuzz_timestamps_and_yaml_tags_are_read_as_text_or_refused_in_one_line(cli_in_process, key, text, where):
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        argv = ["run", "paper_simulation", "--set", "sim.duration=0.003"]
        if where == "set":
            argv += ["--set", f"{key}={text}"]
        elif where == "file":   # the value written into a scenario file, at the key's place
            doc: dict[str, Any] = {}
            node = doc
            for part in key.split(".")[:-1]:
                node = node.setdefault(part, {})
            node[key.split(".")[-1]] = "@@"
            (root / "s.yaml").write_text(yaml.safe_dump(doc, default_flow_style=False).replace("'@@'", text))
            argv[1] = "s.yaml"
        else:
            (root / "n.yaml").write_text(f"nominal:\n  load_inertia: {text}\n")
            argv += ["--nominal", "n.yaml"]
        r = cli_in_process(*argv, "--out", "out", cwd=root)
        status, err = r.returncode, r.stderr
        _check_outcome(status, err)
        assert status in (0, 2), err
        assert not (root / "MUJOCO_LOG.TXT").exists()
        assert {x for x in _tree(root) if not x.startswith("out")} <= {"s.yaml", "n.yaml"}


def test_the_schema_strategies_cover_every_section():
    # every key the loader knows is drawn by the strategies (so the fuzz reaches all of the schema)
    assert len(SCHEMA_KEYS) > 60 and "controller.observer.velocity_deadband" in SCHEMA_KEYS
    assert {"reference.slope", "reference.f1", "reference.time"} <= set(SCHEMA_KEYS)
    assert all(typing.get_type_hints(c) for c in SECTION_TYPES)
