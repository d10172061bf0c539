"""The built-in kind ``backlash_servo`` (issue 21 item 5): physical facts against independent expectations.

* its gains are the closed forms of the nominal model (docs/compensators.md, the gains table);
* on a ramp above the gate speed its steady-state error is the equilibrium its mechanism predicts from the
  nominal model (and, with a wider play than it believes, from that play), whatever the friction;
* it does not hunt after a sensor-offset kick where ``pid_ff`` does (the judge and an independent count of
  the load's velocity sign changes agree);
* it tracks the bench sine at least 2x more precisely than ``dob`` (and than ``pid_ff``);
* the integral cannot act at rest; the nominal model is what it uses (a poisoned nominal shows, the plant cannot).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import actuator_bench as ab
from actuator_bench.config.context import context_of, make_controller
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.sensors import Measurement
from actuator_bench.judge.analysis import analyze

KIND = "backlash_servo"
#: the built-in plant (= nominal) of paper_simulation: load inertia J2, mesh stiffness K, half play j0 [SI]
J2, K, J0 = 10.77, 1.0e4, 0.01
#: reducer-side inertia J1 = reducer + 6 rotors * N^2 [kg*m^2], the breakaway alpha0 + alpha1 [N*m], the limit [N*m]
J1, LIMIT = 0.01 + 6 * 1.42e-5 * 50 ** 2, 180.0
#: the defaults: load loop a quarter of the anti-resonance, zeta 1; 20 Hz / 0.7 servo; observer 8 x; widths [N*m]
WL = math.sqrt(K / J2) / 4.0
KP, KD = J2 * WL * WL, 2.0 * J2 * WL
WO = 8.0 * WL
WIDTH_MOVE = 0.5
#: coulomb +30 %, stiction +67 %, viscous -25 % (the suite's friction_mismatch): a plant the controller does not know
FRICTION_MISMATCH = ["plant.friction.coulomb=10.4", "plant.friction.stiction=2.5", "plant.friction.viscous=12"]


def test_gains_are_the_closed_forms_of_the_nominal_model() -> None:
    c = make_controller(load_scenario("paper_simulation", [f"controller.kind={KIND}"]))
    wm = 2 * math.pi * 20.0
    assert c.j1 == pytest.approx(J1, rel=1e-12) and c.j2 == J2
    assert c.kp == pytest.approx(625.0, rel=1e-12)          # J2*(sqrt(K/J2)/4)^2 = K/16
    assert c.kd == pytest.approx(2 * math.sqrt(K * J2) / 4, rel=1e-12)
    assert c.k1 == pytest.approx(J1 * wm * wm, rel=1e-12) and c.k2 == pytest.approx(2 * 0.7 * J1 * wm, rel=1e-12)
    assert c.ki == pytest.approx(0.3 * J1 * wm * wm * WL, rel=1e-12)
    assert c.v_gate == pytest.approx(0.1, rel=1e-12)          # 1/beta, beta = 10 s/rad
    # an impact at v_imp transmits the drive limit: C = v*sqrt(K*J_eff), J_eff = J1*J2/(J1 + J2)
    assert c.v_imp * math.sqrt(K * J1 * J2 / (J1 + J2)) == pytest.approx(LIMIT, rel=1e-12)
    assert c.l1 == pytest.approx(2 * WO, rel=1e-12) and c.l2 == pytest.approx(WO * WO, rel=1e-12)
    # the values the docs' gains table states (3 significant digits)
    assert (round(c.kp), round(c.kd), round(c.k1), round(c.k2, 1), round(c.ki), round(c.v_imp, 2)) == \
        (625, 164, 3521, 39.2, 8048, 3.85)


def ramp_bound(play: float, width: float = WIDTH_MOVE) -> float:
    """e* [rad]: the largest steady error on a ramp above the gate speed, from the mechanism (nominal gains).

    Above the gate speed the anchor weight is 0 and the integral drives the servo error to zero, so the reducer
    sits at theta_ref + p*(C*), p* = C*/K + j0*tanh(C*/w) (nominal K, j0). The load has no friction: at constant
    speed it carries no mesh torque, so it floats in the play, p = theta_r - theta_load = p* - e within +-``play``
    (the plant's half play). In the observer's steady state (load unaccelerated, on the flank: g = 1) the residual
    r = -C*/(J2*l2) biases w_hat by l1*C*/(J2*l2), so C* = -Kp*e - Kd*l1*C*/(J2*l2), i.e.
    C* = -Kp*e/(1 + 4*zeta*w_l/w_o) (Kd = 2*zeta*J2*w_l, l1 = 2*w_o, l2 = w_o^2). The error is largest with the
    load on the flank: |e| + C*/K + j0*tanh(C*/w) = play (inside the play g < 1 makes C* larger for the same e).
    """
    def gap(e: float) -> float:
        c = KP * e / (1.0 + 4.0 * WL / WO)
        return e + c / K + J0 * math.tanh(c / width) - play
    return brentq(gap, 0.0, 0.1, xtol=1e-15)


def ramp(slope: float, extra: list[str]) -> dict[str, np.ndarray]:
    return ab.run("paper_simulation", KIND, overrides=["sim.duration=10", "reference.kind=ramp", f"reference.slope={slope}",
                                                      "reference.start=0.5", *extra]).traces


@pytest.mark.parametrize("slope, plant, play", [
    (0.15, FRICTION_MISMATCH, J0),                       # friction it does not know: the bound does not move
    (0.3, FRICTION_MISMATCH, J0),
    (0.15, ["plant.backlash.half_width=0.013"], 0.013),  # a play 30 % wider than it believes: the load floats further
])
def test_ramp_steady_state_error_is_the_equilibrium_the_mechanism_predicts(slope: float, plant: list[str],
                                                                           play: float) -> None:
    e_star = ramp_bound(play)
    assert 1e-3 < ramp_bound(J0) < 2e-3 and ramp_bound(0.013) > 2 * ramp_bound(J0)   # the numbers are not vacuous
    tr = ramp(slope, plant)
    steady = tr["time"] >= 4.0                             # 3.5 s after the ramp starts at 0.5 s
    e = np.abs(tr["error"][steady])
    assert e.max() <= e_star * (1 + 1e-4)
    # every one of these runs ends with the load on a flank: the error is the predicted equilibrium, not just bounded
    assert e[-1] == pytest.approx(e_star, rel=1e-3)
    # and the plant's mesh carries no torque there (the load has no friction to need any): |dtheta| = the true play
    assert abs(tr["delta_theta"][-1]) == pytest.approx(play, rel=1e-4)


def velocity_sign_changes(w: np.ndarray, threshold: float) -> int:
    """Sign changes of ``w`` with hysteresis: a change counts when w passes the opposite side of +-``threshold``."""
    side, n = 0, 0
    for v in w:
        s = 1 if v > threshold else (-1 if v < -threshold else 0)
        if s and s != side:
            n += side != 0
            side = s
    return n


KICK = ["sim.duration=10", "reference.kind=step", "reference.amplitude=0.5", "reference.time=0.5",
        "plant.faults=[{time: 5, kind: offset, sensor: load, value: 0.003}]"]


def test_no_hunting_after_a_sensor_offset_kick_where_pid_ff_cycles() -> None:
    # the finding: settled after a step, a 3 mrad load-encoder offset at 5 s starts pid_ff's ~2 Hz cycle
    runs = {k: ab.run("paper_simulation", k, overrides=KICK) for k in (KIND, "pid_ff")}
    counts = {}
    for k, r in runs.items():
        after = r.traces["time"] >= 5.0
        counts[k] = [velocity_sign_changes(r.traces[w][after], 1e-3) for w in ("omega_load", "omega_reducer")]
    # positive control: the counter sees pid_ff's cycle (>= 2 Hz, i.e. >= 4 sign changes/s over 5 s, on both sides)
    assert not runs["pid_ff"].acceptable and min(counts["pid_ff"]) >= 15
    assert runs[KIND].acceptable, runs[KIND].violations
    assert runs[KIND].metrics["excess_reversal_rate"] <= 0.2
    assert max(counts[KIND]) <= 1, counts[KIND]
    # the integral cannot act with the reference at rest (the step's omega_ref is 0 throughout): it is exactly 0
    tr = runs[KIND].traces
    assert not np.any(tr["omega_ref"]) and not np.any(tr["integral"])


def test_larger_offset_moves_the_load_without_a_cycle() -> None:
    # 10 mrad (3x the 3 mrad the stuck reducer simply holds): the servo breaks the reducer away and moves the load
    over = [*KICK[:-1], "plant.faults=[{time: 5, kind: offset, sensor: load, value: 0.01}]"]
    r = ab.run("paper_simulation", KIND, overrides=over)
    tr = r.traces
    after = tr["time"] >= 5.0
    assert np.ptp(tr["theta_load"][after]) > 1e-3          # it did move (> 1 mrad)
    assert r.acceptable and max(velocity_sign_changes(tr[w][after], 1e-4) for w in ("omega_load", "omega_reducer")) <= 2


def test_tracks_the_bench_sine_at_least_twice_as_precisely_as_dob() -> None:
    res = {k: ab.run("paper_experiment", k) for k in (KIND, "dob", "pid_ff")}
    assert all(r.acceptable for r in res.values())
    rms = {k: r.metrics["rms_error"] for k, r in res.items()}
    assert rms[KIND] <= 0.5 * rms["dob"], rms
    assert rms[KIND] <= rms["pid_ff"], rms


def test_it_uses_the_nominal_play_and_not_the_plant() -> None:
    sc = load_scenario("paper_simulation", [f"controller.kind={KIND}", "plant.backlash.half_width=0.05"])
    ctx = context_of(sc)
    m = Measurement()
    m.theta_ref, m.omega_ref, m.theta_load, m.theta_motor = 0.1, 0.2, 0.09, 4.4
    u = make_controller(ctx).update(m)
    assert u == make_controller(context_of(load_scenario("paper_simulation", [f"controller.kind={KIND}"]))).update(m)
    nom = dataclasses.replace(sc.nominal, backlash=dataclasses.replace(sc.nominal.backlash, half_width=0.02))
    assert make_controller(dataclasses.replace(ctx, nominal=nom)).update(m) != u


def test_analyze_says_its_linear_model_does_not_cover_it() -> None:
    res = analyze(load_scenario("paper_simulation", [f"controller.kind={KIND}"]))
    check = [c for c in res["nominal"]["checks"] if c["name"] == "linear model covers the controller"]
    assert check and not check[0]["ok"] and "motor encoder" in check[0]["detail"]


def test_a_zero_nominal_stribeck_coefficient_needs_a_gate_speed() -> None:
    from actuator_bench.errors import ScenarioError

    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", [f"controller.kind={KIND}", "nominal.friction.stribeck=0"])
    assert ei.value.key == "nominal.friction.stribeck" and "gate_speed" in str(ei.value) and "\n" not in str(ei.value)
    c = make_controller(load_scenario("paper_simulation", [f"controller.kind={KIND}", "nominal.friction.stribeck=0",
                                                           f"controller.{KIND}.gate_speed=0.2"]))
    assert c.v_gate == 0.2
    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", [f"controller.kind={KIND}", f"controller.{KIND}.leak_tau=1e-4"])
    assert ei.value.key == f"controller.{KIND}.leak_tau" and "control period" in str(ei.value)
