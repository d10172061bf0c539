"""The controller knows only the nominal model and its measurements - tests that can fail.

Each test poisons something the controller must not see (plant values, true state below one
encoder count, measurement-record fields it should not read, controller keys its kind does not
declare) and checks that nothing it computes changes; and the positive control that the same
perturbation of something it *may* see does change it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from actuator_bench.config.context import context_of, make_controller
from actuator_bench.config.keys import field_meta
from actuator_bench.config.scenario import Scenario, load_scenario
from actuator_bench.control.base import ControllerContext
from actuator_bench.control.kinds.eq42 import EQ42_VARIANTS
from actuator_bench.control.registry import CONTROLLER_KINDS, REGISTRY, ControllerConfig, controller_keys_used
from actuator_bench.control.sensors import Measurement, SensorBank
from actuator_bench.errors import ScenarioError
from actuator_bench.runs.runner import run_scenario

NAN = float("nan")
#: what a controller may read of a measurement record (docs/controllers.md, "What a controller may know")
MEASUREMENT_FIELDS = {"time", "theta_ref", "omega_ref", "alpha_ref", "theta_load", "theta_motor", "omega_load",
                      "omega_motor"}


def poisoned_plant(sc: Scenario) -> Scenario:
    """``sc`` with every friction, backlash and inertia value of the plant replaced by NaN (after the nominal is fixed)."""
    p = sc.plant
    fr = dataclasses.replace(p.friction, coulomb=NAN, stiction=NAN, viscous=NAN, stribeck=NAN)
    bl = dataclasses.replace(p.backlash, half_width=NAN, stiffness=NAN, damping=NAN)
    mo = dataclasses.replace(p.motors, rotor_inertia=NAN)
    return dataclasses.replace(sc, plant=dataclasses.replace(p, friction=fr, backlash=bl, motors=mo, load_inertia=NAN,
                                                             reducer_inertia=NAN))


def replay(sc: Scenario, ctx: ControllerContext, theta_load: np.ndarray, theta_motor: np.ndarray,
           meas_cls: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Commands and signals of a controller built from ``ctx``, fed the measurements the sensors make of the
    true angles of a run (the sensors are deterministic for a seed, so this is the run's measurement sequence)."""
    from actuator_bench.control.reference import reference_arrays

    n = theta_load.size
    T = sc.sim.control_period
    times = np.arange(n) * T
    th_ref, om_ref, al_ref = reference_arrays(sc.reference, times)
    bank = SensorBank(sc.sensors, T, sc.sim.seed)
    bank.draw(n)
    ctrl = make_controller(ctx)
    u = np.empty(n)
    sig = np.empty((n, len(ctrl.SIGNAL_NAMES)))
    for k in range(n):
        m = bank.sample(k, float(times[k]), float(theta_load[k]), float(theta_motor[k]))
        m.theta_ref, m.omega_ref, m.alpha_ref = float(th_ref[k]), float(om_ref[k]), float(al_ref[k])
        u[k] = ctrl.update(m if meas_cls is None else meas_cls(m))
        sig[k] = ctrl.signal_values()
    return u, sig


@pytest.mark.parametrize("kind", sorted(REGISTRY))   # every registered kind: a new one is covered when registered
def test_plant_values_poisoned_after_the_nominal_is_fixed_give_bit_identical_commands(kind: str) -> None:
    sc = load_scenario("paper_experiment", ["sim.duration=0.6", "metrics.settle=0", f"controller.kind={kind}"])
    res = run_scenario(sc)
    tr = res.traces
    clean_ctx, bad_ctx = context_of(sc), context_of(poisoned_plant(sc))
    u_clean, s_clean = replay(sc, clean_ctx, tr["theta_load"], tr["theta_motor"])
    # the replay is the run: same measurements, same commands, bit for bit
    assert np.array_equal(u_clean.view(np.int64), tr["u_command"].view(np.int64))
    u_bad, s_bad = replay(sc, bad_ctx, tr["theta_load"], tr["theta_motor"])
    assert np.array_equal(u_bad.view(np.int64), u_clean.view(np.int64))
    assert np.array_equal(s_bad.view(np.int64), s_clean.view(np.int64))
    assert np.isfinite(u_bad).all()


def test_the_same_poison_in_the_nominal_does_reach_the_controller() -> None:
    # positive control: the nominal IS what the controller uses, so poisoning it must show
    sc = load_scenario("paper_experiment", ["sim.duration=0.2", "metrics.settle=0", "controller.kind=paper_smooth"])
    tr = run_scenario(sc).traces
    nom = dataclasses.replace(sc.nominal, friction=dataclasses.replace(sc.nominal.friction, coulomb=6.0))
    u_clean, _ = replay(sc, context_of(sc), tr["theta_load"], tr["theta_motor"])
    u_other, _ = replay(sc, dataclasses.replace(context_of(sc), nominal=nom), tr["theta_load"], tr["theta_motor"])
    assert not np.array_equal(u_clean, u_other)


