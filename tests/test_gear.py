"""Gear efficiency (plant.gear_efficiency, plant.gear_backdrive_efficiency): the mesh loss acts against
the power flow (Modelica's LossyGear: the output gets eta of the input driving, the input gets eta_b of
the output back-driven), measured through the physics against that law and against independent
solutions of the shaft's equation of motion."""

from __future__ import annotations

import csv
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.laws import tustin_friction
from actuator_bench.plant import native
from actuator_bench.plant.builder import build_model
from actuator_bench.plant.stepper import Plant
from actuator_bench.studies.drive_probes import gear_full_loss_speed, probe_gear


@pytest.mark.parametrize("sets, eta, eta_b", [
    (["plant.gear_efficiency=0.7"], 0.7, 0.7),
    (["plant.gear_efficiency=0.93", "plant.gear_backdrive_efficiency=0.81"], 0.93, 0.81),
    (["plant.gear_efficiency=0.93", "plant.motors.drive=voltage"], 0.93, 0.93),
    ([], 1.0, 1.0),
])
def test_probe_measures_the_set_efficiency_in_both_directions(sets, eta, eta_b):
    res = probe_gear(load_scenario("paper_simulation", sets))
    assert res.warnings == 0
    assert set(res.direction) == {"drive", "backdrive"}
    drive = res.direction == "drive"
    # the bar of the issue: the set efficiency within 1 % in both directions, every hold
    np.testing.assert_allclose(res.efficiency[drive], eta, rtol=0.01)
    np.testing.assert_allclose(res.efficiency[~drive], eta_b, rtol=0.01)
    # the direction is the sign of the power flow tau_in * w, independent of the code's own choice
    np.testing.assert_array_equal(drive, res.torque_input * res.omega > 0)
    # driving the output gets less than the input; back-driven the output must push more than the input gets
    if eta < 1:
        assert np.all(np.abs(res.torque_output[drive]) < np.abs(res.torque_input[drive]))
        assert np.all(np.abs(res.torque_output[~drive]) > np.abs(res.torque_input[~drive]))


