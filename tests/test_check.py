"""The time-step accuracy check: the rest threshold against the solver, the verdicts, the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.plant.builder import build_model
from actuator_bench.plant.stepper import Plant
from actuator_bench.studies.check import (
    REST_FACTOR,
    TOL_TRAJECTORY_J0,
    _extrapolate,
    check_timestep,
    rest_velocity,
    stick_statistics,
)

#: a stiff, light, lightly damped set (an independent reference simulator found 0.5 ms inaccurate on it)
STIFF = ["plant.gear_ratio=80", "plant.motors.count=4", "plant.backlash.stiffness=2.5e4",
         "plant.backlash.half_width=0.004", "plant.load_inertia=1.7", "plant.friction.viscous=2.5"]


def _drive(sc, torque):
    """Apply ``torque(k)`` [N*m, output shaft] for each control period k; per sample |omega_reducer|
    and the magnitude of the reducer's frictionloss constraint force (last substep)."""
    plant = Plant(build_model(sc), sc)
    d = plant.d
    w, f = [], []
    for k in range(len(torque)):
        plant.set_command(torque[k])
        plant.advance()
        w.append(abs(d.qvel[plant.ir]))
        rows = [i for i in range(d.nefc)
                if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF and d.efc_id[i] == plant.ir]
        f.append(abs(d.efc_force[rows[0]]) if rows else 0.0)
    assert plant.warnings() == 0
    return np.array(w), np.array(f)