def test_a_plant_override_never_changes_the_nominal_and_a_nominal_override_does() -> None:
    base = load_scenario("paper_simulation")
    sc = load_scenario("paper_simulation",
                       ["plant.load_inertia=20", "plant.friction.coulomb=5", "plant.backlash.half_width=0.02"])
    assert sc.plant.load_inertia == 20.0 and sc.nominal == base.nominal
    assert context_of(sc).nominal.load_inertia == 10.77 and context_of(sc).nominal.friction.coulomb == 8.0
    sc2 = load_scenario("paper_simulation", ["nominal.friction.coulomb=5"])
    assert sc2.nominal.friction.coulomb == 5.0 and sc2.plant.friction.coulomb == 8.0


def test_the_nominal_defaults_to_the_plant_of_the_file_as_written(tmp_path) -> None:
    p = tmp_path / "mine.yaml"
    p.write_text("name: mine\nplant: {load_inertia: 7.5, friction: {coulomb: 4.0}}\n")
    sc = load_scenario(p, ["plant.load_inertia=9.0"])
    assert sc.nominal.load_inertia == 7.5 and sc.nominal.friction.coulomb == 4.0
    assert sc.nominal.friction.stiction == sc.plant.friction.stiction == 1.5   # unwritten: the plant default
    assert sc.plant.load_inertia == 9.0


def test_written_scenario_with_the_same_set_means_the_same(tmp_path) -> None:
    ov = ["plant.load_inertia=20", "sim.duration=0.4", "controller.kind=paper_smooth"]
    sc = load_scenario("paper_simulation", ov)
    p = tmp_path / "scenario.yaml"
    p.write_text(sc.to_yaml())
    again = load_scenario(p, ov)
    assert again == sc
    a, b = run_scenario(sc).metrics, run_scenario(again).metrics
    # NaN (a metric not judged on this 0.4 s window, null in metrics.json) counts as the same as NaN
    def same(v):
        return "nan" if isinstance(v, float) and v != v else v
    assert {k: same(v) for k, v in a.items() if "wall" not in k and "realtime" not in k} == \
        {k: same(v) for k, v in b.items() if "wall" not in k and "realtime" not in k}


def test_the_context_carries_no_plant_model_value() -> None:
    sc = load_scenario("paper_simulation")
    assert context_of(poisoned_plant(sc)) == context_of(sc)
    names = {f.name for f in dataclasses.fields(ControllerContext)}
    assert names == {"controller", "nominal", "control_period", "gear_ratio", "motor_count", "torque_limit"}


class Spy:
    """A measurement record that notes which fields are read."""

    def __init__(self, m: Measurement) -> None:
        object.__setattr__(self, "_m", m)
        object.__setattr__(self, "read", set())

    def __getattr__(self, name: str) -> Any:
        self.read.add(name)
        return getattr(self._m, name)


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_controllers_read_only_measurement_fields(kind: str) -> None:
    sc = load_scenario("paper_simulation", ["sim.duration=0.3", f"controller.kind={kind}"])
    tr = run_scenario(sc).traces
    spies: list[Spy] = []

    def make(m: Measurement) -> Spy:
        spies.append(Spy(m))
        return spies[-1]

    replay(sc, context_of(sc), tr["theta_load"], tr["theta_motor"], meas_cls=make)
    read = set().union(*(s.read for s in spies))
    assert read and read <= MEASUREMENT_FIELDS, read - MEASUREMENT_FIELDS


def test_a_true_state_shift_below_one_count_gives_identical_commands() -> None:
    sc = load_scenario("paper_experiment", ["controller.kind=paper_smooth"])
    T = sc.sim.control_period
    q_load = 2 * math.pi / sc.sensors.load_encoder.counts_per_rev
    q_motor = 2 * math.pi / sc.sensors.motor_encoder.counts_per_rev
    sc = dataclasses.replace(sc, sensors=dataclasses.replace(
        sc.sensors, load_encoder=dataclasses.replace(sc.sensors.load_encoder, noise_std=0.0)))
    n = 400
    k = np.arange(n)
    # true angles at count centres, a slow motion; the shift is 0.3 count on both encoders
    counts = np.round(200 * np.sin(2 * np.pi * 2.0 * k * T))
    th_load = counts * q_load
    th_motor = np.round(50 * th_load / q_motor) * q_motor

    def commands(shift: float) -> np.ndarray:
        return replay(sc, context_of(sc), th_load + shift * q_load, th_motor + shift * q_motor)[0]

    base = commands(0.0)
    assert np.array_equal(commands(0.3), base) and np.array_equal(commands(-0.3), base)
    assert not np.array_equal(commands(1.0), base)   # one whole count is seen


