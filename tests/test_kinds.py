"""One place per controller kind: the registry is the only list of kinds the package has.

* Each built-in kind's name is a string literal in at most two package source files (its kind module
  and one registry line), so adding a kind touches one new file and one line.
* A kind written in this test module and registered at run time is validated (its keys accepted within
  their bounds, refused for the other kinds), run, compared, analysed (its own linear model used) and
  listed in the docs' table, with no other change to the package.
"""

from __future__ import annotations

import ast
import cmath
import functools
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from actuator_bench.config.context import context_of, make_controller
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control import registry
from actuator_bench.control.base import BuiltIn, ControllerContext, Kind, LinearLaw, Term, Tunable
from actuator_bench.control.ops import FLOAT
from actuator_bench.control.sensors import Measurement
from actuator_bench.errors import ScenarioError
from actuator_bench.fields import param
from actuator_bench.judge.analysis import analyze, linear_controller
from actuator_bench.runs.compare import compare, parse_variants, ranking
from actuator_bench.runs.runner import run_scenario

PACKAGE = Path(__file__).resolve().parents[1] / "actuator_bench"
DOCS = Path(__file__).resolve().parents[1] / "docs"

#: The same word naming another concept than a controller kind, recognised on the literal's source line:
#: ``lugre`` is also the plant's friction model (``plant.friction.model: tustin | lugre``: the line names the
#: friction ``model`` or its alternative ``tustin``); ``paper`` is also the key of the LuGre 1995 publication
#: in studies/lugre1995's JSON (the line names the constant ``PAPER``).
OTHER_CONCEPT = {"lugre": re.compile(r"model|tustin"), "paper": re.compile(r"\bPAPER\b")}


