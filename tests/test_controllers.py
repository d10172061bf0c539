"""Controller variants: registry, common signals, observer keys, and the issue-3 targets."""

from __future__ import annotations

import math

import pytest

from actuator_bench.controllers import REGISTRY, SIGNAL_NAMES, make_controller, register
from actuator_bench.runner import run_scenario
from actuator_bench.scenario import load_scenario
from actuator_bench.sensors import Measurement

VARIANTS = ("pd", "paper", "paper_smooth", "paper_smooth_w", "coulomb_ff", "pid")


def test_registry_refuses_duplicates() -> None:
    with pytest.raises(ValueError, match="already registered"):
        register("pd")(lambda sc: None)  # type: ignore[arg-type,return-value]
    assert set(VARIANTS) <= set(REGISTRY)


@pytest.mark.parametrize("kind", VARIANTS)
def test_every_variant_reports_the_same_signals_and_a_finite_command(kind: str) -> None:
    ctrl = make_controller(load_scenario("paper_simulation", [f"controller.kind={kind}"]))
    assert tuple(ctrl.signals()) == SIGNAL_NAMES
    m = Measurement()
    m.theta_ref, m.omega_ref = 0.1, 0.5
    u = ctrl.update(m)
    assert math.isfinite(u) and all(math.isfinite(v) for v in ctrl.signals().values())


def test_observer_keys_default_to_the_plant_and_can_be_mismatched() -> None:
    sc = load_scenario("paper_simulation", ["plant.friction.coulomb=6.0", "controller.observer.viscous=12.0"])
    o = sc.controller.observer
    assert (o.coulomb, o.stiction, o.viscous, o.half_width, o.stiffness) == (6.0, 1.5, 12.0, 0.01, 1.0e4)
    assert o.b == pytest.approx(2.0 * (6.0 / 1.0e4) / math.pi, rel=1e-12)   # b = 2a/pi


def test_use_friction_hat_switch_turns_eq42_into_pd() -> None:
    m = Measurement()
    m.theta_ref, m.omega_ref, m.omega_load = 0.1, 0.5, 0.4
    a = make_controller(load_scenario("paper_simulation", ["controller.kind=paper", "controller.use_friction_hat=false",
                                                           "controller.use_w_hat=false"]))
    b = make_controller(load_scenario("paper_simulation", ["controller.kind=pd"]))
    assert a.update(m) == pytest.approx(b.update(m), rel=1e-12)


def test_paper_smooth_meets_issue3_target_on_paper_simulation() -> None:
    # issue 3: best paper-derived variant rms_error <= 0.3 x pd's (measured 0.034 x)
    pd = run_scenario(load_scenario("paper_simulation", ["controller.kind=pd"])).metrics["rms_error"]
    ps = run_scenario(load_scenario("paper_simulation", ["controller.kind=paper_smooth"])).metrics["rms_error"]
    assert ps <= 0.3 * pd


def test_paper_smooth_beats_half_of_pd_on_another_reference_and_play() -> None:
    # issue 3: <= 0.5 x pd's elsewhere (measured 0.09 x at 1 rad / 0.2 Hz with j0 = 0.03 rad)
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
