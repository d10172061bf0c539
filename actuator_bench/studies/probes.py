"""Probes: measure friction and backlash *through the physics*, against the paper's reference models.

``friction``: the friction-probe variant of the model (a velocity servo on the reducer joint) holds
each velocity of a log-spaced sweep (both signs) until steady; the servo's mean torque over the last
window is the friction the physics produces (the load rides inside the play, so it transmits
nothing). Then a slow motor-torque ramp from rest finds the breakaway torque, and two 2 s holds at
90 % and 110 % of the nominal breakaway measure creep and sliding, with the play opened to
+-max(j0, 1 rad) so that the reducer never meets the load at rest (soft LuGre bristles deflect
further than a small play before breakaway). This is the paper's Fig. 1-right.
Under ``sim.integrator`` euler or rk4 (actuator velocity gains explicit) the servo gain is lowered to
stay stable and the model's steady friction at the target velocity is fed forward; the measured torque is still the
servo's total torque at steady state, compared with eq (2) at the measured velocity. Under
``discrete`` the backlash probe reads the settled limit force with its servos' dampers detached
(that integrator puts damping into the constraint metric; the run model has no such dampers).

The model column is eq (2) on a Tustin plant and the LuGre steady state g(w)*sign(w) + alpha2*w on
a LuGre plant (``laws.lugre_steady_state``); a LuGre bristle starts at z = 0 and needs a
displacement of several g/sigma0 to settle, so each velocity is held for at least 12 bristle time
constants g(0)/(sigma0*|w|) (1.1 s at 1e-3 rad/s with the defaults). On a LuGre plant the
breakaway threshold is 1 % of the Stribeck velocity when that is >= 100 times the bristle's creep
rate Tdot/sigma0 at the start of the ramp (a fixed 1e-5 rad/s would fire at once; else their
geometric mean: :func:`lugre_breakaway_velocity`), and the 90 % hold measures the
presliding displacement, -(g(0)/sigma0)*ln(1 - 0.9) quasi-statically, instead of zero.

``presliding``: the run model from rest, the motors apply a slow torque ramp below breakaway and
back, 0 -> +a*F_s -> -a*F_s -> 0 (a = 0.8, F_s = alpha0 + alpha1, legs of T, 2T, T); the
reducer's displacement against the applied torque is the pre-sliding characteristic (T = 2 s, or
400 bristle time constants if longer: :func:`presliding_leg_time`). The load
stays at rest inside the play, which the probe opens to +-max(j0, 1 rad) (soft bristles could
otherwise take the gear across a small play and load it). LuGre
predicts an initial slope d(displacement)/d(torque) = 1/sigma0 and a hysteresis loop: at zero
torque the descending branch sits above the rising one by -(F_s/sigma0)*ln(1 - a^2) (quasi-static,
g = F_s at the tiny velocities of presliding). A Tustin plant's frictionloss constraint holds the
shaft: no displacement at all below breakaway.

``backlash``: the backlash-probe variant (output gear held by a stiff servo, a spring servo on the
slack joint) sweeps delta_theta quasi-statically over +-3 j0; the limit constraint force is the
transmitted torque C. This is the paper's Fig. 3-left.

The model columns are eq (2) and section II.C evaluated at the *measured* velocity / delta_theta. The
probes of the drive train (the gear's efficiency, the motors' torque-speed line) are in
:mod:`actuator_bench.studies.drive_probes`.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> res = probe_backlash(load_scenario("paper_simulation"), points=9)
>>> res.worst_error_rel < 0.02
True
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..config.sections import FrictionConfig, LugreFrictionConfig, Scenario
from ..control.laws import dead_zone_torque, lugre_g, lugre_steady_state, tustin_friction
from ..errors import ScenarioError
from ..plant.builder import EXPLICIT_ACTUATOR_INTEGRATORS, build_model
from ..plant.stepper import Plant

#: velocity threshold that marks breakaway during the torque ramp [rad/s] (Tustin plant)
BREAKAWAY_VELOCITY = 1e-5
#: on a LuGre plant: the threshold as a fraction of the Stribeck velocity (g has dropped by 1e-4 alpha1),
#: and at least this many times the bristle's creep rate at rest, ramp rate/sigma0 (see lugre_ramp_breakaway)
BREAKAWAY_VELOCITY_LUGRE = 0.01
BREAKAWAY_CREEP_FACTOR = 100.0
#: a LuGre velocity is held at least this many bristle time constants g(0)/(sigma0 |w|) before measuring
LUGRE_SETTLE_TIME_CONSTANTS = 12.0


@dataclass
class FrictionProbe:
    """Friction sweep and breakaway: arrays [rad/s], [N*m]; errors relative to the breakaway."""

    omega: np.ndarray
    torque_measured: np.ndarray
    torque_model: np.ndarray
    breakaway_measured: float
    breakaway_model: float
    creep_displacement_90: float
    creep_velocity_90: float
    slide_displacement_110: float
    #: friction model of the plant (``tustin``: the model column is eq 2; ``lugre``: its steady state)
    model: str = "tustin"
    #: velocity threshold [rad/s] that marked breakaway during the ramp, and the ramp rate [N*m/s]
    breakaway_velocity: float = BREAKAWAY_VELOCITY
    ramp_rate: float = float("nan")
    #: the torque at which the ramp should reach ``breakaway_velocity`` [N*m]: alpha0 + alpha1 for
    #: Tustin (the constraint sticks until then); for LuGre the quasi-static prediction
    #: g(v)*(1 - rate/(sigma0*v)) + sigma1*rate/sigma0 + alpha2*v (:func:`lugre_ramp_breakaway`)
    breakaway_expected: float = float("nan")
    worst_error_rel: float = field(init=False)

    def __post_init__(self) -> None:
        self.worst_error_rel = float(np.max(np.abs(self.torque_measured - self.torque_model)) / self.breakaway_model)

    def write_csv(self, path: Path) -> None:
        """``friction.csv`` with header ``omega,torque_measured,torque_model``."""
        write_csv_columns(path, ("omega", "torque_measured", "torque_model"),
                          (self.omega, self.torque_measured, self.torque_model))

    def summary(self) -> str:
        ref = "eq (2)" if self.model == "tustin" else "LuGre steady state"
        w = np.abs(self.omega)
        lugre = "" if self.model == "tustin" else (
            f" (LuGre at {self.ramp_rate:.3g} N*m/s and {self.breakaway_velocity:.3g} rad/s: "
            f"{self.breakaway_expected:.4f} expected)")
        return (f"friction ({self.model}): worst |measured - {ref}| = {self.worst_error_rel * 100:.3g} % of breakaway "
                f"over {self.omega.size} velocities in [{w.min():.3g}, {w.max():.3g}] rad/s; "
                f"breakaway measured {self.breakaway_measured:.4f} N*m vs alpha0+alpha1 = "
                f"{self.breakaway_model:.4f} N*m{lugre}; "
                f"90 % hold for 2 s moved {self.creep_displacement_90:.3g} rad "
                f"(end velocity {self.creep_velocity_90:.3g} rad/s); "
                f"110 % moved {self.slide_displacement_110:.3g} rad")


@dataclass
class BacklashProbe:
    """Quasi-static transmitted torque against delta_theta: [rad], [N*m]."""

    delta_theta: np.ndarray
    torque_measured: np.ndarray
    torque_model: np.ndarray
    half_width: float
    stiffness: float
    worst_error_rel: float = field(init=False)
    worst_inside_rel: float = field(init=False)

    def __post_init__(self) -> None:
        d, j0, K = self.delta_theta, self.half_width, self.stiffness
        inside = np.abs(d) < 0.95 * j0
        outside = np.abs(d) > 1.05 * j0
        self.worst_inside_rel = float(np.max(np.abs(self.torque_measured[inside]), initial=0.0) / (K * j0))
        rel = np.abs(self.torque_measured[outside] - self.torque_model[outside]) / np.abs(self.torque_model[outside])
        self.worst_error_rel = float(np.max(rel, initial=0.0))

    def write_csv(self, path: Path) -> None:
        """``backlash.csv`` with header ``delta_theta,torque_measured,torque_model``."""
        write_csv_columns(path, ("delta_theta", "torque_measured", "torque_model"),
                          (self.delta_theta, self.torque_measured, self.torque_model))

    def summary(self) -> str:
        return (f"backlash: inside |dtheta| < 0.95 j0 the worst |C| = {self.worst_inside_rel * 100:.3g} % of K*j0; "
                f"outside 1.05 j0 the worst |C - K(dtheta - j0 sign)| = {self.worst_error_rel * 100:.3f} % "
                f"(K = {self.stiffness:g} N*m/rad, j0 = {self.half_width:g} rad, {self.delta_theta.size} points)")


def write_csv_columns(path: Path, header: tuple[str, ...], cols: tuple[np.ndarray, ...]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*cols):
            w.writerow([repr(float(x)) for x in row])


#: ``progress(done, total)``: the probes report the points (or steps) measured of those planned
ProgressFn = Callable[[int, int], None]


def report_progress(progress: ProgressFn | None, done: int, total: int) -> None:
    if progress is not None:
        progress(done, total)


def sweep_velocities(points_per_decade: int = 3, lo: float = 1e-3, hi: float = 10.0) -> np.ndarray:
    """Log-spaced velocities lo..hi [rad/s], both signs, negative first."""
    n = int(round(np.log10(hi / lo) * points_per_decade)) + 1
    pos = np.logspace(np.log10(lo), np.log10(hi), n)
    return np.concatenate([-pos[::-1], pos])


def refuse_faults(sc: Scenario, probe: str) -> None:
    """The probes measure the intact plant: a scenario with ``plant.faults`` is refused, not probed as if it had none."""
    if sc.plant.faults:
        raise ScenarioError("plant.faults", f"{len(sc.plant.faults)} scheduled", f"[] for probe {probe} (the probes measure "
                            "the intact plant; faults are simulated by run)")


def refuse_offset(sc: Scenario, probe: str) -> None:
    """The probes measure the friction law alone: a plant with a constant ``plant.offset`` is refused (it would add to it)."""
    if sc.plant.offset != 0.0:
        raise ScenarioError("plant.offset", sc.plant.offset, f"0 for probe {probe} (the probe measures the friction law; "
                            "the constant offset would add to every torque it measures): --set plant.offset=0")


def open_play(m: mujoco.MjModel, sc: Scenario) -> None:
    """Open the backlash of a probe model to +-max(j0, 1 rad), so that the load, at rest, stays inside
    the play while the reducer moves below breakaway (the probe's own model only; nothing without play)."""
    if not sc.plant.backlash.enabled:
        return
    j0 = max(sc.plant.backlash.half_width, 1.0)
    m.jnt_range[m.joint("slack").id] = [-j0, j0]


def _hold(plant: Plant, torque_output: float, seconds: float) -> tuple[float, float]:
    """Apply a constant output torque from rest for ``seconds``; (displacement [rad], end velocity [rad/s])."""
    mujoco.mj_resetData(plant.m, plant.d)
    plant.set_command(torque_output)
    n = int(round(seconds / plant.m.opt.timestep))
    q0 = plant.d.qpos[plant.qr]
    for _ in range(n):
        plant.step_physics()
    return float(plant.d.qpos[plant.qr] - q0), float(plant.d.qvel[plant.ir])


def steady_friction(f: FrictionConfig | LugreFrictionConfig, omega: Any) -> Any:
    """Friction at constant velocity ``omega`` [rad/s] of the plant's model [N*m]: eq (2), or the
    LuGre steady state g(w)*sign(w) + alpha2*w. Asymmetric Tustin friction (``coulomb_negative``,
    ``viscous_negative``): eq (2) of the two directions' means plus (Fc+ - Fc-)/2 + (Fv+ - Fv-)/2*|w| (w != 0)."""
    if isinstance(f, LugreFrictionConfig):
        return lugre_steady_state(omega, f.coulomb, f.stiction, f.viscous, f.stribeck_velocity)
    if f.asymmetric:
        w = np.asarray(omega, dtype=float)
        return (tustin_friction(w, f.coulomb_mean, f.stiction, f.viscous_mean, f.stribeck)
                + np.where(w != 0.0, f.coulomb_bias + f.viscous_bias * np.abs(w), 0.0))
    return tustin_friction(omega, f.coulomb, f.stiction, f.viscous, f.stribeck)


def lugre_breakaway_velocity(f: LugreFrictionConfig, rate: float) -> float:
    """The velocity [rad/s] that marks breakaway on a LuGre plant ramped at ``rate`` [N*m/s].

    It must be well below omega_s (g(v) ~ g(0)) and well above the creep rate at rest,
    rate/sigma0: 1 % of omega_s when that is >= 100 rate/sigma0, else their geometric mean
    sqrt(omega_s*rate/sigma0), which keeps both ratios equal.
    """
    creep = rate / f.bristle_stiffness
    v = BREAKAWAY_VELOCITY_LUGRE * f.stribeck_velocity
    return v if v >= BREAKAWAY_CREEP_FACTOR * creep else float(np.sqrt(f.stribeck_velocity * creep))


def lugre_ramp_breakaway(f: LugreFrictionConfig, rate: float, velocity: float) -> float:
    """Torque [N*m] at which a LuGre shaft ramped from rest at ``rate`` [N*m/s] reaches ``velocity`` [rad/s].

    Quasi-static (inertia neglected), w > 0: dz/dt = w*(1 - sigma0*z/g) and the bristle carries the
    torque, so dz/dt = rate/sigma0 and 1 - sigma0*z/g = rate/(sigma0*w); at w = v the applied torque
    F = sigma0*z + sigma1*dz/dt + alpha2*v = g(v)*(1 - rate/(sigma0*v)) + sigma1*rate/sigma0 + alpha2*v.
    Below alpha0 + alpha1 by the rate term: LuGre's breakaway depends on the loading rate.
    """
    g = float(lugre_g(velocity, f.coulomb, f.stiction, f.stribeck_velocity))
    s0 = f.bristle_stiffness
    return g * (1.0 - rate / (s0 * velocity)) + f.bristle_damping * rate / s0 + f.viscous * velocity


def probe_friction(sc: Scenario, points_per_decade: int = 3, settle_time: float = 0.3,
                   window: float = 0.1, ramp_time: float = 20.0, progress: ProgressFn | None = None) -> FrictionProbe:
    """Measure eq (2) (or the LuGre steady state) through the physics (see module doc). Times [s].
    ``progress(done, total)``: the velocities measured of those planned, the breakaway ramp last."""
    refuse_faults(sc, "friction")
    refuse_offset(sc, "friction")
    built = build_model(sc, "friction_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    f = sc.plant.friction
    lugre = isinstance(f, LugreFrictionConfig)
    dt = m.opt.timestep
    probe = built.probe_actuator
    n_win = int(round(window / dt))
    ff_scale = 1.0 / m.actuator_gainprm[probe, 0] if sc.sim.integrator in EXPLICIT_ACTUATOR_INTEGRATORS else 0.0
    omegas, measured = [], []
    velocities = sweep_velocities(points_per_decade)
    for i_ref, w_ref in enumerate(velocities):
        report_progress(progress, i_ref, velocities.size + 1)
        mujoco.mj_resetData(m, d)
        d.qvel[plant.ir] = w_ref          # start at speed; the load rides along inside the play
        if plant.isl >= 0:
            d.qvel[plant.isl] = 0.0
        # servo torque kv*(ctrl - w): with the explicit integrators' low kv, the model's steady friction
        # at w_ref is fed forward so the shaft settles at w_ref (the measurement is still the total servo torque)
        d.ctrl[probe] = w_ref + ff_scale * float(steady_friction(f, w_ref))
        settle = settle_time
        if isinstance(f, LugreFrictionConfig):  # the bristle starts at z = 0: wait for it to reach g/sigma0
            settle = max(settle, LUGRE_SETTLE_TIME_CONSTANTS * f.breakaway / (f.bristle_stiffness * abs(w_ref)))
        for _ in range(int(round(settle / dt))):
            plant.step_physics()
        tq, om = 0.0, 0.0
        for _ in range(n_win):
            plant.step_physics()
            tq += d.actuator_force[probe]
            om += d.qvel[plant.ir]
        omegas.append(om / n_win)
        measured.append(tq / n_win)
    omega = np.array(omegas)
    torque_measured = np.array(measured)
    # breakaway: the motors ramp the output torque from 0 to 2x nominal breakaway over ramp_time
    rate = 2.0 * max(f.breakaway, 1e-3) / ramp_time
    torque_model = steady_friction(f, omega)
    v_break = lugre_breakaway_velocity(f, rate) if isinstance(f, LugreFrictionConfig) else BREAKAWAY_VELOCITY
    d.ctrl[probe] = 0.0
    plant.m.actuator_gainprm[probe, 0] = 0.0      # servo off (kv = 0): gain and bias
    plant.m.actuator_biasprm[probe, 2] = 0.0
    # the gear must not meet the load: soft LuGre bristles deflect several g/sigma0 before breakaway
    # (3e-3 rad each for g(0) = 9 N*m on 3e3 N*m/rad), which can exceed the play
    open_play(m, sc)
    mujoco.mj_resetData(m, d)
    report_progress(progress, velocities.size, velocities.size + 1)
    breakaway = float("nan")
    for i in range(int(round(ramp_time / dt))):
        tau = rate * i * dt
        plant.set_command(tau)
        plant.step_physics()
        if abs(d.qvel[plant.ir]) > v_break:
            breakaway = tau
            break
    c_disp, c_vel = _hold(plant, 0.9 * f.breakaway, 2.0)
    s_disp, _ = _hold(plant, 1.1 * f.breakaway, 2.0)
    expected = lugre_ramp_breakaway(f, rate, v_break) if isinstance(f, LugreFrictionConfig) else f.breakaway
    report_progress(progress, velocities.size + 1, velocities.size + 1)
    return FrictionProbe(omega, torque_measured, torque_model, breakaway, f.breakaway, c_disp, c_vel, s_disp,
                         model="lugre" if lugre else "tustin", breakaway_velocity=v_break, ramp_rate=rate,
                         breakaway_expected=expected)


@dataclass
class PreslidingProbe:
    """Pre-sliding characteristic: applied torque [N*m] against reducer displacement [rad] (see module doc)."""

    torque: np.ndarray
    displacement: np.ndarray
    model: str
    breakaway: float                 # F_s = alpha0 + alpha1 [N*m]
    amplitude: float                 # a*F_s [N*m]
    leg_time: float                  # T [s]
    initial_slope_measured: float    # [rad/(N*m)]
    initial_slope_model: float       # 1/sigma0 (LuGre) or 0 (Tustin: the constraint sticks)
    residual_measured: float         # descending minus rising branch at zero torque [rad]
    residual_model: float            # -(F_s/sigma0)*ln(1 - a^2) (LuGre, quasi-static) or 0
    peak_displacement_measured: float    # at +a*F_s [rad]
    peak_displacement_model: float       # -(F_s/sigma0)*ln(1 - a) (LuGre, quasi-static) or 0
    max_abs_displacement: float      # [rad]
    max_abs_transmitted: float       # |C| through the probe [N*m]: 0 while the load rides inside the play

    def write_csv(self, path: Path, max_rows: int = 4000) -> None:
        """``presliding.csv`` with header ``torque,displacement`` (every k-th physics step, <= ``max_rows`` rows)."""
        stride = max(1, -(-self.torque.size // max_rows))
        write_csv_columns(path, ("torque", "displacement"), (self.torque[::stride], self.displacement[::stride]))

    def summary_dict(self) -> dict[str, object]:
        return {"model": self.model, "breakaway": self.breakaway, "amplitude": self.amplitude,
                "leg_time": self.leg_time, "initial_slope_measured": self.initial_slope_measured,
                "initial_slope_model": self.initial_slope_model, "residual_measured": self.residual_measured,
                "residual_model": self.residual_model, "peak_displacement_measured": self.peak_displacement_measured,
                "peak_displacement_model": self.peak_displacement_model,
                "max_abs_displacement": self.max_abs_displacement, "max_abs_transmitted": self.max_abs_transmitted}

    def summary(self) -> str:
        return (f"presliding ({self.model}): ramp 0 -> +-{self.amplitude:.4g} N*m -> 0 ({self.amplitude / self.breakaway:.2g} "
                f"of breakaway, legs {self.leg_time:g} s); initial slope {self.initial_slope_measured:.4g} rad/(N*m) "
                f"vs {self.initial_slope_model:.4g}; residual at zero torque {self.residual_measured:.4g} rad vs "
                f"{self.residual_model:.4g}; peak {self.peak_displacement_measured:.4g} rad vs "
                f"{self.peak_displacement_model:.4g}; "
                f"max |C| {self.max_abs_transmitted:.3g} N*m")


#: part of the breakaway over which the initial slope is fitted (a cubic in the torque, from 1 %: the
#: quasi-static LuGre branch -(g/sigma0)*ln(1 - F/g) then gives the slope at 0 to +0.11 %)
PRESLIDING_FIT = (0.01, 0.2)


def presliding_torque(t: np.ndarray, amplitude: float, leg_time: float) -> np.ndarray:
    """The probe's torque program [N*m] at times t [s]: 0 -> +A over T, +A -> -A over 2T, -A -> 0 over T."""
    T = leg_time
    return amplitude * np.interp(t, [0.0, T, 3.0 * T, 4.0 * T], [0.0, 1.0, -1.0, 0.0])


def fit_initial_slope(torque: np.ndarray, displacement: np.ndarray, lo: float, hi: float) -> float:
    """d(displacement)/d(torque) at the start of the virgin branch: the linear coefficient of a least-squares
    cubic in the torque over torque in [lo, hi] [N*m] (the first rising samples only)."""
    rising = np.arange(torque.size) <= int(np.argmax(torque))
    sel = rising & (torque >= lo) & (torque <= hi)
    if np.count_nonzero(sel) < 4:
        return float("nan")
    c = np.polynomial.polynomial.polyfit(torque[sel], displacement[sel], 3)
    return float(c[1])


#: the presliding ramp's leg lasts at least this many bristle time constants (see :func:`presliding_leg_time`)
PRESLIDING_LEG_TIME_CONSTANTS = 400.0
#: most physics steps of ``probe presliding`` (its arrays and its Python loop: minutes at most; the
#: built-in plants need 16 000)
MAX_PRESLIDING_STEPS = 10_000_000


def presliding_leg_time(sc: Scenario, amplitude: float = 0.8) -> float:
    """The default leg T [s] of ``probe presliding``: 2 s, or 400 bristle time constants if longer.

    The time constants of a LuGre bristle at rest are its mode sqrt(J/sigma0) (J: reducer + reflected
    rotors) and its lag (sigma1 + alpha2/(1 - a))/sigma0: at +a*F_s the shaft moves 1/(1 - a) times
    faster than the bristle deflects, so the damper alpha2 lags the ramp most there. At 400 of them
    the start transient has died out before the slope fit starts (1 % of breakaway, 5 time constants
    in) and the ramp's lag moves the loop's peak by <= 2.5/400 of it.
    """
    f, p = sc.plant.friction, sc.plant
    if not isinstance(f, LugreFrictionConfig):
        return 2.0
    j = p.reducer_side_inertia
    lag = (f.bristle_damping + f.viscous / (1.0 - amplitude)) / f.bristle_stiffness
    return max(2.0, PRESLIDING_LEG_TIME_CONSTANTS * max(lag, float(np.sqrt(j / f.bristle_stiffness))))


def probe_presliding(sc: Scenario, amplitude: float = 0.8, leg_time: float | None = None,
                     progress: ProgressFn | None = None) -> PreslidingProbe:
    """The pre-sliding loop of the run model (see module doc): ``amplitude`` of the breakaway, legs of
    ``leg_time`` [s] (default :func:`presliding_leg_time`). ``progress(done, total)``: physics steps."""
    refuse_faults(sc, "presliding")
    refuse_offset(sc, "presliding")
    built = build_model(sc, "run")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    f = sc.plant.friction
    fs = f.breakaway
    if leg_time is None:
        leg_time = presliding_leg_time(sc, amplitude)
    A = amplitude * fs
    if A > sc.plant.torque_limit_output:
        raise ScenarioError("plant.friction", f"breakaway {fs:g} N*m", f"a breakaway whose {amplitude:g} the motors can "
                            f"apply (<= {sc.plant.torque_limit_output / amplitude:.4g} N*m) for probe presliding")
    open_play(m, sc)
    dt = m.opt.timestep
    if not 4.0 * leg_time / dt <= MAX_PRESLIDING_STEPS:   # (also inf: legs of 400 time constants of a huge inertia)
        raise ScenarioError("plant.friction.bristle_stiffness", getattr(f, "bristle_stiffness", None),
                            f"a bristle whose time constants give legs of at most {MAX_PRESLIDING_STEPS * dt / 4.0:.4g} s "
                            f"at sim.timestep = {dt:g} s for probe presliding (its four legs of {leg_time:.4g} s would "
                            f"take more than {MAX_PRESLIDING_STEPS:.0e} physics steps); or give a shorter leg time")
    n = int(round(4.0 * leg_time / dt))
    torque = presliding_torque(np.arange(n + 1) * dt, A, leg_time)
    disp = np.empty(n + 1)
    c_max = 0.0
    mujoco.mj_resetData(m, d)
    q0 = float(d.qpos[plant.qr])
    disp[0] = 0.0
    for i in range(n):
        if i % 1000 == 0:
            report_progress(progress, i, n)
        plant.set_command(float(torque[i]))
        plant.step_physics()
        disp[i + 1] = d.qpos[plant.qr] - q0
        c_max = max(c_max, abs(float(d.qfrc_constraint[plant.isl])) if plant.isl >= 0 else 0.0)
    report_progress(progress, n, n)
    # residual: the descending branch (+A -> -A) where it crosses zero torque, against the final point
    i0, i1 = int(round(leg_time / dt)), int(round(3.0 * leg_time / dt))
    seg_t, seg_x = torque[i0:i1 + 1][::-1], disp[i0:i1 + 1][::-1]   # increasing torque for interp
    residual = float(np.interp(0.0, seg_t, seg_x) - disp[-1])
    if isinstance(f, LugreFrictionConfig):
        g0 = float(lugre_g(0.0, f.coulomb, f.stiction, f.stribeck_velocity))
        slope_model = 1.0 / f.bristle_stiffness
        residual_model = -(g0 / f.bristle_stiffness) * float(np.log1p(-amplitude * amplitude))
        peak_model = -(g0 / f.bristle_stiffness) * float(np.log1p(-amplitude))
        model = "lugre"
    else:
        slope_model = residual_model = peak_model = 0.0
        model = "tustin"
    slope = fit_initial_slope(torque, disp, PRESLIDING_FIT[0] * fs, PRESLIDING_FIT[1] * fs)
    return PreslidingProbe(torque, disp, model, fs, A, leg_time, slope, slope_model, residual, residual_model,
                           float(disp[i0]), peak_model, float(np.max(np.abs(disp))), c_max)


def probe_backlash(sc: Scenario, points: int = 121, settle_time: float = 0.5, span: float = 3.0,
                   progress: ProgressFn | None = None) -> BacklashProbe:
    """Measure the dead-zone characteristic quasi-statically over +-span*j0 (see module doc).
    ``progress(done, total)``: the set points measured."""
    refuse_faults(sc, "backlash")
    if not sc.plant.backlash.enabled:
        raise ScenarioError("plant.backlash.enabled", False, "true for probe backlash (the plant has no play to probe)")
    built = build_model(sc, "backlash_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    bl = sc.plant.backlash
    K, j0 = bl.stiffness, bl.half_width
    probe = built.probe_actuator
    dt = m.opt.timestep
    n_settle = int(round(settle_time / dt))
    # the probe spring (stiffness K) shares the load with the limit: reaching delta_theta past the
    # edge by x needs a set point 2x past it
    targets = np.linspace(-span * j0, span * j0, points)
    setpoints = np.where(np.abs(targets) > j0, targets + (targets - np.sign(targets) * j0), targets)
    dthetas, torques = [], []
    mujoco.mj_resetData(m, d)
    # MuJoCo's discrete integrator solves the constraints in the metric M + h*D + h^2*K, so the probe's
    # own servo dampers would stiffen the limit they measure (by h*kv/I_load, 3 % here): under it the
    # settled state's limit force is read again with the servos' velocity terms detached.
    detach = sc.sim.integrator == "discrete"
    for i_sp, sp in enumerate(setpoints):
        report_progress(progress, i_sp, setpoints.size)
        d.ctrl[probe] = sp
        for _ in range(n_settle):
            plant.step_physics()
        dthetas.append(float(d.qpos[plant.qs]))
        if detach:
            kv = m.actuator_biasprm[:, 2].copy()
            m.actuator_biasprm[:, 2] = 0.0
            mujoco.mj_forward(m, d)
            m.actuator_biasprm[:, 2] = kv
        torques.append(float(-d.qfrc_constraint[plant.isl]))
    report_progress(progress, setpoints.size, setpoints.size)
    dtheta = np.array(dthetas)
    torque_measured = np.array(torques)
    return BacklashProbe(dtheta, torque_measured, dead_zone_torque(dtheta, K, j0), j0, K)