# ---- controller keys: a kind reads exactly the keys it declares


#: keys a kind reads only when another key is set: (kind, key) -> the setting that makes it read
CONDITIONAL = {("paper", "controller.observer.velocity_deadband"): ("controller.eq42.sign_source", "deadband")}


def _perturbed(section: ControllerConfig, key: str, kind: str) -> ControllerConfig:
    """The controller section with ``key`` (dotted, under controller.) changed to another valid value."""
    parts = key.split(".")[1:]
    objs = [section]
    for p in parts[:-1]:
        objs.append(getattr(objs[-1], p))
    old = getattr(objs[-1], parts[-1])
    if parts[0] == "eq42":     # a structural choice: the other value than the kind's own
        own = EQ42_VARIANTS.get(kind, EQ42_VARIANTS["paper"])[parts[-1]]
        new: Any = {"measured": "reference", "deadband": "reference", "reference": "measured", "error": "gap",
                    "gap": "error", True: False, False: True}[own]
    elif isinstance(old, bool):
        new = not old
    elif isinstance(old, str):
        new = next(c for c in field_meta(key)["choices"] if c != old)   # another allowed choice
    elif isinstance(old, int):
        new = old + 1
    elif old is None:
        new = 3e-4
    else:
        new = old * 1.7 + 0.3
    obj = dataclasses.replace(objs[-1], **{parts[-1]: new})
    for parent, name in zip(reversed(objs[:-1]), reversed(parts[:-1])):
        obj = dataclasses.replace(parent, **{name: obj})
    return obj


def _all_controller_keys() -> list[str]:
    keys: set[str] = set()
    for kind in CONTROLLER_KINDS:
        keys |= set(controller_keys_used(kind))
    return sorted(keys - {"controller.kind"})


#: a kind's own settings for the test below: an experiment's keys shortened so that each of its phases runs within
#: the window (and the window), or a setting under which a key is read in this scenario
SHORT = {"identification": (["controller.identification.levels=2", "controller.identification.plateau_time=0.2",
                             "controller.identification.ramp_time=0.1", "controller.identification.gap_time=0.3",
                             "controller.identification.gap_frequency=10"], 2.9),
         # the flank switch's width at rest is felt at the reversals only where C* (~130 N*m there) does not saturate
         # the tanh; the bench encoders' noise of C* (~0.01 N*m) widens the switch only under a tighter chatter budget
         "backlash_servo": (["controller.backlash_servo.width_rest=50", "controller.backlash_servo.chatter_budget=0.001"],
                            1.2),
         # (and the EMPS loop's gains in volts, sized to the paper's actuator so that its 5 V limit binds part of the time)
         "emps": (["controller.emps.kp=10", "controller.emps.kv=20", "controller.emps.drive_gain=10",
                   "controller.emps.limit=5"], 1.2)}


#: the kinds whose key-reading test is slow (0.5 to 3 s each: a replay per controller key); the fast path keeps
#: pd, paper (its conditional key included), pid, dob and backlash_servo, the full run every registered kind
SLOW_KEY_KINDS = {"identification", "friedland_park", "lugre", "pid_ff", "paper_smooth", "paper_smooth_w", "coulomb_ff",
                  "pd_equiv", "backlash_inverse", "emps"}


@pytest.mark.parametrize("kind", [pytest.param(k, marks=pytest.mark.slow) if k in SLOW_KEY_KINDS else k
                                  for k in CONTROLLER_KINDS])
def test_each_kind_reads_the_keys_it_declares_and_no_other(kind: str) -> None:
    # quantised noisy encoders, a fast reference (reversals at 0.5 and 1.0 s) and the weak output gains of the
    # simulation scenario: the load lags, so the velocity deadband and every observer gain matter
    own, duration = SHORT.get(kind, ([], 1.2))
    sc = load_scenario("paper_experiment", [f"sim.duration={duration}", "metrics.settle=0", f"controller.kind={kind}",
                                            "reference.frequency=1.0", "reference.amplitude=0.3", *own]
                       + ([] if kind.startswith("pid") or kind in SHORT or "kp" not in REGISTRY[kind].reads else
                          ["controller.kp=200", "controller.kd=20", "controller.gains_referred_to=output"]))
    tr = run_scenario(sc).traces
    ctx = context_of(sc)
    u0, s0 = replay(sc, ctx, tr["theta_load"], tr["theta_motor"])
    used = set(controller_keys_used(kind))
    for key in _all_controller_keys():
        base_ctx = ctx
        if (kind, key) in CONDITIONAL:   # read under a condition: check it under that condition
            cond_key, cond_value = CONDITIONAL[(kind, key)]
            sub = dataclasses.replace(ctx.controller.eq42, **{cond_key.split(".")[-1]: cond_value})
            base_ctx = dataclasses.replace(ctx, controller=dataclasses.replace(ctx.controller, eq42=sub))
            u0, s0 = replay(sc, base_ctx, tr["theta_load"], tr["theta_motor"])
        ctx2 = dataclasses.replace(base_ctx, controller=_perturbed(base_ctx.controller, key, kind))
        u, s = replay(sc, ctx2, tr["theta_load"], tr["theta_motor"])
        same = np.array_equal(u.view(np.int64), u0.view(np.int64)) and np.array_equal(s.view(np.int64), s0.view(np.int64))
        if (kind, key) in CONDITIONAL:
            u0, s0 = replay(sc, ctx, tr["theta_load"], tr["theta_motor"])
        if key in used:
            assert not same, f"{kind} declares {key} but does not read it"
        else:
            assert same, f"{kind} reads {key} without declaring it"


