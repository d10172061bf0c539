"""Controller variants: registry, signals, keys each kind reads or refuses, and the paper_smooth targets."""

from __future__ import annotations

import math

import pytest

from actuator_bench.config.context import context_of, make_controller
from actuator_bench.config.scenario import load_scenario
from actuator_bench.config.validation import MOVED_KEYS
from actuator_bench.control.kinds.eq42 import SIGNAL_NAMES, correction_equivalent_gain
from actuator_bench.control.kinds.pid import pid_gains
from actuator_bench.control.registry import CONTROLLER_KINDS, REGISTRY, register
from actuator_bench.control.sensors import Measurement
from actuator_bench.errors import ScenarioError
from actuator_bench.runs.runner import run_scenario

#: the estimates each kind really has (no flat-zero stand-ins)
SIGNALS = {"pd": (), "pd_equiv": (), "pid": (), "coulomb_ff": ("friction_hat",), "pid_ff": ("friction_hat",),
           "paper": SIGNAL_NAMES, "paper_smooth": SIGNAL_NAMES, "paper_smooth_w": SIGNAL_NAMES,
           "lugre": ("friction_hat", "z_hat"), "friedland_park": ("friction_hat", "coulomb_hat"),
           "dob": ("disturbance_hat",), "backlash_inverse": ("gap_reference",),
           "backlash_servo": ("c_star", "p_star", "anchor", "integral", "load_velocity_hat", "c_noise"),
           "identification": ("reducer_reference", "reducer_velocity_reference")}


def test_registry_is_the_scenario_kinds_and_refuses_duplicates() -> None:
    with pytest.raises(ValueError, match="already registered"):
        register(REGISTRY["pd"])
    assert set(REGISTRY) == set(CONTROLLER_KINDS) == set(SIGNALS)


@pytest.mark.parametrize("kind", CONTROLLER_KINDS)
def test_every_variant_reports_its_own_signals_and_a_finite_command(kind: str) -> None:
    ctrl = make_controller(load_scenario("paper_simulation", [f"controller.kind={kind}"]))
    assert tuple(ctrl.signals()) == SIGNALS[kind] == type(ctrl).SIGNAL_NAMES
    m = Measurement()
    m.theta_ref, m.omega_ref = 0.1, 0.5
    u = ctrl.update(m)
    assert math.isfinite(u) and all(math.isfinite(v) for v in ctrl.signals().values())


@pytest.mark.parametrize("old", sorted(MOVED_KEYS))
def test_old_belief_keys_are_refused_naming_the_nominal_key(old: str) -> None:
    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", [f"{old}=5.0"])
    assert ei.value.key == old and MOVED_KEYS[old] in str(ei.value) and "\n" not in str(ei.value)


@pytest.mark.parametrize("kind, key", [
    ("pid", "controller.kp=20"), ("pid", "controller.kd=1"), ("pid", "controller.observer.rho=10"),
    ("pd", "controller.observer.rho=10"), ("pd", "controller.pid.bandwidth_hz=2"), ("pd", "controller.use_friction_hat=false"),
    ("pd", "controller.eq42.sign_source=deadband"), ("paper_smooth", "controller.use_w_hat=false"),
    ("coulomb_ff", "controller.observer.gamma=5"), ("pd_equiv", "controller.observer.k=5"),
])
def test_a_key_the_kind_does_not_read_is_refused_in_either_order(kind: str, key: str) -> None:
    for ov in ([f"controller.kind={kind}", key], [key, f"controller.kind={kind}"]):
        with pytest.raises(ScenarioError) as ei:
            load_scenario("paper_simulation", ov)
        assert ei.value.key == key.split("=")[0] and kind in str(ei.value)


