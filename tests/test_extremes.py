"""Extreme finite values, YAML dates and tags, MuJoCo's warnings (issue 17, item 4).

The held-out corpus cases (a 1e308 gear ratio, a 1e-320 reducer inertia, a load 1e16 x the
reducer-side inertia, a date as a value) are refused in one line naming the key; MuJoCo's
warnings land in the run's reason, never in a MUJOCO_LOG.TXT of the working directory (the
autouse fixture of conftest.py checks that for every test; these tests make MuJoCo warn).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from mujoco import batch as mjbatch

from actuator_bench.config.overrides import nominal_overrides
from actuator_bench.config.scenario import load_scenario
from actuator_bench.config.validation import MAX_INERTIA_RATIO
from actuator_bench.errors import ScenarioError
from actuator_bench.fields import MJ_MAXVAL, MJ_MINVAL, SQRT_DBL_MAX
from actuator_bench.plant import mjlog

SHORT = ["--set", "sim.duration=0.05"]
#: a plant MuJoCo accepts and a controller whose command overflows to NaN at control step 12
#: (the LuGre observer's error gain at the top of the double range): MuJoCo warns (mjWARN_BADCTRL)
NAN_COMMAND = ["--set", "controller.kind=lugre", "--set", "controller.lugre.k=1.7e308"]


def test_the_mujoco_limits_are_mujocos():
    assert MJ_MINVAL == mujoco.mjMINVAL and MJ_MAXVAL == mujoco.mjMAXVAL
    assert SQRT_DBL_MAX * SQRT_DBL_MAX <= sys.float_info.max < SQRT_DBL_MAX * SQRT_DBL_MAX * (1 + 1e-15)


@pytest.mark.parametrize("assignment, key, allowed", [
    ("plant.gear_ratio=1e308", "plant.gear_ratio", "<= 1.341e+154"),
    ("plant.motors.rotor_inertia=1e10;plant.gear_ratio=1e150", "plant.gear_ratio", "reflected inertia"),
    ("plant.reducer_inertia=1e-320", "plant.reducer_inertia", "> 1e-15"),
    ("plant.load_inertia=1e-320", "plant.load_inertia", "> 1e-15"),
    ("plant.load_inertia=1e16", "plant.load_inertia", f"{MAX_INERTIA_RATIO:.0e} x the reducer-side inertia"),
    ("plant.backlash.half_width=5e-324", "plant.backlash.half_width", ">= 1e-15"),
    ("sim={timestep: 1e-300, control_period: 1e-300, duration: 3e-300}", "sim.timestep", ">= mjMINVAL = 1e-15"),
    ("reference.frequency=1e200", "reference.frequency", "mjMAXVAL"),
    ("reference.amplitude=1e11", "reference.amplitude", "mjMAXVAL"),
    ("sensors.load_encoder.noise_std=1e300", "sensors.load_encoder.noise_std", "<= 1e+10"),
])
def test_the_corpus_extremes_are_refused_in_one_line_naming_the_key(tmp_path, cli_in_process, assignment, key, allowed):
    sets = [x for a in assignment.split(";") for x in ("--set", a)]
    r = cli_in_process("run", "paper_simulation", *([] if assignment.startswith("sim") else SHORT), *sets, "--out", "out",
                       cwd=tmp_path)
    status, err = r.returncode, r.stderr
    assert status == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"actuator-bench: error: {key}: expected ") and allowed in err, err
    assert sorted(os.listdir(tmp_path)) == []


def test_the_bounds_refuse_no_plausible_plant():
    # the reviewer's ranges: load 1e-6 .. 1e4 kg*m^2, gear ratio 1 .. 1e4 (the stiffness scaled with
    # the load so the contact mode stays integrable at the 0.5 ms step)
    for load in (1e-6, 1e-3, 1.0, 1e2, 1e4):
        for gear in (1.0, 10.0, 1e3, 1e4):
            load_scenario("paper_simulation", [f"plant.load_inertia={load}", f"plant.gear_ratio={gear}",
                                               f"plant.backlash.stiffness={min(1e4, 1e6 * load)}"])
    load_scenario("paper_simulation", ["plant.reducer_inertia=1e-6", "plant.motors.rotor_inertia=0",
                                       "plant.gear_ratio=1", "plant.load_inertia=1e4", "plant.backlash.stiffness=1"])


def test_a_dcmotor_saturation_that_would_accelerate_past_mjmaxval_is_refused_with_its_bound():
    sc = load_scenario("paper_simulation")
    bound = MJ_MAXVAL * sc.plant.reducer_side_inertia / (sc.plant.motors.count * sc.plant.gear_ratio)   # [N*m]
    dc = ["plant.motors.drive=current", "plant.motors.torque_constant=0.06"]
    load_scenario("paper_simulation", dc + [f"plant.motors.current_limit={bound * 0.99 / 0.06}"])
    with pytest.raises(ScenarioError, match=r"plant\.motors\.current_limit: expected a saturation torque_constant\*"):
        load_scenario("paper_simulation", dc + [f"plant.motors.current_limit={bound * 1.01 / 0.06}"])
    # the ideal torque drive's limit only clips the command: a run that uses it diverges (tests/test_cli.py)
    load_scenario("paper_simulation", ["plant.motors.torque_limit=1e12"])


def test_the_thermal_and_electrical_time_constants_are_bounded_by_the_step():
    dc = ["plant.motors.drive=voltage", "plant.motors.thermal.resistance=1.0"]
    load_scenario("paper_simulation", dc + ["plant.motors.thermal.capacitance=3.4e-4"])   # h/tau = 1.47
    with pytest.raises(ScenarioError, match=r"plant\.motors\.thermal\.capacitance: expected >= 0\.0003333"):
        load_scenario("paper_simulation", dc + ["plant.motors.thermal.capacitance=3.2e-4"])
    with pytest.raises(ScenarioError, match=r"plant\.motors\.inductance: expected 0 \(algebraic current\) or >= "):
        load_scenario("paper_simulation", ["plant.motors.drive=voltage", "plant.motors.inductance=1e-16"])
    load_scenario("paper_simulation", ["plant.motors.drive=voltage", "plant.motors.inductance=0"])


@pytest.mark.parametrize("text, expected", [("2026-12-23", "2026-12-23"),
                                             ("2001-12-14t21:59:43.10-05:00", "2001-12-14t21:59:43.10-05:00")])
def test_a_date_is_read_as_text(text, expected):
    assert load_scenario("paper_simulation", [f"name={text}"]).name == expected
    with pytest.raises(ScenarioError, match="sim.duration: expected a number, got '2026-12-23'"):
        load_scenario("paper_simulation", ["sim.duration=2026-12-23"])


@pytest.mark.parametrize("text, tag", [("!!timestamp 2001-12-14", "!!timestamp"), ("!!timestamp x", "!!timestamp"),
                                       ("!!binary aGk=", "!!binary"), ("!!set {a, b}", "!!set"),
                                       ("!!omap [a: 1]", "!!omap")])
def test_object_tags_are_refused_in_one_line(tmp_path, text, tag):
    with pytest.raises(ScenarioError, match=f"name: expected YAML without the tag {tag} "):
        load_scenario("paper_simulation", [f"name={text}"])
    (tmp_path / "s.yaml").write_text(f"name: x\nsim:\n  duration: {text}\n")
    with pytest.raises(ScenarioError, match=f"expected YAML without the tag {tag} "):
        load_scenario(tmp_path / "s.yaml")
    (tmp_path / "n.yaml").write_text(f"nominal:\n  load_inertia: {text}\n")
    with pytest.raises(ScenarioError, match=f"--nominal: expected YAML without the tag {tag} "):
        nominal_overrides(tmp_path / "n.yaml")


def test_a_nominal_file_round_trips_its_values_and_refuses_binary(tmp_path):
    (tmp_path / "n.yaml").write_text("nominal:\n  friction: {viscous: 3.5e-3, coulomb: 2}\n  load_inertia: 4.0\n")
    sc = load_scenario("paper_simulation", nominal_overrides(tmp_path / "n.yaml"))
    assert (sc.nominal.friction.viscous, sc.nominal.friction.coulomb, sc.nominal.load_inertia) == (3.5e-3, 2.0, 4.0)
    (tmp_path / "b.yaml").write_bytes(b"\xff\xfe\x00\x01binary")
    with pytest.raises(ScenarioError, match="--nominal: expected a readable UTF-8 YAML file"):
        nominal_overrides(tmp_path / "b.yaml")


def test_mujoco_warnings_go_to_the_caller_not_to_a_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mjlog.install()
    assert mujoco.get_mju_user_warning() is not None and not mujoco.MjLogConfig.get().logto_file
    m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><joint/><geom size="1"/></body></worldbody></mujoco>')
    d = mujoco.MjData(m)
    mjlog.take()
    d.qvel[0] = np.nan
    mujoco.mj_step(m, d)
    assert mjlog.take() == ["Nan, Inf or huge value in QVEL at DOF 0. The simulation is unstable. Time = 0.0000."]
    # mujoco.batch's threads: every simulation's warning is kept, whichever thread raised it
    b = mjbatch.Batch(m, nsim=6, nthread=2)
    b.bind("qvel")[:, 0] = np.nan
    b.step(nstep=2)
    assert len(mjlog.take()) == 6 and b.warning[..., 1].sum() == 6
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("module", [
    # a fresh interpreter each: the fast path keeps the physics backend and the run loop, the rest is slow
    *(pytest.param(m, marks=pytest.mark.slow) for m in ("actuator_bench.plant.builder", "actuator_bench.studies.probes",
                                                        "actuator_bench.studies.drive_probes")),
    "actuator_bench.plant.stepper", "actuator_bench.runs.runner",
    *(pytest.param(m, marks=pytest.mark.slow) for m in ("actuator_bench.studies.check", "actuator_bench.runs.sweep",
                                                        "actuator_bench.runs.batch", "actuator_bench.runs.compare",
                                                        "actuator_bench.env"))])
def test_every_command_module_routes_mujocos_warnings(tmp_path, module):
    # run in a fresh interpreter: importing the module is enough to keep MUJOCO_LOG.TXT out of the cwd
    # (identify and analyze step MuJoCo only through the runner and the probes; analyze's predictions none)
    if module == "actuator_bench.env":
        pytest.importorskip("gymnasium")
    code = (f"import {module}, mujoco; assert mujoco.get_mju_user_warning() is not None; "
            "assert not mujoco.MjLogConfig.get().logto_file")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path, timeout=120,
                   env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))


@pytest.mark.parametrize("argv", [
    ["run", "paper_simulation", *SHORT, *NAN_COMMAND],
    ["compare", "paper_simulation", "--variants", "lugre", *SHORT, "--set", "controller.lugre.k=1.7e308"],
    ["sweep", "paper_simulation", *SHORT, "--set", "controller.kind=lugre", "--grid", "controller.lugre.k=1.7e308,1e3"],
    ["check", "paper_simulation", "--max-halvings", "2", *SHORT, *NAN_COMMAND],
])
def test_a_run_that_makes_mujoco_warn_says_so_in_one_line_and_writes_no_log(tmp_path, cli_in_process, argv):
    r = cli_in_process(*([*argv, "--out", "out"] if argv[0] != "check" else argv), cwd=tmp_path)
    status, err = r.returncode, r.stderr
    assert "Traceback" not in err and not (tmp_path / "MUJOCO_LOG.TXT").exists(), err
    assert set(os.listdir(tmp_path)) <= {"out"}
    if argv[0] == "sweep":   # the batch goes on; the row says why it stopped
        rows = (tmp_path / "out" / "sweep.csv").read_text()
        assert "diverged" in rows and status == 0 and err == "", (status, err)
        assert (tmp_path / "out" / "sweep.png").stat().st_size > 0   # an axis from 1e3 to 1.7e308 is drawn (log)
        return
    assert status == 3 and len(err.strip().splitlines()) == 1, err
    assert "mjWARN_BADCTRL" in err and "MuJoCo: Nan, Inf or huge value in CTRL" in err, err
    if argv[0] == "run":
        reason = json.loads((tmp_path / "out" / "metrics.json").read_text())["diverged_reason"]
        assert "the controller's command overflowed" in reason and "MuJoCo: Nan, Inf" in reason


def test_a_presliding_probe_of_astronomic_length_is_refused_in_one_line(tmp_path, cli_in_process):
    # legs of 400 bristle time constants of a 1e196 kg*m^2 reducer side: 1e98 s (was numpy's "Maximum allowed size")
    r = cli_in_process("probe", "presliding", "paper_simulation", "--set", "plant.friction.model=lugre",
                       "--set", "plant.gear_ratio=1e100", "--out", "out", cwd=tmp_path)
    status, err = r.returncode, r.stderr
    assert status == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith("actuator-bench: error: plant.friction.bristle_stiffness: expected ") and "1e+07 physics" in err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