@pytest.mark.parametrize("kind", ["paper", "paper_smooth"])
def test_a_key_the_settings_leave_unread_is_refused_and_not_written(kind: str) -> None:
    # the commands decide: with each friction-sign source, does the velocity deadband change them?
    key = "controller.observer.velocity_deadband"
    base = ["sim.duration=1.2", "metrics.settle=0", f"controller.kind={kind}", "reference.frequency=1.0",
            "reference.amplitude=0.3", "controller.kp=200", "controller.kd=20", "controller.gains_referred_to=output"]
    sc = load_scenario("paper_experiment", base)
    tr = run_scenario(sc).traces
    for source in ("measured", "deadband", "reference"):
        ctx = context_of(sc)
        c = dataclasses.replace(ctx.controller, eq42=dataclasses.replace(ctx.controller.eq42, sign_source=source))
        u0, _ = replay(sc, dataclasses.replace(ctx, controller=c), tr["theta_load"], tr["theta_motor"])
        c2 = dataclasses.replace(c, observer=dataclasses.replace(c.observer, velocity_deadband=0.2))
        u1, _ = replay(sc, dataclasses.replace(ctx, controller=c2), tr["theta_load"], tr["theta_motor"])
        read = not np.array_equal(u0.view(np.int64), u1.view(np.int64))
        assert read == (source == "deadband")
        over = [*base, f"controller.eq42.sign_source={source}", f"{key}=0.2"]
        if read:
            sc2 = load_scenario("paper_experiment", over)
            assert sc2.controller.observer.velocity_deadband == 0.2 and "velocity_deadband: 0.2" in sc2.to_yaml()
        else:
            with pytest.raises(ScenarioError, match=r"velocity_deadband.*sign_source deadband"):
                load_scenario("paper_experiment", over)
            # nor is it written: the resolved file loads again (with the key in it, it would be refused)
            text = load_scenario("paper_experiment", over[:-1]).to_yaml()
            assert "velocity_deadband:" not in text
    # the literal paper's own measured sign: refused without naming eq42, and its scenario.yaml omits the key
    with pytest.raises(ScenarioError, match="measured, paper's own"):
        load_scenario("paper_simulation", ["controller.kind=paper", f"{key}=0.05"])
    assert "velocity_deadband:" not in load_scenario("paper_simulation", ["controller.kind=paper"]).to_yaml()
    # compare/sweep: refused only if no kind run reads it
    load_scenario("paper_simulation", [f"{key}=0.05"], kinds=("paper", "paper_smooth"))
    with pytest.raises(ScenarioError):
        load_scenario("paper_simulation", [f"{key}=0.05", "controller.eq42.sign_source=measured"],
                      kinds=("paper", "paper_smooth", "pd"))


class _Nameplate:
    """A plant that has only the drive's nameplate: any other attribute read raises."""

    def __init__(self, p: Any) -> None:
        self.gear_ratio = p.gear_ratio
        self.torque_limit_output = p.torque_limit_output
        self.motors = type("Motors", (), {"count": p.motors.count})()


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_the_context_reads_only_the_drives_nameplate_of_the_plant(kind: str) -> None:
    """context_of is the one place a controller's knowledge is taken from a scenario: of the plant it
    may read the gear ratio, the motor count and the output torque limit, nothing else (a plant that
    has nothing else gives the same context and the same command)."""
    sc = load_scenario("paper_experiment", [f"controller.kind={kind}"])
    bare = dataclasses.replace(sc, plant=_Nameplate(sc.plant))
    ctx = context_of(sc)
    assert context_of(bare) == ctx
    m = Measurement()
    m.theta_ref, m.omega_ref, m.theta_load, m.theta_motor = 0.1, 0.2, 0.09, 4.4
    assert make_controller(context_of(bare)).update(m) == make_controller(ctx).update(m)