def test_switching_kind_keeps_the_file_gains_for_the_file_kind_and_a_kind_set_in_a_file_must_read_its_keys(tmp_path) -> None:
    # paper_simulation's kp/kd are for its pd; switching to pid does not make them "pid keys"
    sc = load_scenario("paper_simulation", ["controller.kind=pid"])
    assert "kp:" not in sc.to_yaml().split("controller:")[1].split("nominal:")[0]
    p = tmp_path / "pid_with_kp.yaml"
    p.write_text("controller: {kind: pid, kp: 20.0}\n")
    with pytest.raises(ScenarioError, match="controller.kp"):
        load_scenario(p)
    # compare/sweep: a key one of the kinds reads is accepted
    assert load_scenario("paper_simulation", ["controller.observer.rho=10"], kinds=("pd", "paper_smooth"))


def test_pid_tuning_rule_on_the_nominal_total_inertia() -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=pid", "controller.pid.bandwidth_hz=2.0",
                                            "plant.load_inertia=30", "nominal.reducer_inertia=0.05"])
    c = make_controller(sc)
    J = 10.77 + 0.05 + 6 * 1.42e-5 * 50 ** 2          # nominal load + reducer + reflected rotors
    w = 2 * math.pi * 2.0
    assert (c.kp, c.ki, c.kd) == pytest.approx((3 * J * w * w, J * w ** 3, 3 * J * w), rel=1e-12)
    assert pid_gains(J, w) == pytest.approx((c.kp, c.ki, c.kd), rel=1e-15)
    # the triple pole: (J s^2 + Kd s + Kp) s + Ki has all roots at -w
    import numpy as np
    roots = np.roots([J, c.kd, c.kp, c.ki])
    assert np.allclose(roots, -w, rtol=1e-4)


def test_pd_equiv_adds_the_static_gain_of_the_correction_loop() -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=pd_equiv", "controller.observer.rho=500",
                                            "controller.observer.lambda_over_theta_s=4"])
    c = make_controller(sc)
    assert c.kp == 10.0 + 500.0 / 4.0 == 10.0 + correction_equivalent_gain(500.0, 4.0)
    assert c.kd == 5.0 and context_of(sc).kp == 10.0


def test_use_friction_hat_switch_turns_eq42_into_pd() -> None:
    m = Measurement()
    m.theta_ref, m.omega_ref, m.omega_load = 0.1, 0.5, 0.4
    a = make_controller(load_scenario("paper_simulation", ["controller.kind=paper", "controller.use_friction_hat=false",
                                                           "controller.use_w_hat=false"]))
    b = make_controller(load_scenario("paper_simulation", ["controller.kind=pd"]))
    assert a.update(m) == pytest.approx(b.update(m), rel=1e-12)


def test_paper_smooth_cuts_pd_error_on_paper_simulation() -> None:
    # the corrected variant's rms_error <= 0.3 x pd's (measured 0.034 x)
    pd = run_scenario(load_scenario("paper_simulation", ["controller.kind=pd"])).metrics["rms_error"]
    ps = run_scenario(load_scenario("paper_simulation", ["controller.kind=paper_smooth"])).metrics["rms_error"]
    assert ps <= 0.3 * pd


def test_paper_smooth_beats_half_of_pd_on_another_reference_and_play() -> None:
    # <= 0.5 x pd's elsewhere (measured 0.09 x at 1 rad / 0.2 Hz with j0 = 0.03 rad)
    ov = ["reference.amplitude=1.0", "reference.frequency=0.2", "plant.backlash.half_width=0.03", "sim.duration=10"]
    pd = run_scenario(load_scenario("paper_simulation", ["controller.kind=pd", *ov])).metrics["rms_error"]
    ps = run_scenario(load_scenario("paper_simulation", ["controller.kind=paper_smooth", *ov])).metrics["rms_error"]
    assert ps <= 0.5 * pd


def test_pid_respects_the_torque_limit() -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=pid", "reference.kind=step", "reference.amplitude=1.0",
                                            "sim.duration=1.0"])
    r = run_scenario(sc)
    assert r.diverged is None
    assert abs(r.traces["u_command"]).max() <= sc.plant.torque_limit_output * (1 + 1e-12)
