"""Plug-in controllers: loaded from a file outside the package, an import path or an entry point; run,
compare and sweep them from the CLI; their failures are one line and exit 2; they know what a
built-in knows and nothing more.

The independent expectation for "the plug-in ran exactly like a built-in" is a PD law written in the
plug-in file without any actuator_bench code, checked against the built-in ``pd`` bit for bit.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from actuator_bench.cli import main
from actuator_bench.config.context import context_of
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.base import ControllerContext
from actuator_bench.control.plugins import PluginError, resolve
from actuator_bench.errors import ScenarioError
from actuator_bench.runs.runner import run_scenario

ROOT = Path(__file__).resolve().parents[1]

#: a plug-in module that imports nothing of actuator_bench
PLUGIN_SRC = textwrap.dedent('''
    """Controllers for the bench, written without importing actuator_bench."""
    import math


    class PD:
        """-Kp*e - Kd*(omega_load - omega_ref) + J*alpha_ref on the output shaft (SI)."""

        def __init__(self, ctx):
            p = ctx.params
            unknown = set(p) - {"kp", "kd"}
            if unknown:
                raise ValueError(f"unknown params {sorted(unknown)}")
            self.kp = float(p.get("kp", 10.0))
            self.kd = float(p.get("kd", 5.0))
            self.inertia = ctx.nominal.load_inertia
            self.e = 0.0

        def update(self, m):
            e = m.theta_load - m.theta_ref
            self.e = e
            return -self.kp * e - self.kd * (m.omega_load - m.omega_ref) + self.inertia * m.alpha_ref

        def signals(self):
            return {"e_seen": self.e}


    class NoUpdate:
        def __init__(self, ctx):
            pass


    def raising_factory(ctx):
        raise RuntimeError("cannot build")


    class FailsAt:
        """PD until t >= params.t_fail, then update raises."""

        def __init__(self, ctx):
            self.pd = PD(type("C", (), {"params": {}, "nominal": ctx.nominal})())
            self.t_fail = ctx.params["t_fail"]

        def update(self, m):
            if m.time >= self.t_fail:
                raise ZeroDivisionError("kaboom")
            return self.pd.update(m)


    class SignalsFailAt(PD):
        """PD whose signals() raise once t >= params.t_fail (after that step's update and physics)."""

        def __init__(self, ctx):
            super().__init__(type("C", (), {"params": {}, "nominal": ctx.nominal})())
            self.t_fail = ctx.params["t_fail"]
            self.t = 0.0

        def update(self, m):
            self.t = m.time
            return super().update(m)

        def signals(self):
            if self.t >= self.t_fail:
                raise KeyError("lost")
            return {"e_seen": self.e}


    class Huge:
        def __init__(self, ctx):
            pass

        def update(self, m):
            return 1.0e6


    class NotANumber:
        def __init__(self, ctx):
            pass

        def update(self, m):
            return "ten"


    class Infinite:
        def __init__(self, ctx):
            pass

        def update(self, m):
            return math.inf


    class ClashingSignal(PD):
        def signals(self):
            return {"error": self.e}


    class Snoop:
        """Collects every number reachable from its context (attributes, recursively) and the
        measurement's fields, to show what a plug-in can see."""

        seen = []
        slots = None

        def __init__(self, ctx):
            Snoop.seen = []
            self._walk(ctx, 0, set())

        def _walk(self, obj, depth, ids):
            if id(obj) in ids or depth > 6:
                return
            ids.add(id(obj))
            if isinstance(obj, bool):
                return
            if isinstance(obj, (int, float)):
                Snoop.seen.append(float(obj))
                return
            if isinstance(obj, (str, bytes)):
                return
            if isinstance(obj, dict):
                for v in obj.values():
                    self._walk(v, depth + 1, ids)
                return
            if isinstance(obj, (list, tuple)):
                for v in obj:
                    self._walk(v, depth + 1, ids)
                return
            for name in dir(obj):
                if name.startswith("__"):
                    continue
                try:
                    v = getattr(obj, name)
                except Exception:
                    continue
                if callable(v):
                    continue
                self._walk(v, depth + 1, ids)

        def update(self, m):
            Snoop.slots = type(m).__slots__
            return 0.0
''')


@pytest.fixture()
def plugin_file(tmp_path: Path) -> Path:
    d = tmp_path / "outside"
    d.mkdir()
    p = d / "my_controllers.py"
    p.write_text(PLUGIN_SRC)
    return p


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


# ---- run, compare, sweep through the CLI


def test_cli_run_of_a_plugin_file_equals_the_builtin_pd_bit_for_bit(plugin_file, tmp_path, monkeypatch):
    monkeypatch.chdir(plugin_file.parent)      # a relative file path, from the current directory
    out = tmp_path / "run"
    assert main(["run", "paper_simulation", "--set", "sim.duration=1.0", "--set", "controller.kind=my_controllers.py:PD",
                 "--set", "controller.params={kp: 20, kd: 5}", "--out", str(out)]) == 0
    ref = run_scenario(load_scenario("paper_simulation", ["sim.duration=1.0", "controller.kp=20"]))
    with np.load(out / "traces.npz") as z:
        for c in ("theta_load", "u_command", "u", "torque_transmitted"):
            assert np.array_equal(_bits(z[c]), _bits(ref.traces[c])), c
        assert np.array_equal(_bits(z["e_seen"]), _bits(z["error_meas"]))   # its signal, recorded as a trace
    m = json.loads((out / "metrics.json").read_text())
    assert m["rms_error"] == ref.metrics["rms_error"] and m["acceptable"] is True
    # the scenario records the file path absolute, and running that file again is the same run
    text = (out / "scenario.yaml").read_text()
    assert f"kind: {plugin_file}:PD" in text and "params: {kp: 20, kd: 5}" in text
    monkeypatch.chdir(tmp_path)
    again = run_scenario(load_scenario(out / "scenario.yaml"))
    assert again.metrics["rms_error"] == m["rms_error"]


@pytest.mark.slow
def test_cli_run_of_a_plugin_in_a_subprocess_from_a_file_outside_the_package(plugin_file, tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "run", "paper_experiment", "--set", "sim.duration=0.5",
                        "--set", "metrics.settle=0",
                        "--set", f"controller.kind={plugin_file}:PD", "--set", "controller.params.kp=2500",
                        "--set", "controller.params.kd=250", "--out", str(out)],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    ref = run_scenario(load_scenario("paper_experiment", ["sim.duration=0.5", "metrics.settle=0"]))   # pd at motor-side 1, 0.1
    m = json.loads((out / "metrics.json").read_text())
    assert math.isclose(m["rms_error"], ref.metrics["rms_error"], rel_tol=1e-9)
    assert m["acceptable"] == ref.metrics["acceptable"]


@pytest.mark.slow
def test_a_plugin_file_imports_the_modules_beside_it(tmp_path):
    # a controller split over two files in a directory of its own (not the current one, not on PYTHONPATH):
    # the plug-in imports its helper as a script run with python would; the command is the helper's PD law
    # (numpy array of size 1), equal to the built-in pd with the same gains
    d = tmp_path / "elsewhere"
    d.mkdir()
    (d / "audit_gains_helper.py").write_text("KP, KD = 20.0, 5.0\n")
    (d / "two_files.py").write_text(textwrap.dedent('''
        import numpy as np
        import audit_gains_helper as g

        class PD:
            def __init__(self, ctx):
                self.inertia = ctx.nominal.load_inertia
            def update(self, m):
                return np.array([-g.KP * (m.theta_load - m.theta_ref) - g.KD * (m.omega_load - m.omega_ref)
                                 + self.inertia * m.alpha_ref])
    '''))
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "run", "paper_simulation", "--set", "sim.duration=2",
                        "--set", f"controller.kind={d / 'two_files.py'}:PD", "--out", str(out)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    ref = run_scenario(load_scenario("paper_simulation", ["sim.duration=2", "controller.kp=20"]))
    assert json.loads((out / "metrics.json").read_text())["rms_error"] == ref.metrics["rms_error"]


def test_cli_compare_with_a_plugin_variant_names_its_directory_safely(plugin_file, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "paper_simulation", "--set", "sim.duration=0.6", "--variants", f"pd,{plugin_file}:PD",
                 "--out", str(out)]) == 0
    doc = json.loads((out / "compare.json").read_text())
    assert set(doc["variants"]) == {"pd", "my_controllers.PD"}
    assert doc["variants"]["my_controllers.PD"]["kind"] == f"{plugin_file}:PD"
    assert doc["variants"]["my_controllers.PD"]["loop"] is None and doc["variants"]["pd"]["loop"]["kind"] == "pd"
    a, b = doc["variants"]["pd"], doc["variants"]["my_controllers.PD"]
    assert a["rms_error"] == b["rms_error"] and a["acceptable"] == b["acceptable"] is True
    assert sorted(doc["ranking"]) == ["my_controllers.PD", "pd"]
    assert (out / "my_controllers.PD" / "traces.npz").exists()
    assert "my_controllers.PD" in capsys.readouterr().out


def test_cli_sweep_of_plugin_params_gives_the_metrics_of_run(plugin_file, tmp_path):
    out = tmp_path / "sw"
    kind = f"{plugin_file}:PD"
    assert main(["sweep", "paper_simulation", "--set", "sim.duration=0.4", "--set", f"controller.kind={kind}",
                 "--grid", "controller.params.kp=5,20", "--out", str(out)]) == 0
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller.params.kp"] for r in rows] == ["5", "20"]
    for r in rows:
        alone = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.4", f"controller.kind={kind}",
                                                                f"controller.params.kp={r['controller.params.kp']}"]))
        builtin = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.4",
                                                                  f"controller.kp={r['controller.params.kp']}"]))
        for key in ("rms_error", "max_error", "u_rms", "chatter_torque_rms"):
            assert float(r[key]) == alone.metrics[key] == builtin.metrics[key], key
        assert r["status"] == "ok" and r["acceptable"] == "True"


def test_sweep_mixes_batched_builtins_and_a_plugin_in_one_grid(plugin_file, tmp_path):
    out = tmp_path / "mix"
    assert main(["sweep", "paper_simulation", "--set", "sim.duration=0.3",
                 "--grid", f"controller.kind=pd,{plugin_file}:PD", "--out", str(out)]) == 0
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["rms_error"] == rows[1]["rms_error"] and rows[0]["status"] == rows[1]["status"] == "ok"
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"pd", f"{plugin_file}:PD"}


def test_cli_sweep_over_kinds_takes_the_plugins_params_as_compare_and_the_python_sweep_do(plugin_file, tmp_path, capsys):
    # --set controller.params.* with --grid controller.kind=pd,file.py:PD: the plug-in variant reads them (the base
    # scenario's own kind, pd, does not); the CLI validated --set against pd alone and refused it
    out = tmp_path / "mixp"
    assert main(["sweep", "paper_simulation", "--set", "sim.duration=2", "--set", "controller.params.kp=20",
                 "--grid", f"controller.kind=pd,{plugin_file}:PD", "--out", str(out)]) == 0
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    # the plug-in's PD at kp=20 against the built-in pd at kp=20 (an independent run of the same law), the
    # sweep's pd row at the scenario's kp=10 (params are not pd's)
    kp20 = run_scenario(load_scenario("paper_simulation", ["sim.duration=2", "controller.kp=20"])).metrics
    kp10 = run_scenario(load_scenario("paper_simulation", ["sim.duration=2"])).metrics
    assert float(rows[1]["rms_error"]) == kp20["rms_error"] != kp10["rms_error"] == float(rows[0]["rms_error"])
    # a params key no variant reads is still refused
    assert main(["sweep", "paper_simulation", "--set", "sim.duration=0.1", "--set", "controller.params.kp=20",
                 "--grid", "controller.kp=5,10", "--out", str(tmp_path / "no")]) == 2
    assert "controller.params" in capsys.readouterr().err


def test_a_plugin_param_is_refused_for_a_builtin_and_a_builtin_key_for_a_plugin(plugin_file, capsys):
    assert main(["run", "paper_simulation", "--set", "controller.params.kp=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller.params" in err[0] and "plug-in" in err[0]
    assert main(["run", "paper_simulation", "--set", f"controller.kind={plugin_file}:PD", "--set", "controller.kp=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller.kp" in err[0]
    # compare: a params key is fine when one of the variants is a plug-in
    sc = load_scenario("paper_simulation", ["controller.params.kp=3"], kinds=("pd", f"{plugin_file}:PD"))
    assert sc.controller.params == {"kp": 3}
    with pytest.raises(ScenarioError, match="controller.params.kp"):
        load_scenario("paper_simulation", [f"controller.kind={plugin_file}:PD", "controller.params.kp=.inf"])
    with pytest.raises(ScenarioError, match="controller.params"):
        load_scenario("paper_simulation", [f"controller.kind={plugin_file}:PD", "controller.params=[1, 2]"])


# ---- failures: one line naming the plug-in, exit 2


@pytest.mark.parametrize(("kind", "says"), [
    ("no_such_module_xyz:PD", "cannot import module 'no_such_module_xyz'"),
    ("{file}:Missing", "has no attribute 'Missing'"),
    ("{dir}/absent.py:PD", "no such file"),
    ("{bad}:PD", "importing"),
    ("{file}:NoUpdate", "has no update(measurement) method"),
    ("{file}:raising_factory", "RuntimeError: cannot build"),
    ("{file}:PD.nope-x", "is not a (dotted) Python name"),
    ("{file}:ClashingSignal", "signal name 'error' is one of the bench's own traces"),
    ("not_an_entry_point_xyz", "or an installed entry point"),
])
def test_a_bad_plugin_is_one_line_naming_it_and_exit_2(kind, says, plugin_file, tmp_path, capsys):
    bad = tmp_path / "broken.py"
    bad.write_text("import no_such_module_either\n")
    kind = kind.format(file=plugin_file, dir=tmp_path, bad=bad)
    out = tmp_path / "out"
    for argv in (["run", "paper_simulation", "--set", f"controller.kind={kind}", "--set", "sim.duration=0.1"],
                 ["compare", "paper_simulation", "--variants", f"pd,{kind}", "--set", "sim.duration=0.1"]):
        assert main([*argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        assert says in err[0] and kind.split(":")[0].split("/")[-1] in err[0], err[0]
    assert not out.exists()       # failed before anything ran (compare: before the pd variant too)


def test_an_exception_inside_update_keeps_and_writes_the_run_so_far(plugin_file, tmp_path, capsys):
    out = tmp_path / "run"
    kind = f"{plugin_file}:FailsAt"
    assert main(["run", "paper_simulation", "--set", "sim.duration=1", "--set", f"controller.kind={kind}",
                 "--set", "controller.params.t_fail=0.25", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ZeroDivisionError: kaboom" in err[0] and "t=0.25" in err[0] and kind in err[0]
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "controller_error" and m["acceptable"] is False
    assert m["control_steps"] == 250 and m["controller_error_at_step"] == 250
    assert "kaboom" in m["violations"][0]
    with np.load(out / "traces.npz") as z:
        assert z["time"].size == 250 and z["time"][-1] == pytest.approx(0.249)
        ref = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.25"]))
        assert np.array_equal(_bits(z["u_command"]), _bits(ref.traces["u_command"]))   # PD up to the failure
    # compare keeps the other variants and the failed one's partial run
    cmp_out = tmp_path / "cmp"
    assert main(["compare", "paper_simulation", "--set", "sim.duration=0.5", "--set", "controller.params.t_fail=0.1",
                 "--variants", f"pd,{kind}", "--out", str(cmp_out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "kaboom" in err[0]
    doc = json.loads((cmp_out / "compare.json").read_text())
    assert doc["ranking"] == ["pd"] and doc["variants"]["my_controllers.FailsAt"]["status"] == "controller_error"
    # sweep: the row says so, the other rows are kept, exit 2
    sw = tmp_path / "sw"
    assert main(["sweep", "paper_simulation", "--set", "sim.duration=0.4", "--set", f"controller.kind={kind}",
                 "--grid", "controller.params.t_fail=0.2,10", "--out", str(sw)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "kaboom" in err[0]
    with (sw / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["controller_error", "ok"]


@pytest.mark.parametrize("every", [1, 7])
def test_an_exception_inside_signals_in_a_later_block_keeps_every_row_before_its_step(every, plugin_file):
    # the failure at t = 1.5 s is in the second block of recorded steps (docs/outputs.md: 1024 a block); the
    # step it happens in ran its update and physics but is not recorded, like a failure in update
    sc = load_scenario("paper_simulation", ["sim.duration=2", f"controller.kind={plugin_file}:SignalsFailAt",
                                            "controller.params.t_fail=1.5", f"record.every={every}"])
    res = run_scenario(sc)
    m = res.metrics
    assert m["status"] == "controller_error" and m["acceptable"] is False and isinstance(res.error, PluginError)
    assert "signals() raised KeyError" in str(res.error) and "t=1.5 s" in str(res.error)
    assert m["control_steps"] == 1500 and m["controller_error_at_step"] == 1500
    tr = res.traces
    assert {tr[c].shape for c in tr} == {(-(-1500 // every),)}
    ref = run_scenario(load_scenario("paper_simulation", ["sim.duration=1.5"])).traces     # the built-in pd
    assert np.array_equal(_bits(tr["u_command"]), _bits(ref["u_command"][::every]))
    # the signal is the plug-in's e = theta_load_meas - theta_ref, which the bench derives as error_meas
    assert np.array_equal(_bits(tr["e_seen"]), _bits(tr["error_meas"]))


@pytest.mark.parametrize(("name", "says"), [("NotANumber", "returned 'ten'"), ("Infinite", "expected a finite torque")])
def test_a_command_that_is_not_a_finite_number_stops_the_run_at_once(name, says, plugin_file):
    res = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.2", f"controller.kind={plugin_file}:{name}"]))
    assert isinstance(res.error, PluginError) and says in str(res.error) and "t=0 s" in str(res.error)
    assert res.metrics["control_steps"] == 0 and res.metrics["acceptable"] is False


def test_the_drive_clips_a_plugin_command_and_the_judge_rejects_it(plugin_file):
    res = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.3", f"controller.kind={plugin_file}:Huge"]))
    lim = res.scenario.plant.torque_limit_output
    assert np.all(res.traces["u_command"] == 1.0e6)
    assert np.allclose(res.traces["u"], lim, rtol=1e-12)          # each motor at its limit: 6 x 0.6 x 50 N*m
    assert lim == 6 * 0.6 * 50
    assert res.metrics["acceptable"] is False
    assert any("drive limit" in v for v in res.metrics["violations"])


# ---- entry points and import paths


def _install_entry_point(site: Path) -> None:
    site.mkdir()
    (site / "tmp_pd_plugin.py").write_text(PLUGIN_SRC)
    dist = site / "tmp_pd_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: tmp-pd-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[actuator_bench.controllers]\ntmp_pd = tmp_pd_plugin:PD\n")


@pytest.mark.slow
def test_an_installed_entry_point_and_an_import_path_run_like_the_builtin(tmp_path, monkeypatch):
    site = tmp_path / "site"
    _install_entry_point(site)
    monkeypatch.syspath_prepend(str(site))
    ref = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.3"]))
    for kind in ("tmp_pd", "tmp_pd_plugin:PD"):
        res = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.3", f"controller.kind={kind}"]))
        assert res.scenario.controller.kind == kind
        assert np.array_equal(_bits(res.traces["u"]), _bits(ref.traces["u"])), kind
    # from the CLI in a fresh interpreter, the distribution found on sys.path
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "compare", "paper_simulation", "--set", "sim.duration=0.3",
                        "--variants", "pd,tmp_pd", "--out", str(tmp_path / "cmp")], capture_output=True, text=True,
                       timeout=300, env={"PYTHONPATH": f"{site}:{ROOT}", "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert doc["variants"]["tmp_pd"]["rms_error"] == doc["variants"]["pd"]["rms_error"]


def test_an_entry_point_named_like_a_builtin_does_not_replace_it(tmp_path, monkeypatch):
    site = tmp_path / "site"
    _install_entry_point(site)
    (site / "tmp_pd_plugin-0.1.dist-info" / "entry_points.txt").write_text(
        "[actuator_bench.controllers]\npd = tmp_pd_plugin:Huge\n")
    monkeypatch.syspath_prepend(str(site))
    res = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.1"]))
    assert res.traces["u_command"].max() < 1e3    # the built-in pd, not the entry point's Huge


# ---- what a plug-in can know


def test_a_plugin_context_holds_no_plant_value_and_its_measurement_only_the_encoders(plugin_file):
    # plant values nobody else uses (the nominal stays the file's); a plug-in that walks everything
    # reachable from its context finds none of them
    plant = {"plant.friction.coulomb": 7.123456, "plant.friction.stiction": 1.234567, "plant.friction.viscous": 13.579,
             "plant.friction.stribeck": 11.1111, "plant.backlash.half_width": 0.0123457, "plant.backlash.stiffness": 8642.1,
             "plant.load_inertia": 11.98765, "plant.reducer_inertia": 0.0123321, "plant.motors.rotor_inertia": 1.3579e-5}
    sc = load_scenario("paper_simulation", ["sim.duration=0.01", f"controller.kind={plugin_file}:Snoop"]
                       + [f"{k}={v}" for k, v in plant.items()])
    run_scenario(sc)
    snoop = resolve(sc.controller.kind)     # the class the run used (the module is imported once)
    seen = snoop.seen
    assert seen, "the walk found nothing: the test would pass vacuously"
    assert sc.nominal.load_inertia in seen and sc.nominal.friction.coulomb in seen   # positive control
    for key, value in plant.items():
        assert all(not math.isclose(x, value, rel_tol=1e-12) for x in seen), key
    assert set(snoop.slots) <= {"step", "time", "theta_load", "theta_motor", "omega_load", "omega_motor",
                                    "theta_ref", "omega_ref", "alpha_ref", "u_last"}
    ctx = context_of(sc)
    assert not hasattr(ctx, "plant") and not hasattr(ctx, "scenario")
    assert {f.name for f in dataclasses.fields(ControllerContext)} == {
        "controller", "nominal", "control_period", "gear_ratio", "motor_count", "torque_limit"}
    # params is a copy: a plug-in changing it changes nothing else
    p = ctx.params
    p["x"] = 1
    assert "x" not in ctx.params and "x" not in sc.controller.params


def test_poisoning_the_plant_after_the_nominal_is_fixed_changes_no_plugin_command(plugin_file):
    import importlib.util

    # the built-ins' honesty test (tests/test_honesty.py), reused: its poisoned plant and its replay
    spec = importlib.util.spec_from_file_location("_honesty_shared", Path(__file__).with_name("test_honesty.py"))
    assert spec is not None and spec.loader is not None
    honesty = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(honesty)
    poisoned_plant, replay = honesty.poisoned_plant, honesty.replay

    sc = load_scenario("paper_experiment", ["sim.duration=0.3", "metrics.settle=0", f"controller.kind={plugin_file}:PD",
                                            "controller.params={kp: 2500, kd: 250}"])
    tr = run_scenario(sc).traces
    u, _ = replay(sc, context_of(sc), tr["theta_load"], tr["theta_motor"])
    assert np.array_equal(_bits(u), _bits(tr["u_command"]))
    u_bad, _ = replay(sc, context_of(poisoned_plant(sc)), tr["theta_load"], tr["theta_motor"])
    assert np.array_equal(_bits(u_bad), _bits(u)) and np.isfinite(u_bad).all()


@pytest.mark.slow
def test_the_console_script_finds_a_plugin_module_in_the_current_directory(tmp_path):
    (tmp_path / "zero_here.py").write_text("import numpy as np\n\nclass Zero:\n    def __init__(self, ctx):\n        pass\n\n"
                                           "    def update(self, m):\n        return np.array([0.0])   # size 1: its element\n")
    code = ("import sys\nsys.path[:] = [p for p in sys.path if p not in ('', '.')]\n"   # as the console script starts
            "from actuator_bench.cli import entry\n"
            "sys.argv = ['actuator-bench', 'run', 'paper_simulation', '--set', 'sim.duration=0.1', '--set',"
            " 'controller.kind=zero_here:Zero', '--out', 'out']\nentry()\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    with np.load(tmp_path / "out" / "traces.npz") as z:
        assert np.all(z["u_command"] == 0.0) and z["time"].size == 100