@pytest.mark.parametrize("extra", [[], ["sim.noslip_iterations=0"], STIFF])
def test_rest_threshold_agrees_with_the_friction_constraint_holding(extra):
    # truth from the solver, not from the velocity: the frictionloss constraint holds (stuck) exactly
    # when its force is strictly inside the breakaway bound; sliding, it sits on the bound
    sc = load_scenario("paper_simulation", extra)
    fb = sc.plant.friction.breakaway
    k = np.arange(4000)
    # 0.5 s at 2*F_b (slides), 0.5 s at 0.5*F_b (decelerates and sticks), sign flipping every second
    torque = np.where((k // 500) % 2 == 0, 2.0, 0.5) * fb * np.where((k // 1000) % 2 == 0, 1.0, -1.0)
    w, f = _drive(sc, torque)
    by_velocity = w < rest_velocity(sc)
    by_force = f < fb * (1.0 - 1e-9)
    assert by_force.any() and (~by_force).any()
    disagree = np.flatnonzero(by_velocity != by_force)
    # they differ only on a sample where something happens within the period (a torque switch, a
    # stop or a breakaway between the last substep's force and the period's end velocity)
    events = set(np.flatnonzero(np.diff(by_force.astype(int))) + 1) | set(np.flatnonzero(np.diff(torque)) + 1)
    assert disagree.size <= 0.005 * k.size
    assert all(any(abs(i - e) <= 8 for e in events) or i < 50 for i in disagree), disagree


@pytest.mark.parametrize("noslip", [2, 0])
def test_holds_below_breakaway_are_at_rest_and_pushes_above_agree_with_the_solver(noslip):
    sc = load_scenario("paper_simulation", [f"sim.noslip_iterations={noslip}"])
    fb = sc.plant.friction.breakaway
    w, _ = _drive(sc, np.full(2000, 0.9 * fb))
    assert stick_statistics(w, rest_velocity(sc)) == (1.0, 0)
    # the held shaft's slip: round-off with noslip; without it, at most the soft constraint's
    # residual F_b (1 - d0) h / I_red that the threshold is 100x above (measured 1.9e-6 vs 2.13e-6 rad/s)
    assert w.max() <= (1e-12 if noslip else rest_velocity(sc) / REST_FACTOR)
    for factor in (1.1, 2.0, 3.0):
        # slides, meets the load across the play, stops against it once, slides on: one onset (the
        # solver may also hold for a substep at the first contact, inside one period: not a sample at rest)
        w, f = _drive(sc, np.full(2000, factor * fb))
        frac, onsets = stick_statistics(w, rest_velocity(sc))
        frac_f, _ = stick_statistics(np.where(f < fb * (1 - 1e-9), 0.0, 1.0), 0.5)
        assert onsets == 1 and abs(frac - frac_f) * w.size <= 1 + 1e-9   # one sample at most


def test_rest_velocity_is_the_frictionloss_slip_bound_with_margin():
    # F_b (1 - d0) h / I_red with I_red = 0.01 + 6 * 1.42e-5 * 50^2 = 0.223 kg*m^2: 2.13e-6 rad/s, x100
    sc = load_scenario("paper_simulation")
    assert rest_velocity(sc) == pytest.approx(100 * 9.5 * 1e-4 * 5e-4 / 0.223, rel=1e-12)


def test_paper_simulation_is_converged_and_converges_at_first_order():
    res = check_timestep(load_scenario("paper_simulation", ["sim.duration=3"]), max_halvings=2)
    assert res["converged"] is True and res["converged_timestep"] == 5e-4
    assert [s["substeps"] for s in res["steps"]] == [2, 4, 8]
    assert [s["timestep"] for s in res["steps"]] == [5e-4, 2.5e-4, 1.25e-4]
    a, b = res["comparisons"]
    # semi-implicit Euler is first order: halving the step halves the trajectory difference
    assert 1.6 < a["theta_load_max_diff"] / b["theta_load_max_diff"] < 2.4
    assert a["theta_load_max_diff_over_j0"] < TOL_TRAJECTORY_J0


@pytest.mark.slow
def test_stiff_light_set_of_issue_10_is_not_converged():
    # the load rattles in the 0.004 rad play after the reversal at 5 s; which flank it is on at a given
    # sample depends on the step at every step tried (0.5 ms ... 62.5 us)
    res = check_timestep(load_scenario("paper_simulation", STIFF + ["sim.duration=7"]), max_halvings=3)
    assert res["converged"] is False and res["converged_timestep"] is None
    first = res["comparisons"][0]
    assert not first["within_tolerance"]["theta_load"] and first["theta_load_max_diff_over_j0"] > 0.3
    assert len(res["steps"]) == 4 and all(not p["converged"] for p in res["comparisons"])
    # measured (docs/scenarios.md): the stick statistics themselves agree across the steps on this set
    assert first["within_tolerance"]["stuck_fraction"] and first["within_tolerance"]["stick_onsets"]


def test_extrapolation_needs_observed_first_order_convergence():
    def pair(h, dth):
        return {"timesteps": [h, h / 2], "rms_error_rel_diff": 0.0, "max_error_rel_diff": 0.0, "stuck_fraction_diff": 0.0,
                "theta_load_max_diff": dth, "within_tolerance": {"stick_onsets": True}}
    j0 = 0.01
    tol = TOL_TRAJECTORY_J0 * j0
    # differences of 8, 4, 2 tolerances from h, h/2, h/4: 1 from h/8, which meets it
    pairs = [pair(1e-3, 8 * tol), pair(5e-4, 4 * tol), pair(2.5e-4, 2 * tol)]
    assert _extrapolate(pairs, j0) == pytest.approx(1e-3 / 8)
    assert _extrapolate([pair(1e-3, 8.5 * tol), pair(5e-4, 4.5 * tol), pair(2.5e-4, 2.2 * tol)], j0) == pytest.approx(1e-3 / 16)
    # not shrinking (chaotic): no extrapolation
    assert _extrapolate([pair(1e-3, 8 * tol), pair(5e-4, 9 * tol), pair(2.5e-4, 4 * tol)], j0) is None


@pytest.mark.slow
def test_check_cli_json_and_text():
    p = subprocess.run([sys.executable, "-m", "actuator_bench", "check", "paper_simulation", "--set", "sim.duration=1",
                        "--json"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["converged"] is True and len(doc["steps"]) == 3
    for s in doc["steps"]:
        assert {"rms_error", "max_error", "stuck_fraction", "stick_onsets"} <= set(s)
    p = subprocess.run([sys.executable, "-m", "actuator_bench", "check", "paper_simulation", "--set", "sim.duration=1",
                        "--max-halvings", "1"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "--max-halvings" in p.stderr


# ------------------------------------------------------------------ the verdict: h/2 and h/4 both agree with h

#: a voltage-driven step of 0.5 rad under pid (issue 20: check passed a step whose load-angle error was above
#: its own bar): an event near 8.5 s resolves one way at 0.5 ... 0.125 ms and the other way from 62.5 us down
VOLTAGE_STEP = ["plant.motors.drive=voltage", "reference.kind=step", "reference.amplitude=0.5", "controller.kind=pid",
                "sim.duration=10"]


def _theta(sc, timestep):
    from actuator_bench.runs.runner import run_scenario
    from actuator_bench.studies.check import with_timestep

    return np.asarray(run_scenario(with_timestep(sc, timestep)).traces["theta_load"])


def _row(h, onsets=3):
    return {"timestep": h, "status": "ok", "rms_error": 0.1, "max_error": 0.2, "stuck_fraction": 0.5, "stick_onsets": onsets}


def test_the_verdict_sees_an_event_that_flips_between_h_half_and_h_quarter():
    from actuator_bench.studies.check import verdict

    j0, t = 0.01, np.linspace(0.0, 1.0, 101)
    rows = [_row(h) for h in (1e-3, 5e-4, 2.5e-4)]
    smooth = [{"theta_load": np.sin(t) + c * h} for c, h in zip((4.0,) * 3, (1e-3, 5e-4, 2.5e-4))]  # error C h
    v = verdict(rows, smooth, j0)
    # first order: 2 |d| vs h/2 and 4/3 |d| vs h/4 are both the error at h, C h = 4e-3 rad = 0.4 j0
    assert v["theta_load_error_over_j0"] == pytest.approx(0.4, rel=1e-9)
    assert v["theta_load_max_diff_over_j0"] == pytest.approx([0.2, 0.3], rel=1e-9) and not v["converged"]
    # h and h/2 agree to 0.02 j0 (a pair alone passes), but at h/4 the load sits 0.5 j0 elsewhere after t = 0.6
    flip = np.where(t > 0.6, 0.5 * j0, 0.0)
    v = verdict(rows, [{"theta_load": np.sin(t)}, {"theta_load": np.sin(t) + 2e-4}, {"theta_load": np.sin(t) + flip}], j0)
    assert v["theta_load_max_diff_over_j0"][0] == pytest.approx(0.02) and not v["within_tolerance"]["theta_load"]
    # the onset counts: h/2 agrees with h, h/4 does not
    same = [{"theta_load": np.sin(t)}] * 3
    v = verdict([_row(1e-3, 20), _row(5e-4, 20), _row(2.5e-4, 26)], same, j0)
    assert v["within_tolerance"]["theta_load"] and not v["within_tolerance"]["stick_onsets"] and not v["converged"]
    assert verdict([_row(1e-3, 20), _row(5e-4, 21), _row(2.5e-4, 19)], same, j0)["converged"]


def test_a_converged_verdict_is_confirmed_by_a_sixteen_times_finer_run():
    sc = load_scenario("paper_simulation", ["sim.duration=3"])
    res = check_timestep(sc)
    assert res["converged"] is True and len(res["verdicts"]) == 1
    v = res["verdicts"][0]
    j0, h = sc.plant.backlash.half_width, sc.sim.timestep
    # the independent measure: the load angle at h against a run at h/16 (whose own error is h/16's: 1/16 of h's)
    measured = float(np.max(np.abs(_theta(sc, h) - _theta(sc, h / 16)))) / j0 * 16 / 15
    assert measured < TOL_TRAJECTORY_J0
    assert v["theta_load_error_over_j0"] == pytest.approx(measured, rel=0.25)   # the first-order estimate


@pytest.mark.slow
def test_voltage_drive_step_is_converged_only_where_a_much_finer_run_says_so():
    sc = load_scenario("paper_simulation", VOLTAGE_STEP)
    res = check_timestep(sc)
    j0, h = sc.plant.backlash.half_width, sc.sim.timestep
    chosen = res["converged_timestep"]
    assert res["converged"] is False and chosen is not None and chosen < h
    # independent: every step tried until the chosen one, against a run 8 times finer than the chosen step
    ref = _theta(sc, chosen / 8)
    steps = [h / 2 ** k for k in range(round(math.log2(h / chosen)) + 1)]
    error = {s: float(np.max(np.abs(_theta(sc, s) - ref))) / j0 for s in steps}
    assert error[chosen] < TOL_TRAJECTORY_J0                               # the chosen step meets the bar ...
    assert all(error[s] > TOL_TRAJECTORY_J0 for s in steps if s > chosen)  # ... and no coarser step does
    # what the old rule (one pair) passed: a step whose difference with h/2 is within the bar, its error not
    passed_by_a_pair = [p["timesteps"][0] for p in res["comparisons"] if p["converged"]]
    assert passed_by_a_pair and passed_by_a_pair[0] > chosen and error[passed_by_a_pair[0]] > TOL_TRAJECTORY_J0