@pytest.mark.slow
def test_probe_cli_writes_gear_csv(tmp_path):
    out = tmp_path / "g"
    p = subprocess.run([sys.executable, "-m", "actuator_bench", "probe", "gear", "paper_simulation", "--set",
                        "plant.gear_efficiency=0.8", "--out", str(out), "--quiet"], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    with open(out / "gear.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["direction"] for r in rows} == {"drive", "backdrive"}
    for r in rows:
        t_in, t_out = float(r["torque_input"]), float(r["torque_output"])
        measured = t_out / t_in if r["direction"] == "drive" else t_in / t_out
        assert abs(measured - 0.8) < 0.008 and abs(float(r["efficiency"]) - measured) < 1e-9
    assert (out / "gear.png").is_file() and (out / "gear_summary.json").is_file()


@pytest.mark.parametrize("value", [pytest.param("0", marks=pytest.mark.slow), pytest.param("-0.1", marks=pytest.mark.slow),
                                   "1.2"])   # two real-executable runs each: one value in the fast path
def test_efficiency_out_of_bounds_is_one_line(value, tmp_path):
    for key in ("plant.gear_efficiency", "plant.gear_backdrive_efficiency"):
        p = subprocess.run([sys.executable, "-m", "actuator_bench", "probe", "gear", "paper_simulation", "--set",
                            f"{key}={value}", "--out", str(tmp_path / "x")], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2
        line = p.stderr.strip()
        assert "\n" not in line and key in line and value in line and "Traceback" not in p.stderr


def test_lossless_gear_builds_the_model_as_before():
    """Default efficiency 1: no loss actuator, no gear numeric: the model (and every number) as before."""
    built = build_model(load_scenario("paper_simulation"))
    assert built.gear_loss_actuator == -1
    assert built.model.nu == 6
    with pytest.raises(KeyError):
        built.model.numeric(native.NUMERIC_GEAR)
    lossy = build_model(load_scenario("paper_simulation", ["plant.gear_efficiency=0.9"]))
    assert lossy.gear_loss_actuator == lossy.model.nu - 1 > max(lossy.motor_ids)


@pytest.mark.parametrize("w, u", [(0.8, 120.0), (-0.8, 120.0), (0.5, -60.0), (-2.0, -150.0)])
def test_loss_uses_the_motor_forces_of_the_same_step(w, u):
    """The loss actuator's force in a step is the law applied to the motors' forces of THAT step (it relies
    on MuJoCo computing the actuator forces in id order; a stale or missing force would fail here)."""
    eta, eta_b = 0.8, 0.6
    sc = load_scenario("paper_simulation", [f"plant.gear_efficiency={eta}", f"plant.gear_backdrive_efficiency={eta_b}"])
    built = build_model(sc)
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    d.qvel[built.dof_reducer] = w
    plant.set_command(u)
    mujoco.mj_forward(m, d)
    tau_in = sc.plant.gear_ratio * float(np.sum(d.actuator_force[list(built.motor_ids)]))
    assert tau_in == pytest.approx(u, rel=1e-12)
    expected = (eta - 1.0) * tau_in if tau_in * w > 0 else (1.0 / eta_b - 1.0) * tau_in
    assert d.actuator_force[built.gear_loss_actuator] == pytest.approx(expected, rel=1e-12)
    # it opposes the motion, and the recorded u stays the motors' torque
    assert d.actuator_force[built.gear_loss_actuator] * w < 0
    d.userdata[0] = 1.0
    mujoco.mj_forward(m, d)
    assert d.userdata[native.USERDATA["actuator"]] == pytest.approx(u, rel=1e-12)


def _spin(sc, w0: float, u: float, seconds: float) -> np.ndarray:
    built = build_model(sc)
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    m.jnt_range[m.joint("slack").id] = [-10.0, 10.0]   # the load stays behind in the play: the reducer alone
    d.qvel[built.dof_reducer] = w0
    plant.set_command(u)
    out = []
    for _ in range(int(round(seconds / m.opt.timestep))):
        plant.step_physics()
        out.append(d.qvel[built.dof_reducer])
    return np.array(out)


@pytest.mark.parametrize("w0, u, eta, eta_b", [(0.0, 90.0, 0.7, 0.7), (6.0, -40.0, 0.9, 0.55)])
def test_spin_up_and_braking_follow_the_lossy_equation_of_motion(w0, u, eta, eta_b):
    """The reducer alone (load in the open play) under a constant motor torque: driving from rest
    (J w' = eta*u - F(w)) and braking a spinning shaft (back-driven: J w' = u/eta_b - F(w)), against
    scipy's Radau solution of that ODE with eq (2)'s friction; J = reducer + reflected rotors (the
    mesh carries the motors' whole torque: docs/plant.md)."""
    sc = load_scenario("paper_simulation", [f"plant.gear_efficiency={eta}", f"plant.gear_backdrive_efficiency={eta_b}"])
    f = sc.plant.friction
    J = sc.plant.reducer_side_inertia
    seconds = 0.03

    def rhs(_t, y):
        w = y[0]
        k = eta if u * w > 0 else 1.0 / eta_b
        return [(k * u - tustin_friction(w, f.coulomb, f.stiction, f.viscous, f.stribeck)) / J]

    sim = _spin(sc, w0, u, seconds)
    t = np.arange(1, sim.size + 1) * sc.sim.timestep
    ref = solve_ivp(rhs, (0.0, seconds), [w0], method="Radau", t_eval=t, rtol=1e-10, atol=1e-12).y[0]
    # the loss is evaluated from the state at the start of each step and is 0 at w = 0 (tanh, cap): a
    # step that starts at rest (from rest, or a reversal) runs lossless, one impulse lam*|u|*h of
    # momentum that then stays (the ODE has no restoring term); plus the first-order integrator's error
    lam = max(1.0 - eta, 1.0 / eta_b - 1.0)
    one_step = lam * abs(u) * sc.sim.timestep / J
    span = float(np.max(np.abs(ref - w0)))
    err = np.abs(sim - ref)
    assert float(np.max(err)) < 1.1 * one_step + 0.002 * span
    assert float(np.max(err)) > 0.2 * one_step if w0 == 0 else True   # the bound is not vacuous from rest
    # and the lossless shaft would be far off: the loss is really there
    lossless = solve_ivp(lambda _t, y: [(u - tustin_friction(y[0], f.coulomb, f.stiction, f.viscous, f.stribeck)) / J],
                         (0.0, seconds), [w0], method="Radau", t_eval=t, rtol=1e-10, atol=1e-12).y[0]
    assert float(np.max(np.abs(sim - lossless))) > 0.05 * span


def test_full_loss_speed_is_where_the_cap_lets_go():
    """Below gear_full_loss_speed the native law caps the loss at (J/h)*|w| (no reversal within a step):
    the probe's measured efficiency there is above the set one by what the cap removes."""
    sc = load_scenario("paper_simulation", ["plant.gear_efficiency=0.7"])
    u = 162.0
    w_full = gear_full_loss_speed(sc, u)
    sim = _spin(sc, 0.0, u, 0.002)
    assert np.all(np.diff(sim) > 0)    # monotone from rest: no chatter at zero power flow
    built = build_model(sc)
    plant = Plant(built, sc)
    for w, capped in ((0.5 * w_full, True), (2.0 * w_full, False)):
        mujoco.mj_resetData(plant.m, plant.d)
        plant.d.qvel[built.dof_reducer] = w
        plant.set_command(u)
        mujoco.mj_forward(plant.m, plant.d)
        loss = -plant.d.actuator_force[built.gear_loss_actuator]
        full = 0.3 * u * np.tanh(w / sc.plant.gear_loss_speed)
        cap = sc.plant.reducer_side_inertia / sc.sim.timestep * w
        assert loss == pytest.approx(min(full, cap), rel=1e-12)
        assert (loss < full) == capped


def test_a_lossy_run_completes_and_batches_equal_single_runs():
    from actuator_bench.runs.batch import run_batch
    from actuator_bench.runs.runner import run_scenario

    scs = [load_scenario("paper_simulation", ["sim.duration=2", f"plant.gear_efficiency={e}"]) for e in (0.8, 0.95)]
    single = [run_scenario(sc) for sc in scs]
    for r in single:
        assert r.diverged is None and np.all(np.isfinite(r.traces["theta_load"]))
    batch = run_batch(scs)
    for r, b in zip(single, batch):
        for name in ("error", "u", "friction_true", "torque_transmitted"):
            np.testing.assert_array_equal(np.asarray(r.traces[name]), b.traces[name])
    # the loss costs tracking: the less efficient gear ends further from the lossless run
    ideal = run_scenario(load_scenario("paper_simulation", ["sim.duration=2"]))
    e = [float(np.max(np.abs(np.asarray(r.traces["theta_load"]) - np.asarray(ideal.traces["theta_load"])))) for r in single]
    assert e[0] > e[1] > 0
