"""Probes of the drive train: the gear's mesh efficiency and the motors' torque-speed line, measured *through
the physics* against their equations (the friction, pre-sliding and backlash probes are in
:mod:`actuator_bench.studies.probes`, whose helpers these share).

``gear``: the motor-probe variant's velocity servo holds output speeds of both signs while the motors
apply a constant torque of either sign (driving and back-driven), and again with the motors off; the
difference of the servo torques is what the output received, against the mesh input (gear x the
motors' actuator forces): efficiency = output/input driving, input/output back-driving, compared
with ``plant.gear_efficiency`` and ``plant.gear_backdrive_efficiency``.

``motor`` (dcmotor drives): the motor-probe variant's velocity servo holds each output speed up
to the no-load speed, both signs, with the motors at full supply voltage and again with them off;
the difference of the servo torques is the motors' output torque (the friction cancels), compared
with count*gear*Kt*(V - Ke*gear*omega)/R clipped at count*gear*Kt*I_limit.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> res = probe_motor(load_scenario("paper_simulation", ["plant.motors.drive=current"]), points_per_sign=2)
>>> res.worst_error_rel < 0.01
True
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..config.sections import Scenario
from ..errors import ScenarioError
from ..plant.builder import EXPLICIT_ACTUATOR_INTEGRATORS, MOTOR_PROBE_GROUP, build_model
from ..plant.drives import motor_constants, steady_output_torque
from ..plant.stepper import Plant
from .probes import ProgressFn, open_play, refuse_faults, refuse_offset, report_progress, steady_friction, write_csv_columns


@dataclass
class MotorProbe:
    """Steady output torque of the motors at full supply voltage against output speed: [rad/s], [N*m].

    ``torque_measured``: servo torque with the motors off minus with the motors driven, at the same
    imposed speed (the friction cancels); ``torque_direct``: the motors' generalized force as MuJoCo
    applied it (gear x the sum of their actuator forces); ``torque_model``: the equation of
    :func:`actuator_bench.plant.drives.steady_output_torque` at the measured speed. Errors relative to the
    stall torque (the model at rest).
    """

    omega: np.ndarray
    torque_measured: np.ndarray
    torque_model: np.ndarray
    torque_direct: np.ndarray
    stall_torque: float
    no_load_speed: float
    supply_voltage: float
    #: MuJoCo warnings raised during the probe (0 expected)
    warnings: int = 0
    worst_error_rel: float = field(init=False)
    worst_direct_rel: float = field(init=False)

    def __post_init__(self) -> None:
        self.worst_error_rel = float(np.max(np.abs(self.torque_measured - self.torque_model)) / self.stall_torque)
        self.worst_direct_rel = float(np.max(np.abs(self.torque_direct - self.torque_model)) / self.stall_torque)

    def write_csv(self, path: Path) -> None:
        """``motor.csv`` with header ``omega,torque_measured,torque_model``."""
        write_csv_columns(path, ("omega", "torque_measured", "torque_model"),
                          (self.omega, self.torque_measured, self.torque_model))

    def summary(self) -> str:
        return (f"motor: worst |measured - count*gear*Kt*(V - Ke*gear*w)/R (clipped at the current limit)| = "
                f"{self.worst_error_rel * 100:.3g} % of the stall torque {self.stall_torque:.4g} N*m over "
                f"{self.omega.size} output speeds in +-{self.no_load_speed:.4g} rad/s (no-load) at "
                f"{self.supply_voltage:g} V; MuJoCo's applied motor force vs the model: {self.worst_direct_rel * 100:.3g} %; "
                f"{self.warnings} MuJoCo warnings")


def motor_probe_speeds(no_load_speed: float, points_per_sign: int = 10) -> np.ndarray:
    """Output speeds [rad/s]: +-no_load*(0.001, 1/n, 2/n, ..., 1), negative first (0 itself is
    avoided: at rest the frictionloss constraint and the servo share the holding torque)."""
    pos = np.concatenate([[1e-3], np.arange(1, points_per_sign + 1) / points_per_sign]) * no_load_speed
    return np.concatenate([-pos[::-1], pos])


def thermal_slots(model: mujoco.MjModel, actuators: list[int]) -> np.ndarray:
    """The activation index of each listed dcmotor actuator's winding temperature rise over ambient [K].

    MuJoCo 4's dcmotor stores its activations in the order temperature, then current (with
    inductance); tests/test_drives.py checks the probe that relies on it against the line at a
    hot ambient.
    """
    return np.array([int(model.actuator_actadr[a]) for a in actuators], dtype=int)


def probe_motor(sc: Scenario, points_per_sign: int = 10, settle_time: float = 0.1, window: float = 0.05,
                progress: ProgressFn | None = None) -> MotorProbe:
    """Measure the motors' torque-speed line through the physics (dcmotor drives). Times [s].
    ``progress(done, total)``: the speeds measured.

    For each speed of :func:`motor_probe_speeds` (up to the nominal no-load output speed
    V/(Ke*gear)), from rest at that speed: the velocity servo of the ``motor_probe`` variant holds it
    with every motor at full supply voltage (its largest drive input: V_supply, or the current
    drive's largest set point, which the drive's voltage limit then caps), and again with the motors
    switched off (their actuator group disabled; rotor inertia stays). Means over the last ``window``.
    Under ``sim.integrator`` euler or rk4 the servo's low gain is helped by the expected steady
    torque fed forward (as in :func:`~actuator_bench.studies.probes.probe_friction`). With
    ``plant.motors.thermal`` every winding is held at the reference temperature during the probe
    (:func:`thermal_slots`), so R is ``plant.motors.resistance`` as in the model column.
    """
    mo = sc.plant.motors
    if not mo.is_dcmotor:
        raise ScenarioError("plant.motors.drive", mo.drive, "current or voltage for probe motor (the ideal torque "
                            "drive has no torque-speed line)")
    refuse_faults(sc, "motor")
    refuse_offset(sc, "motor")
    built = build_model(sc, "motor_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    dt = m.opt.timestep
    probe = built.probe_actuator
    motors = list(built.motor_ids)
    full = m.actuator_ctrlrange[motors, 1].copy()
    off_bit = 1 << MOTOR_PROBE_GROUP
    base_disable = m.opt.disableactuator
    gear = sc.plant.gear_ratio
    assert mo.supply_voltage is not None and mo.current_limit is not None
    no_load = mo.no_load_speed / gear
    n_settle, n_win = int(round(settle_time / dt)), int(round(window / dt))
    warnings = 0
    # a thermal model makes R a state: the line is measured with every winding held at the reference
    # temperature, where plant.motors.resistance holds (a datasheet's line; the heating is not probed)
    th = mo.thermal
    pin = np.array([], dtype=int) if th is None else thermal_slots(m, motors)
    pin_value = 0.0 if th is None else th.reference_temperature - th.ambient

    def step() -> None:
        d.act[pin] = pin_value
        plant.step_physics()

    c = built.constants if built.constants is not None else motor_constants(mo)

    def line(w: Any) -> Any:
        assert mo.supply_voltage is not None and mo.current_limit is not None
        return steady_output_torque(w, mo.supply_voltage, c.kt, c.ke, c.resistance, mo.current_limit, gear)

    # as in probe_friction: with the explicit integrators' low servo gain the expected steady torque
    # (friction, minus the motors' line when on) is fed forward, so that both holds settle at w_ref;
    # the measurement is still the servo's total torque
    ff_scale = 1.0 / m.actuator_gainprm[probe, 0] if sc.sim.integrator in EXPLICIT_ACTUATOR_INTEGRATORS else 0.0

    def hold(w_ref: float, on: bool) -> tuple[float, float, float]:
        nonlocal warnings
        warnings += plant.warnings()     # mj_resetData clears the counters: count them per hold
        mujoco.mj_resetData(m, d)
        m.opt.disableactuator = base_disable if on else base_disable | off_bit
        d.qvel[plant.ir] = w_ref
        if plant.isl >= 0:
            d.qvel[plant.isl] = 0.0
        expected = float(steady_friction(sc.plant.friction, w_ref)) - (float(line(w_ref)) if on else 0.0)
        d.ctrl[probe] = w_ref + ff_scale * expected
        d.ctrl[motors] = full if on else 0.0
        for _ in range(n_settle):
            step()
        tq = om = direct = 0.0
        for _ in range(n_win):
            step()
            tq += d.actuator_force[probe]
            om += d.qvel[plant.ir]
            direct += gear * float(np.sum(d.actuator_force[motors]))
        return tq / n_win, om / n_win, direct / n_win

    omegas, measured, directs = [], [], []
    try:
        speeds = motor_probe_speeds(no_load, points_per_sign)
        for i_w, w_ref in enumerate(speeds):
            report_progress(progress, i_w, speeds.size)
            s_on, om_on, direct = hold(float(w_ref), True)
            s_off, _, _ = hold(float(w_ref), False)
            omegas.append(om_on)
            measured.append(s_off - s_on)
            directs.append(direct)
    finally:
        m.opt.disableactuator = base_disable
    report_progress(progress, speeds.size, speeds.size)
    warnings += plant.warnings()
    omega = np.array(omegas)
    model = line(omega)
    stall = float(abs(line(np.array(0.0))))
    return MotorProbe(omega, np.array(measured), model, np.array(directs), stall, no_load, mo.supply_voltage, warnings)


@dataclass
class GearProbe:
    """The gear's mesh efficiency measured through the physics, in both directions of the power flow.

    One row per (output speed, motor torque) hold: ``direction`` ``drive`` (tau_in*w > 0: the motors
    push) or ``backdrive`` (the load pushes the motors); ``torque_input`` [N*m, output side]: the mesh
    input, gear x the motors' actuator forces as MuJoCo applied them; ``torque_output`` [N*m]: what the
    output shaft received, the velocity servo's torque with the motors off minus with them on at the
    same speed (the friction, the same at the same speed, cancels); ``efficiency`` [-]: output/input
    driving, input/output back-driving; ``expected``: the set ``plant.gear_efficiency`` or
    ``plant.backdrive_efficiency``.
    """

    omega: np.ndarray
    direction: np.ndarray
    torque_input: np.ndarray
    torque_output: np.ndarray
    efficiency: np.ndarray
    expected: np.ndarray
    #: MuJoCo warnings raised during the probe (0 expected)
    warnings: int = 0
    worst_error_rel: float = field(init=False)

    def __post_init__(self) -> None:
        self.worst_error_rel = float(np.max(np.abs(self.efficiency / self.expected - 1.0)))

    def measured(self, direction: str) -> float:
        """The mean measured efficiency of one direction (``drive`` or ``backdrive``) [-]."""
        return float(np.mean(self.efficiency[self.direction == direction]))

    @property
    def torque_model(self) -> np.ndarray:
        """The output torque the efficiency law gives for the measured input [N*m]: eta*tau_in driving,
        tau_in/eta_b back-driving."""
        return np.where(self.direction == "drive", self.expected * self.torque_input, self.torque_input / self.expected)

    def write_csv(self, path: Path) -> None:
        """``gear.csv`` with header ``direction,omega,torque_input,torque_output,efficiency,expected,torque_model``."""
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(("direction", "omega", "torque_input", "torque_output", "efficiency", "expected", "torque_model"))
            for row in zip(self.direction, self.omega, self.torque_input, self.torque_output, self.efficiency,
                           self.expected, self.torque_model):
                w.writerow((row[0], *(f"{float(x):.12g}" for x in row[1:])))

    def summary_dict(self) -> dict[str, Any]:
        return {"efficiency_drive_measured": self.measured("drive"),
                "efficiency_drive_set": float(self.expected[self.direction == "drive"][0]),
                "efficiency_backdrive_measured": self.measured("backdrive"),
                "efficiency_backdrive_set": float(self.expected[self.direction == "backdrive"][0]),
                "worst_error_rel": self.worst_error_rel, "holds": int(self.omega.size), "mujoco_warnings": self.warnings}

    def summary(self) -> str:
        s = self.summary_dict()
        return (f"gear: efficiency driving {s['efficiency_drive_measured']:.6g} (set {s['efficiency_drive_set']:g}), "
                f"back-driving {s['efficiency_backdrive_measured']:.6g} (set {s['efficiency_backdrive_set']:g}); "
                f"worst relative error {self.worst_error_rel * 100:.3g} % over {self.omega.size} holds; "
                f"{self.warnings} MuJoCo warnings")


#: fractions of the motors' peak torque the gear probe applies (each of both signs)
GEAR_PROBE_TORQUES = (0.2, 0.5, 0.9)


def gear_full_loss_speed(sc: Scenario, torque_output: float) -> float:
    """The output speed [rad/s] above which the mesh loss of an input torque ``torque_output`` [N*m] acts
    in full: the native law caps the loss at (J/timestep)*|w| (csrc/passive.c), which a loss
    lam*|tau_in| (lam = max(1 - eta, 1/eta_b - 1)) reaches below |w| = lam*|tau_in|*timestep/J."""
    p = sc.plant
    lam = max(1.0 - p.gear_efficiency, 1.0 / p.backdrive_efficiency - 1.0)
    return lam * abs(torque_output) * sc.sim.timestep / p.reducer_side_inertia


def gear_probe_points(sc: Scenario) -> list[tuple[float, float]]:
    """(output speed [rad/s], fraction of the motors' peak torque [-]) of each hold: 2 speeds w1, 4*w1
    with w1 = max(0.25 rad/s, 3x :func:`gear_full_loss_speed` at the largest torque, 10x
    ``plant.gear_loss_speed``) x both signs x torques +-:data:`GEAR_PROBE_TORQUES`: each speed driven and back-driven."""
    top = max(GEAR_PROBE_TORQUES) * sc.plant.torque_limit_output
    w1 = max(0.25, 3.0 * gear_full_loss_speed(sc, top), 10.0 * sc.plant.gear_loss_speed)
    return [(sw * w, st * f) for w in (w1, 4.0 * w1) for sw in (1.0, -1.0) for f in GEAR_PROBE_TORQUES for st in (1.0, -1.0)]


def probe_gear(sc: Scenario, settle_time: float = 0.2, window: float = 0.05,
               progress: ProgressFn | None = None) -> GearProbe:
    """Measure the gear's efficiency driving and back-driven through the physics. Times [s].

    The ``motor_probe`` variant's velocity servo holds each output speed of :func:`gear_probe_points`
    while the motors apply a constant torque (torque drive: the fraction of the peak; current drive:
    that fraction of the largest set point; voltage drive: R*I + Ke*N*w with I that fraction of the
    current limit, nominal constants), then again with the motors off; the play is opened
    (:func:`open_play`) so the load, at rest, transmits nothing. The friction is the same in both
    holds and cancels in the difference; the rotor inertia does not enter (constant speed). Any
    ``plant.gear_efficiency`` (1: the ideal gear measures 1).
    """
    refuse_faults(sc, "gear")
    built = build_model(sc, "motor_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    open_play(m, sc)
    dt = m.opt.timestep
    probe = built.probe_actuator
    motors = list(built.motor_ids)
    off_bit = 1 << MOTOR_PROBE_GROUP
    base_disable = m.opt.disableactuator
    gear = sc.plant.gear_ratio
    mo = sc.plant.motors
    n_settle, n_win = int(round(settle_time / dt)), int(round(window / dt))
    ff_scale = 1.0 / m.actuator_gainprm[probe, 0] if sc.sim.integrator in EXPLICIT_ACTUATOR_INTEGRATORS else 0.0
    warnings = 0

    def command(w: float, frac: float) -> float:
        top = float(m.actuator_ctrlrange[motors[0], 1])
        if mo.drive != "voltage":
            return frac * top
        assert mo.current_limit is not None and mo.resistance is not None and mo.torque_constant is not None
        ke = mo.back_emf_constant if mo.back_emf_constant is not None else mo.torque_constant
        return float(np.clip(mo.resistance * frac * mo.current_limit + ke * gear * w, -top, top))

    def hold(w_ref: float, ctrl: float, on: bool) -> tuple[float, float, float]:
        nonlocal warnings
        warnings += plant.warnings()
        mujoco.mj_resetData(m, d)
        m.opt.disableactuator = base_disable if on else base_disable | off_bit
        d.qvel[plant.ir] = w_ref
        d.qvel[plant.isl] = 0.0
        expected = float(steady_friction(sc.plant.friction, w_ref))
        d.ctrl[probe] = w_ref + ff_scale * expected
        d.ctrl[motors] = ctrl if on else 0.0
        for _ in range(n_settle):
            plant.step_physics()
        tq = om = tin = 0.0
        for _ in range(n_win):
            plant.step_physics()
            tq += d.actuator_force[probe]
            om += d.qvel[plant.ir]
            tin += gear * float(np.sum(d.actuator_force[motors]))
        return tq / n_win, om / n_win, tin / n_win

    rows: list[tuple[float, str, float, float, float, float]] = []
    points = gear_probe_points(sc)
    try:
        for i, (w_ref, frac) in enumerate(points):
            report_progress(progress, i, len(points))
            ctrl = command(w_ref, frac)
            s_on, om, t_in = hold(w_ref, ctrl, True)
            s_off, _, _ = hold(w_ref, ctrl, False)
            t_out = s_off - s_on
            if t_in * om > 0:
                rows.append((om, "drive", t_in, t_out, t_out / t_in, sc.plant.gear_efficiency))
            else:
                rows.append((om, "backdrive", t_in, t_out, t_in / t_out, sc.plant.backdrive_efficiency))
    finally:
        m.opt.disableactuator = base_disable
    report_progress(progress, len(points), len(points))
    warnings += plant.warnings()
    cols = list(zip(*rows))
    return GearProbe(np.array(cols[0]), np.array(cols[1]), np.array(cols[2]), np.array(cols[3]), np.array(cols[4]),
                     np.array(cols[5]), warnings)