@functools.cache
def _string_literals() -> tuple[tuple[str, tuple[tuple[str, int, str], ...]], ...]:
    """Per package .py file (path relative to the checkout): its string constants that are not docstrings, as
    (value, line number, source line). The package is parsed once per test session (it does not change
    meanwhile)."""
    out = []
    for f in sorted(PACKAGE.rglob("*.py")):
        text = f.read_text()
        lines = text.splitlines()
        tree = ast.parse(text, str(f))
        docs = {id(n.body[0].value) for n in ast.walk(tree)
                if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and n.body
                and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
        found = tuple((node.value, node.lineno, lines[node.lineno - 1]) for node in ast.walk(tree)
                      if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs)
        out.append((str(f.relative_to(PACKAGE.parent)), found))
    return tuple(out)


def _kind_literal_files(name: str) -> dict[str, list[int]]:
    """The package .py files holding ``name`` as a whole string literal (docstrings aside, and the
    :data:`OTHER_CONCEPT` uses of the same word), with the line numbers."""
    out: dict[str, list[int]] = {}
    for path, literals in _string_literals():
        for value, lineno, line in literals:
            if value == name and not (name in OTHER_CONCEPT and OTHER_CONCEPT[name].search(line)):
                out.setdefault(path, []).append(lineno)
    return out


@pytest.mark.parametrize("name", registry.CONTROLLER_KINDS)
def test_each_builtin_kind_name_is_a_literal_in_at_most_two_package_files(name: str) -> None:
    """A kind's name as a string literal (``"pd"``, not a docstring's prose) lives in its kind module and at
    most one other file (the registry holds the kind objects, not their names). ``lugre`` is also the
    plant's friction model and ``paper`` the LuGre 1995 study's citation key: those lines are told apart by
    :data:`OTHER_CONCEPT` (the line names the friction ``model``/``tustin``, or ``PAPER``)."""
    files = _kind_literal_files(name)
    module = f"actuator_bench/control/kinds/{registry.REGISTRY[name].controller.__module__.rsplit('.', 1)[1]}.py"
    assert module in files, (name, files)
    assert len(files) <= 2, (name, files)


def test_the_literal_finder_finds_a_kind_name_and_tells_the_friction_model_apart(tmp_path: Path) -> None:
    """Positive controls of :func:`_kind_literal_files`: the plant's ``lugre`` friction model is left out,
    a kind name compared with ``controller.kind`` is found."""
    lines = {"model": 'if friction.get("model") == "lugre":', "kind": 'if sc.controller.kind == "lugre":'}
    assert OTHER_CONCEPT["lugre"].search(lines["model"]) and not OTHER_CONCEPT["lugre"].search(lines["kind"])
    assert "actuator_bench/control/kinds/lugre.py" in _kind_literal_files("lugre")
    assert len(_kind_literal_files("lugre")) == 1   # its kind module only: the plant's uses are another concept
    assert len(_kind_literal_files("tustin")) >= 2   # an unfiltered word is found wherever it is a literal


# ---- a kind written here: PI on the error with a deadband


@dataclass(frozen=True)
class PIDeadbandGains:
    """Gains of the test kind ``pi_deadband``: u = -Kp*e_db - Ki*integral(e_db), e_db = e outside +-deadband."""

    ki: float = param(2.0, "N*m/(rad*s)", "integral gain on the dead-banded error", ge=0, le=1.0e4)
    deadband: float = param(1.0e-3, "rad", "half-width of the error deadband", ge=0, le=1.0)


class PIDeadband(BuiltIn):
    """u = -Kp*e_db - Ki*I, I the sum of e_db*T (current sample included), e_db = e - clip(e, -d, d) [N*m]."""

    __slots__ = ("kp", "ki", "band", "dt", "integral")

    def __init__(self, kp: float, ki: float, band: float, dt: float) -> None:
        self.op = FLOAT
        self.kp, self.ki, self.band, self.dt = kp, ki, band, dt
        self.integral = 0.0

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> PIDeadband:
        g = ctx.section(PIDeadbandGains)
        return cls(ctx.kp, g.ki, g.deadband, ctx.control_period)

    def update(self, meas: Measurement) -> Any:
        e = meas.theta_load - meas.theta_ref
        e_db = e - self.op.clip(e, -self.band, self.band)
        self.integral = self.integral + e_db * self.dt
        return -self.kp * e_db - self.ki * self.integral


#: what the linear model leaves out
DEADBAND_LEFT_OUT = "the error deadband (exact outside it)"


def _pi_linear(ctx: ControllerContext) -> LinearLaw:
    ki, T = ctx.section(PIDeadbandGains).ki, ctx.control_period
    return LinearLaw((Term("y", ctx.kp), Term("filter", ki, (T, 0.0), (1.0, -1.0))), {"kp": ctx.kp, "ki": ki},
                     ("Kp", "Ki*integral"), (DEADBAND_LEFT_OUT,))


PI_DEADBAND = Kind(name="pi_deadband", controller=PIDeadband, family="test", law="PI on the dead-banded error",
                   reads=("kp", "gains_referred_to", "pi_deadband.ki", "pi_deadband.deadband"),
                   sections=(("pi_deadband", PIDeadbandGains),), linear=_pi_linear,
                   tunable=(Tunable("pi_deadband.ki", 0.1, 100.0, True),))

SHORT = ["sim.duration=2.0"]


@pytest.fixture
def pi_kind() -> Iterator[Kind]:
    registry.register(PI_DEADBAND)
    try:
        yield PI_DEADBAND
    finally:
        registry.unregister(PI_DEADBAND.name)
    assert "pi_deadband" not in registry.REGISTRY and "pi_deadband" not in registry.SECTIONS


def test_a_kind_registered_from_a_test_module_is_validated(pi_kind: Kind) -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=pi_deadband", "controller.pi_deadband.ki=3.5"])
    assert sc.controller.pi_deadband == PIDeadbandGains(ki=3.5)
    assert registry.users_of("controller.pi_deadband.ki") == ("pi_deadband",)
    assert registry.controller_keys_used("pi_deadband") == (
        "controller.kind", "controller.kp", "controller.gains_referred_to", "controller.pi_deadband.ki",
        "controller.pi_deadband.deadband")
    with pytest.raises(ScenarioError) as ei:     # outside its bounds
        load_scenario("paper_simulation", ["controller.kind=pi_deadband", "controller.pi_deadband.deadband=-0.1"])
    assert ei.value.key == "controller.pi_deadband.deadband" and "\n" not in str(ei.value)
    with pytest.raises(ScenarioError) as ei:     # not read by another kind
        load_scenario("paper_simulation", ["controller.kind=pd", "controller.pi_deadband.ki=3.5"])
    assert ei.value.key == "controller.pi_deadband.ki" and "pi_deadband" in str(ei.value)
    with pytest.raises(ScenarioError) as ei:     # a key it does not read
        load_scenario("paper_simulation", ["controller.kind=pi_deadband", "controller.kd=1"])
    assert ei.value.key == "controller.kd"
    with pytest.raises(ValueError, match="already registered"):
        registry.register(PI_DEADBAND)
    assert "| `pi_deadband` | `PIDeadband` | test |" in registry.kinds_table()


def test_a_registered_kind_runs_its_law(pi_kind: Kind) -> None:
    """Its deadband: no command inside it, and outside it -Kp*(e - d) with the integral of what is outside.
    With d = 0 and Ki = 0 its run equals a pd with Kd = 0 and no feed-forward bit for bit (a second method)."""
    ctrl = make_controller(load_scenario("paper_simulation", ["controller.kind=pi_deadband", "controller.kp=10",
                                                              "controller.pi_deadband.ki=2"]))
    dt = ctrl.dt
    m = Measurement()
    m.theta_ref = 0.5e-3                          # |e| = 0.5 mrad < d = 1 mrad
    assert ctrl.update(m) == 0.0 and ctrl.integral == 0.0
    m.theta_ref = 3.0e-3                          # e = -3 mrad: e_db = -2 mrad
    assert ctrl.update(m) == pytest.approx(10.0 * 2.0e-3 + 2.0 * 2.0e-3 * dt, rel=1e-12)
    own = run_scenario(load_scenario("paper_simulation", SHORT + [
        "controller.kind=pi_deadband", "controller.pi_deadband.ki=0", "controller.pi_deadband.deadband=0"]))
    pd = run_scenario(load_scenario("paper_simulation", SHORT + [
        "controller.kind=pd", "controller.kd=0", "controller.acceleration_feedforward=false"]))
    assert own.diverged is None and set(own.traces) == set(pd.traces)
    for name in pd.traces:
        np.testing.assert_array_equal(np.asarray(own.traces[name]), np.asarray(pd.traces[name]), err_msg=name)


def test_a_registered_kind_is_compared_by_default_and_ranked(pi_kind: Kind) -> None:
    assert parse_variants(None) == [*(k for k in registry.CONTROLLER_KINDS if k not in registry.EXPERIMENT_KINDS
                                      and registry.REGISTRY[k].compared), "pi_deadband"]
    sc = load_scenario("paper_simulation", SHORT)
    runs = compare(sc, ["pd", "pi_deadband"])
    assert list(runs) == ["pd", "pi_deadband"]
    assert runs["pi_deadband"].scenario.controller.kind == "pi_deadband"
    assert sorted(ranking(runs)) == ["pd", "pi_deadband"]
    assert all(math.isfinite(r.metrics["rms_error"]) for r in runs.values())


def test_a_registered_kind_is_analysed_with_its_own_linear_model(pi_kind: Kind) -> None:
    """C(z) = Kp + Ki*T/(1 - z^-1) at a few frequencies (closed form), and analyze reports its gains and
    what the linear model leaves out."""
    sc = load_scenario("paper_simulation", ["controller.kind=pi_deadband", "controller.kp=40",
                                            "controller.pi_deadband.ki=7"])
    lc = linear_controller(context_of(sc), sc.sensors)
    T = context_of(sc).control_period
    for f in (0.1, 3.0, 40.0):
        z = cmath.exp(1j * 2.0 * math.pi * f * T)
        expected = 40.0 + 7.0 * T / (1.0 - 1.0 / z)
        got = complex(lc.tf(z))
        assert abs(got - expected) <= 1e-9 * abs(expected), (f, got, expected)
    out = analyze(sc)
    assert out["kind"] == "pi_deadband" and out["gains"] == {"kp": 40.0, "ki": 7.0}
    assert DEADBAND_LEFT_OUT in str(out)


def test_the_docs_kinds_table_lists_the_registry() -> None:
    """docs/controllers.md: its table of laws lists exactly the registry's tracking kinds,
    and the generated table of what each kind reads (:func:`registry.kinds_table`) is the one it holds."""
    text = (DOCS / "controllers.md").read_text()
    section = text.split("## The kinds", 1)[1].split("\n## ", 1)[0]
    listed = re.findall(r"^\| `(\w+)` \|", section.split("<!-- kinds table", 1)[0], flags=re.M)
    assert sorted(listed) == sorted(k for k in registry.CONTROLLER_KINDS if k not in registry.EXPERIMENT_KINDS)
    generated = text.split("<!-- kinds table: generated by actuator_bench.control.registry.kinds_table -->\n", 1)[1]
    assert generated.split("<!-- end kinds table -->", 1)[0] == registry.kinds_table()
