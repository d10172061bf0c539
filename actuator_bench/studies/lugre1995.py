"""The LuGre paper's experiments on a one-degree-of-freedom mass with the bench's own LuGre element.

Canudas de Wit, Olsson, Astrom, Lischinsky, "A new model for control of systems with friction",
IEEE TAC 40(3), 1995: a unit mass on a MuJoCo slide joint (SI: m, N, s) with the friction

    dz/dt = v - sigma0*|v|*z/g(v),   g(v) = Fc + (Fs - Fc)*exp(-(v/vs)^2),
    F = sigma0*z + sigma1*dz/dt + sigma2*v,

built from the SAME native pieces as ``plant.friction.model: lugre`` (:mod:`actuator_bench.plant.native`,
``csrc/native.c``): z is the activation of the force-free state actuator
:data:`~actuator_bench.native.LUGRE_ACTUATOR`, advanced once per step by the exact exponential
solution with v held (``ab_act_dyn``); sigma0*z + sigma1*dz/dt is the passive force of
``ab_passive``; sigma2*v is the joint damper (implicit under ``implicitfast``, as on the plant).
The callbacks' numeric takes the bench's names: alpha0 = Fc, alpha1 = Fs - Fc, omega_s = vs. The
plant's rotational units (N*m, rad) become N and m on a slide joint; the code is unit-agnostic.

The experiments (docs/lugre1995.md compares each with the paper's figure and with independent
solutions of the same ODEs):

``stick_slip``
    the mass pulled through a spring k = 2 N/m whose end moves at 0.1 m/s from rest (z0 = 0). The
    spring end is the activation of an integrator actuator whose control is the end's velocity, so
    the spring force k*(y(t) - x) is exact at every step and the run is native (no Python per step).
``presliding``
    the applied force 0 -> 1.425 N (0-10 s), held to 15 s, -> -1.425 N by 35 s, held to 40 s,
    -> +1.425 N by 60 s: the force is the activation of an integrator actuator whose control is the
    ramp rate (exact piecewise-linear program, corners on steps).
``frictional_lag``
    the velocity imposed as 1e-3*(cos(w t) + 1.5) m/s by writing the joint's qvel before each step
    (the paper drives the friction model by velocity alone; a servo would add its tracking error
    and the inertial force m*dv/dt to the measured force); the friction is read from the native
    passive force MuJoCo computed in that step.
``breakaway_vs_rate``
    force ramps u = r*t from rest, sampled every step; the break-away force is the friction's first
    maximum, with the forces at the first instant v reaches vs beside it (:data:`BREAKAWAY_DETECTOR`).
``pid_hunting``
    the unit mass under u = -kv*v - kp*e - ki*int(e) dt, e = x - 1 m, computed from the state at the
    start of every physics step (a continuous-time PID sampled at the step, zero-order hold over it;
    the integral advanced by h*e at the same instant).

Record convention: every sample holds the state at its time t and the forces MuJoCo computes
from that state (friction F = -qfrc_passive, the drive's actuator_force), i.e. the forces applied
over the step that starts at t.

Example
-------
>>> import mujoco
>>> p = Lugre1995()
>>> m = build_mass(p, "force")
>>> _ = native.install()
>>> d = mujoco.MjData(m)
>>> d.qvel[0], d.act[m.actuator(native.LUGRE_ACTUATOR).actadr[0]] = 1e-3, 1e-5
>>> mujoco.mj_forward(m, d)
>>> F = -float(d.qfrc_passive[0])            # sigma0 z + sigma1 dz/dt + sigma2 v, the native callback
>>> g = 1.0 + 0.5 * math.exp(-1.0)
>>> abs(F - (1e5 * 1e-5 + math.sqrt(1e5) * (1e-3 - 1e5 * 1e-3 * 1e-5 / g) + 0.4e-3)) < 1e-12
True
"""

from __future__ import annotations

import contextvars
import math
import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal

import mujoco
import numpy as np

from ..config.validation import LUGRE_DAMPING_MIN, LUGRE_STEP_RHO_MAX, check_scalar
from ..control.laws import lugre_steady_state
from ..errors import ScenarioError, SimulationDiverged
from ..fields import param
from ..outputs.files import atomic_path, ensure_writable_dir, write_json
from ..plant import native
from ..runs.stop import Interrupted, StopRequest

__all__ = ["Lugre1995", "Experiment", "build_mass", "check_params", "stick_slip", "presliding", "frictional_lag",
           "breakaway_vs_rate", "pid_hunting", "reproduce_lugre1995", "PAPER", "BREAKAWAY_DETECTOR",
           "PRESLIDING_CORNERS", "PRESLIDING_KNOTS", "BREAKAWAY_RATES", "LAG_OMEGAS", "EXPERIMENTS", "SAMPLE_PERIOD",
           "presliding_force", "presliding_quasi_static", "output_names", "summary_lines", "COST"]

PAPER = ("C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, 'A new model for control of systems with "
         "friction', IEEE Trans. Automatic Control 40(3), 419-425, 1995")

#: the sample period of the recorded traces of the native runs [s] (the timestep must divide it)
SAMPLE_PERIOD = 1.0e-3
#: stick-slip: spring stiffness [N/m], velocity of the spring's end [m/s], simulated time [s]
STICK_SLIP_STIFFNESS = 2.0
STICK_SLIP_VELOCITY = 0.1
STICK_SLIP_DURATION = 30.0
#: presliding: the force program's knots (time [s], applied force [N]); 1.425 N = 0.95 Fs
PRESLIDING_KNOTS = ((0.0, 0.0), (10.0, 1.425), (15.0, 1.425), (35.0, -1.425), (40.0, -1.425), (60.0, 1.425))
#: the times [s] at which the presliding displacement is reported (the program's corners and its zero crossings)
PRESLIDING_CORNERS = (10.0, 15.0, 25.0, 35.0, 40.0, 50.0, 60.0)
#: frictional lag: v(t) = LAG_MEAN + LAG_AMPLITUDE*cos(w t) [m/s] for each w [rad/s], over LAG_PERIODS periods
LAG_OMEGAS = (1.0, 10.0, 25.0)
LAG_MEAN = 1.5e-3
LAG_AMPLITUDE = 1.0e-3
LAG_PERIODS = 3
#: break-away: the ramp rates [N/s] (1-2-5 series, log-spaced); each ramp stops once v >= this many vs
BREAKAWAY_RATES = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
BREAKAWAY_STOP_FACTOR = 10.0
BREAKAWAY_DETECTOR = (
    "break-away force = the friction force at its first maximum during the ramp (sampled every step): the friction "
    "force when the mass starts to slide, after which it falls along the Stribeck curve while the velocity rises "
    "sharply - the paper's reading, threshold-free, tending to Fs as r -> 0. Also reported, at the first instant the "
    "velocity reaches the Stribeck velocity vs (interpolated between steps; below vs the mass creeps through the "
    "bristles' presliding, at vs g(v) has fallen by 63 % of Fs - Fc): the applied force r*t, the friction force, "
    "the time and the displacement")
#: PID hunting: set point [m], gains kv [N*s/m], kp [N/m], ki [N/(m*s)], simulated time [s]
PID_SETPOINT = 1.0
PID_GAINS = (6.0, 3.0, 4.0)
PID_DURATION = 100.0

Drive = Literal["force", "force_rate", "spring"]
_DRIVE = "drive"


@dataclass(frozen=True)
class Lugre1995:
    """The paper's Table I, the unit mass and the physics step (SI on a slide joint)."""

    sigma0: float = param(1.0e5, "N/m", "bristle stiffness", gt=0)
    sigma1: float = param(math.sqrt(1.0e5), "N*s/m", "bristle damping", ge=0)
    sigma2: float = param(0.4, "N*s/m", "viscous friction (the joint damper)", ge=0)
    coulomb: float = param(1.0, "N", "Fc, the Coulomb level (g at high speed)", gt=0)
    static: float = param(1.5, "N", "Fs, the stiction level g(0) (>= Fc)", gt=0)
    stribeck_velocity: float = param(1.0e-3, "m/s", "vs of g(v) = Fc + (Fs - Fc)*exp(-(v/vs)^2)", gt=0)
    mass: float = param(1.0, "kg", "the sliding mass", gt=0)
    timestep: float = param(1.0e-4, "s", "MuJoCo physics step (a divisor of 1 ms)", gt=0, le=1.0e-3)

    @property
    def lugre(self) -> native.LugreParams:
        """The callbacks' parameters (sigma0, sigma1, alpha0 = Fc, alpha1 = Fs - Fc, omega_s = vs)."""
        return (self.sigma0, self.sigma1, self.coulomb, self.static - self.coulomb, self.stribeck_velocity)

    def steady_state(self, v: Any) -> Any:
        """The friction at constant velocity v [m/s]: g(v)*sign(v) + sigma2*v [N] (laws.lugre_steady_state)."""
        return lugre_steady_state(v, self.coulomb, self.static - self.coulomb, self.sigma2, self.stribeck_velocity)


def check_params(p: Lugre1995) -> Lugre1995:
    """Each value in its range, Fs >= Fc, the timestep a divisor of :data:`SAMPLE_PERIOD`, and the bristle
    mode integrable at the timestep (the plant's own bounds, :data:`actuator_bench.config.validation.LUGRE_DAMPING_MIN`
    and ``LUGRE_STEP_RHO_MAX``, with the mass for J). Raises :class:`~actuator_bench.errors.ScenarioError`."""
    for f in fields(p):
        check_scalar(f.name, getattr(p, f.name), float, f.metadata)
    if p.static < p.coulomb:
        raise ScenarioError("static", p.static, f">= coulomb = {p.coulomb:g} N (Fs >= Fc)")
    ratio = SAMPLE_PERIOD / p.timestep
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ScenarioError("timestep", p.timestep,
                            f"a divisor of {SAMPLE_PERIOD:g} s ({SAMPLE_PERIOD:g}/timestep a whole number)")
    h = p.timestep
    lo = LUGRE_DAMPING_MIN * p.sigma0 * h - p.sigma2
    hi = (LUGRE_STEP_RHO_MAX * p.mass + p.sigma0 * h * h) / (2.0 * h)
    if not lo <= p.sigma1 <= hi:
        raise ScenarioError("sigma1", p.sigma1, f"in [{max(lo, 0.0):.4g}, {hi:.4g}] N*s/m at sigma0 = {p.sigma0:g} N/m, "
                            f"timestep = {h:g} s, mass = {p.mass:g} kg (the explicit bristle force's stability bounds, "
                            "docs/plant.md); or lower timestep")
    return p


def build_mass(p: Lugre1995, drive: Drive = "force", spring_stiffness: float = 0.0) -> mujoco.MjModel:
    """The unit mass on a slide joint ``x`` with the bench's LuGre element, and one drive actuator ``drive``.

    ``drive``: ``force`` (actuator force = ctrl [N]); ``force_rate`` (integrator dynamics: the activation
    is the applied force [N], ctrl its rate [N/s]); ``spring`` (integrator dynamics: the activation is the
    spring end's position y [m], ctrl its velocity [m/s]; force spring_stiffness*(y - x) [N]). The LuGre
    state actuator comes after it (ctrl index = actuator id for the drive, as on the plant).

    The LuGre element is the native passive callback: this installs it (:func:`actuator_bench.plant.native.install`,
    idempotent), since every model built here is stepped here; without it MuJoCo would step the mass
    without friction, and silently.
    """
    spec = mujoco.MjSpec()
    spec.option.timestep = p.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, 0.0]
    body = spec.worldbody.add_body(name="mass", mass=p.mass, inertia=[p.mass, p.mass, p.mass])
    joint = body.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    joint.damping = [p.sigma2, 0.0, 0.0]   # sigma2*v: the joint damper, as alpha2 on the plant
    act = spec.add_actuator(name=_DRIVE, target="x", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    gain, bias_x = 1.0, 0.0
    if drive == "force":
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    elif drive in ("force_rate", "spring"):
        act.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
        act.actlimited = False
        if drive == "spring":
            gain, bias_x = spring_stiffness, -spring_stiffness
    else:
        raise ValueError(f"drive: expected force, force_rate or spring, got {drive!r}")
    act.gainprm = [gain] + [0.0] * (len(act.gainprm) - 1)
    act.biasprm = [0.0, bias_x] + [0.0] * (len(act.biasprm) - 2)
    act.ctrllimited = False
    native.add_to_spec(spec)
    native.add_lugre_state(spec, "x")
    spec.nuserdata = native.NUSERDATA + len(spec.actuators)
    m = spec.compile()
    # no slack joint, no Stribeck term, no wear: the callbacks' other parts stay off (dof -1, k_w = 0)
    native.configure(m, int(m.joint("x").dofadr[0]), -1, None, p.lugre, 0.0)
    native.install()
    return m


def _z_adr(m: mujoco.MjModel) -> int:
    return int(m.actuator(native.LUGRE_ACTUATOR).actadr[0])


def _check_finite(name: str, t: np.ndarray, *cols: np.ndarray) -> None:
    bad = ~np.all(np.isfinite(np.vstack(cols)), axis=0)
    if bad.any():
        i = int(np.argmax(bad))
        raise SimulationDiverged(float(t[i]), i, f"{name}: non-finite state or force")


#: the reporter of the experiment running under :func:`reproduce_lugre1995` (None: nobody listens): told the
#: fraction of that experiment done, it reports progress and raises :class:`~actuator_bench.runs.stop.Interrupted`
#: once a stop was requested
_REPORT: contextvars.ContextVar[Callable[[float], None] | None] = contextvars.ContextVar("lugre1995_report",
                                                                                      default=None)
#: report every this many steps (or samples) of a loop
_TICK = 2000


def _tick(fraction: float) -> None:
    """Tell the current reporter (if any) that ``fraction`` of the running experiment is done."""
    report = _REPORT.get()
    if report is not None:
        report(fraction)


@dataclass
class Experiment:
    """One experiment: its metrics (JSON values) and its traces (CSV columns, names with units)."""

    name: str
    metrics: dict[str, Any]
    traces: dict[str, np.ndarray] = field(default_factory=dict)


def _crossings(t: np.ndarray, y: np.ndarray, level: float, rising: bool = True) -> np.ndarray:
    """Times [s] at which y crosses ``level`` upward (or downward), linearly interpolated between samples."""
    a, b = (y[:-1] < level) & (y[1:] >= level), (y[:-1] > level) & (y[1:] <= level)
    i = np.nonzero(a if rising else b)[0]
    return t[i] + (level - y[i]) / (y[i + 1] - y[i]) * (t[i + 1] - t[i])


def _native_run(m: mujoco.MjModel, t_end: float, program: Sequence[tuple[float, float]] = ()) -> dict[str, np.ndarray]:
    """Step ``m`` natively for t_end [s], sampling every :data:`SAMPLE_PERIOD`; ``program``: (time, ctrl)
    pairs that set the drive's control from that time on (times on samples)."""
    d = mujoco.MjData(m)
    every = int(round(SAMPLE_PERIOD / m.opt.timestep))
    n = int(round(t_end / SAMPLE_PERIOD))
    changes = {int(round(t / SAMPLE_PERIOD)): c for t, c in program}
    za, drv = _z_adr(m), m.actuator(_DRIVE).id
    out = {k: np.empty(n + 1) for k in ("t", "x", "v", "z", "friction", "drive")}
    for k in range(n + 1):
        if k % _TICK == 0:
            _tick(k / (n + 1))
        if k in changes:
            d.ctrl[drv] = changes[k]
        mujoco.mj_forward(m, d)    # the forces of the state at t_k (the next step recomputes the same)
        out["t"][k] = k * SAMPLE_PERIOD
        out["x"][k], out["v"][k], out["z"][k] = d.qpos[0], d.qvel[0], d.act[za]
        out["friction"][k], out["drive"][k] = -d.qfrc_passive[0], d.actuator_force[drv]
        if k < n:
            mujoco.mj_step(m, d, every)
    return out


def stick_slip(p: Lugre1995, stiffness: float = STICK_SLIP_STIFFNESS, velocity: float = STICK_SLIP_VELOCITY,
               duration: float = STICK_SLIP_DURATION) -> Experiment:
    """The mass pulled through a spring [N/m] whose end moves at ``velocity`` [m/s] from rest, for ``duration`` [s].

    A cycle runs from one spring-force maximum to the next: d(k(y - x))/dt = k(velocity - v) = 0 with v
    rising through ``velocity``. ``period_s`` is the last complete cycle's length; the force extremes and
    the peak velocity are taken over that cycle.
    """
    m = build_mass(check_params(p), "spring", stiffness)
    r = _native_run(m, duration, [(0.0, velocity)])
    t, v, f = r["t"], r["v"], r["drive"]
    _check_finite("stick_slip", t, r["x"], v, f, r["friction"])
    maxima = _crossings(t, v, velocity)
    periods = np.diff(maxima)
    metrics: dict[str, Any] = {"spring_stiffness_N_per_m": stiffness, "drive_velocity_m_per_s": velocity,
                               "duration_s": duration, "cycle_starts_s": maxima.tolist(), "periods_s": periods.tolist()}
    if periods.size < 2:
        raise SimulationDiverged(duration, len(t) - 1, f"stick_slip: {periods.size} complete cycles in {duration:g} s "
                                 "(2 needed to show a settled period)")
    w = (t >= maxima[-2]) & (t <= maxima[-1])
    metrics.update(period_s=float(periods[-1]), period_change_last_rel=float(abs(periods[-1] / periods[-2] - 1.0)),
                   spring_force_min_N=float(f[w].min()), spring_force_max_N=float(f[w].max()),
                   peak_velocity=float(v[w].max()), friction_min_N=float(r["friction"][w].min()),
                   friction_max_N=float(r["friction"][w].max()))
    traces = {"t_s": t, "x_m": r["x"], "spring_end_m": velocity * t, "v_m_per_s": v, "spring_force_N": f,
              "friction_N": r["friction"], "z_m": r["z"]}
    return Experiment("stick_slip", metrics, traces)


def presliding_force(t: Any) -> Any:
    """The presliding experiment's applied force [N] at t [s] (piecewise linear, :data:`PRESLIDING_KNOTS`)."""
    kt, ku = zip(*PRESLIDING_KNOTS)
    return np.interp(t, kt, ku)


def presliding_quasi_static(p: Lugre1995, t: float) -> float:
    """The quasi-static LuGre displacement [m] at corner t [s] of the program (g = Fs, no sigma1, sigma2, inertia).

    For v << vs, dz/dx = 1 - sign(v)*sigma0*z/Fs and F = sigma0*z, so with L = Fs/sigma0 and a = F/Fs:
    rising from rest (virgin) x = -L*ln(1 - a); falling from a0 the branch is
    x = x(a0) + L*ln((1 + a)/(1 + a0)), rising from -a0 it is x = x(-a0) - L*ln((1 - a)/(1 + a0)). At
    a0 = 0.95: 10 s -L ln(1 - a0), 25 s (F = 0 falling) -L ln(1 - a0^2), 35 s -L ln(1 + a0), 50 s
    (F = 0 rising) 0, 60 s back on the virgin peak; the holds (15, 40 s) change nothing quasi-statically.
    """
    fs, s0 = p.static, p.sigma0
    a0 = PRESLIDING_KNOTS[1][1] / fs
    L = fs / s0
    peak = -L * math.log1p(-a0)                     # 10 s, and 60 s: the ascending branch ends on the virgin peak
    values = {10.0: peak, 15.0: peak, 25.0: -L * math.log1p(-a0 * a0), 35.0: -L * math.log1p(a0),
              40.0: -L * math.log1p(a0), 50.0: 0.0, 60.0: peak}
    return values[t]


def presliding(p: Lugre1995) -> Experiment:
    """The applied-force program of :data:`PRESLIDING_KNOTS` on the mass from rest: the hysteresis loop.

    ``displacement_um`` maps each of :data:`PRESLIDING_CORNERS` to the displacement [um];
    ``quasi_static_um`` the closed forms of :func:`presliding_quasi_static`.
    """
    m = build_mass(check_params(p), "force_rate")
    program = [(t0, (u1 - u0) / (t1 - t0)) for (t0, u0), (t1, u1) in zip(PRESLIDING_KNOTS[:-1], PRESLIDING_KNOTS[1:])]
    r = _native_run(m, PRESLIDING_KNOTS[-1][0], program)
    t, x = r["t"], r["x"]
    _check_finite("presliding", t, x, r["v"], r["friction"], r["drive"])
    at = {f"{c:g}": float(np.interp(c, t, x)) * 1e6 for c in PRESLIDING_CORNERS}
    qs = {f"{c:g}": presliding_quasi_static(p, c) * 1e6 for c in PRESLIDING_CORNERS}
    metrics = {"displacement_um": at, "quasi_static_um": qs, "amplitude_N": PRESLIDING_KNOTS[1][1],
               "zero_force_gap_um": at["25"] - at["50"], "max_abs_velocity": float(np.abs(r["v"]).max()),
               "span_um": float(x.max() - x.min()) * 1e6}
    traces = {"t_s": t, "applied_force_N": r["drive"], "x_um": x * 1e6, "v_m_per_s": r["v"],
              "friction_N": r["friction"], "z_m": r["z"]}
    return Experiment("presliding", metrics, traces)


def frictional_lag(p: Lugre1995, omegas: Sequence[float] = LAG_OMEGAS, periods: int = LAG_PERIODS) -> Experiment:
    """The velocity imposed as LAG_MEAN + LAG_AMPLITUDE*cos(w t) from z = 0, the friction read each step.

    Reported for each w [rad/s], in the last period: the friction where v = LAG_MEAN on the decelerating
    branch (w t = pi/2 mod 2 pi) and on the accelerating one (3 pi/2), their difference ``lag_N``, and
    the range of the friction over the period.
    """
    check_params(p)
    m = build_mass(p, "force")
    h = m.opt.timestep
    rows: dict[str, list[np.ndarray]] = {"omega_rad_s": [], "t_s": [], "v_m_per_s": [], "friction_N": []}
    loops = []
    steps = [int(math.ceil(periods * 2.0 * math.pi / w / h)) + 1 for w in omegas]
    for j, w in enumerate(omegas):
        d = mujoco.MjData(m)
        period = 2.0 * math.pi / w
        n = steps[j]
        t = np.arange(n) * h
        v = LAG_MEAN + LAG_AMPLITUDE * np.cos(w * t)
        f = np.empty(n)
        before = sum(steps[:j])
        for i in range(n):
            if i % _TICK == 0:
                _tick((before + i) / sum(steps))
            d.qvel[0] = v[i]
            mujoco.mj_step(m, d)
            f[i] = -d.qfrc_passive[0]
        _check_finite("frictional_lag", t, f)
        k = periods - 1
        t_dec, t_acc = (math.pi / 2 + 2 * math.pi * k) / w, (3 * math.pi / 2 + 2 * math.pi * k) / w
        last = t >= k * period
        f_dec, f_acc = float(np.interp(t_dec, t, f)), float(np.interp(t_acc, t, f))
        loops.append({"omega_rad_s": w, "friction_decelerating_N": f_dec, "friction_accelerating_N": f_acc,
                      "lag_N": f_acc - f_dec, "friction_min_N": float(f[last].min()), "friction_max_N": float(f[last].max())})
        step = max(1, int(last.sum()) // 2000)
        for key, col in (("omega_rad_s", np.full(n, w)), ("t_s", t), ("v_m_per_s", v), ("friction_N", f)):
            rows[key].append(col[last][::step])
    metrics = {"velocity": f"{LAG_MEAN:g} + {LAG_AMPLITUDE:g}*cos(w t) m/s", "at_velocity_m_per_s": LAG_MEAN,
               "steady_state_N": float(p.steady_state(LAG_MEAN)), "omegas": loops,
               "imposed": "qvel written before every step; friction = -qfrc_passive of that step (the native element)"}
    return Experiment("frictional_lag", metrics, {k: np.concatenate(c) for k, c in rows.items()})


def _ramp(m: mujoco.MjModel, rate: float, vs: float, t_max: float,
          tick: Callable[[float], None] | None = None) -> dict[str, np.ndarray]:
    """One force ramp u = rate*t from rest, per step, until v >= BREAKAWAY_STOP_FACTOR*vs or t_max;
    ``tick(t)`` every few steps with the time reached [s]."""
    d = mujoco.MjData(m)
    drv = m.actuator(_DRIVE).id
    d.ctrl[drv] = rate
    h = m.opt.timestep
    n = int(math.ceil(t_max / h)) + 1
    cols = {k: np.empty(n) for k in ("t", "x", "v", "friction", "drive")}
    stop = BREAKAWAY_STOP_FACTOR * vs
    end = n
    for i in range(n):
        if tick is not None and i % _TICK == 0:
            tick(i * h)
        cols["t"][i], cols["x"][i], cols["v"][i] = i * h, d.qpos[0], d.qvel[0]
        mujoco.mj_step(m, d)
        cols["friction"][i], cols["drive"][i] = -d.qfrc_passive[0], d.actuator_force[drv]
        if cols["v"][i] >= stop:
            end = i + 1
            break
    return {k: c[:end] for k, c in cols.items()}


def breakaway_vs_rate(p: Lugre1995, rates: Sequence[float] = BREAKAWAY_RATES) -> Experiment:
    """Force ramps u = r*t [N] from rest for each r [N/s]: the break-away by :data:`BREAKAWAY_DETECTOR`.

    ``breakaway_force_N`` (null where the friction rises monotonically up to v = BREAKAWAY_STOP_FACTOR*vs),
    with the time and the applied force of that maximum; ``at_stribeck_velocity``: the same ramp read at v = vs.
    """
    check_params(p)
    m = build_mass(p, "force_rate")
    vs = p.stribeck_velocity
    peak: dict[str, list[Any]] = {k: [] for k in ("breakaway_force_N", "breakaway_time_s", "breakaway_applied_force_N")}
    at_vs: dict[str, list[float]] = {k: [] for k in ("time_s", "applied_force_N", "friction_force_N", "displacement_um")}
    # progress: a ramp's time is about Fs/r (the break-away comes near u = Fs), so it weighs 1/r
    weights = np.cumsum([0.0] + [1.0 / r for r in rates]) / sum(1.0 / r for r in rates)
    for j, r in enumerate(rates):
        def tick(t: float, j: int = j, r: float = r) -> None:
            _tick(weights[j] + (weights[j + 1] - weights[j]) * min(1.0, t * r / p.static))

        c = _ramp(m, r, vs, 4.0 * p.static / r + 1.0, tick)
        t, v, f, u = c["t"], c["v"], c["friction"], c["drive"]
        _check_finite("breakaway_vs_rate", t, c["x"], v, f, u)
        i = int(np.argmax(v >= vs))
        if v[i] < vs or i == 0:
            raise SimulationDiverged(float(t[-1]), len(t) - 1, f"breakaway_vs_rate: v never reached vs at rate {r:g} N/s")
        s = (vs - v[i - 1]) / (v[i] - v[i - 1])
        for key, col, scale in (("time_s", t, 1.0), ("applied_force_N", u, 1.0), ("friction_force_N", f, 1.0),
                                ("displacement_um", c["x"], 1e6)):
            at_vs[key].append(float(col[i - 1] + s * (col[i] - col[i - 1])) * scale)
        top = np.nonzero((f[1:-1] >= f[:-2]) & (f[1:-1] > f[2:]))[0]
        j = int(top[0]) + 1 if top.size else -1
        for key, col in (("breakaway_force_N", f), ("breakaway_time_s", t), ("breakaway_applied_force_N", u)):
            peak[key].append(float(col[j]) if j >= 0 else None)
    metrics: dict[str, Any] = {"detector": BREAKAWAY_DETECTOR, "stribeck_velocity_m_per_s": vs,
                               "rate_N_per_s": list(rates), **peak, "at_stribeck_velocity": at_vs}
    traces = {"rate_N_per_s": np.asarray(rates, dtype=float),
              **{k: np.array([np.nan if x is None else x for x in col], dtype=float) for k, col in peak.items()},
              **{f"at_vs_{k}": np.asarray(col) for k, col in at_vs.items()}}
    return Experiment("breakaway_vs_rate", metrics, traces)


def pid_hunting(p: Lugre1995, setpoint: float = PID_SETPOINT, gains: tuple[float, float, float] = PID_GAINS,
                duration: float = PID_DURATION) -> Experiment:
    """The mass under u = -kv*v - kp*e - ki*int(e), e = x - setpoint [m], from rest; ``gains`` = (kv, kp, ki).

    A slip starts when |v| rises through vs and ends when it falls back below; ``slip_interval_s`` lists the
    times between successive slip starts; a stick is the time between a slip's end and the next start.
    ``rest_offset`` = |mean position over the last complete stick - setpoint| [m].
    """
    check_params(p)
    m = build_mass(p, "force")
    d = mujoco.MjData(m)
    h = m.opt.timestep
    kv, kp, ki = gains
    every = int(round(SAMPLE_PERIOD / h))
    n = int(round(duration / SAMPLE_PERIOD))
    cols = {k: np.empty(n + 1) for k in ("t", "x", "v", "u", "friction", "integral")}
    integral = 0.0
    for i in range(n * every + 1):   # the last step only computes the friction of the last sample
        if i % _TICK == 0:
            _tick(i / (n * every + 1))
        xi, vi = float(d.qpos[0]), float(d.qvel[0])
        e = xi - setpoint
        u = -kv * vi - kp * e - ki * integral
        d.ctrl[0] = u
        k, phase = divmod(i, every)
        if phase == 0:
            cols["t"][k], cols["x"][k], cols["v"][k], cols["u"][k], cols["integral"][k] = i * h, xi, vi, u, integral
        mujoco.mj_step(m, d)
        if phase == 0:
            cols["friction"][k] = -d.qfrc_passive[0]
        integral += h * e
    t, x, v = cols["t"], cols["x"], cols["v"]
    _check_finite("pid_hunting", t, x, v, cols["u"], cols["friction"])
    vs = p.stribeck_velocity
    starts, ends = _crossings(t, np.abs(v), vs), _crossings(t, np.abs(v), vs, rising=False)
    intervals = np.diff(starts)
    sticks = [(e, s) for e in ends for s in starts[starts > e][:1]]
    rest = [float(x[(t >= a) & (t <= b)].mean()) for a, b in sticks]
    creep = [float(np.ptp(x[(t >= a) & (t <= b)])) for a, b in sticks]
    metrics: dict[str, Any] = {"setpoint_m": setpoint, "gains_kv_kp_ki": list(gains), "duration_s": duration,
                               "slip_starts_s": starts.tolist(), "slip_interval_s": intervals.tolist(),
                               "rest_positions_m": rest}
    if intervals.size < 2 or not rest:
        raise SimulationDiverged(duration, n, f"pid_hunting: {starts.size} slips in {duration:g} s (3 needed)")
    metrics.update(slip_interval_settled_s=float(intervals[-1]),
                   slip_interval_change_last_rel=float(abs(intervals[-1] / intervals[-2] - 1.0)),
                   rest_offset=abs(rest[-1] - setpoint), creep_in_last_stick_um=creep[-1] * 1e6,
                   peak_speed=float(np.abs(v).max()))
    traces = {"t_s": t, "x_m": x, "v_m_per_s": v, "u_N": cols["u"], "friction_N": cols["friction"],
              "integral_m_s": cols["integral"]}
    return Experiment("pid_hunting", metrics, traces)


#: the experiments in order, and the metrics whose change with the halved timestep is reported
EXPERIMENTS: dict[str, Callable[[Lugre1995], Experiment]] = {
    "stick_slip": stick_slip, "presliding": presliding, "frictional_lag": frictional_lag,
    "breakaway_vs_rate": breakaway_vs_rate, "pid_hunting": pid_hunting}
#: each experiment's relative cost at the default timestep (CPU seconds measured once; only the progress
#: reporter's weights - at another timestep each scales with 1/timestep, which the weights keep)
COST = {"stick_slip": 1.0, "presliding": 1.7, "frictional_lag": 0.8, "breakaway_vs_rate": 1.6, "pid_hunting": 4.1}


def output_names(experiments: Sequence[str] = tuple(EXPERIMENTS)) -> list[str]:
    """The files :func:`reproduce_lugre1995` writes for ``experiments`` (``lugre1995.json`` first)."""
    return ["lugre1995.json"] + [f"{n}.{ext}" for n in experiments for ext in ("csv", "png")]


def _key_numbers(e: Experiment) -> dict[str, float]:
    """The experiment's headline numbers, flat (for the timestep comparison)."""
    mt = e.metrics
    if e.name == "stick_slip":
        return {k: mt[k] for k in ("period_s", "spring_force_min_N", "spring_force_max_N", "peak_velocity")}
    if e.name == "presliding":
        return {f"displacement_um.{k}": v for k, v in mt["displacement_um"].items()}
    if e.name == "frictional_lag":
        return {f"w{o['omega_rad_s']:g}.{b}": o[f"friction_{b}_N"] for o in mt["omegas"]
                for b in ("accelerating", "decelerating")}
    if e.name == "breakaway_vs_rate":
        return {**{f"r{r:g}.breakaway_force_N": mt["breakaway_force_N"][i] for i, r in enumerate(mt["rate_N_per_s"])
                   if mt["breakaway_force_N"][i] is not None},
                **{f"r{r:g}.at_vs.{k}": mt["at_stribeck_velocity"][k][i] for i, r in enumerate(mt["rate_N_per_s"])
                   for k in ("applied_force_N", "friction_force_N")}}
    return {"slip_interval_settled_s": mt["slip_interval_settled_s"], "rest_offset": mt["rest_offset"]}


def summary_lines(doc: dict[str, Any]) -> list[str]:
    """One line per experiment in ``doc`` (:func:`reproduce_lugre1995`'s document) with its headline numbers,
    and the largest relative change at the half timestep when ``doc`` has the ``convergence`` section."""
    lines = [f"lugre1995: {PAPER.split(', ', 1)[0]} et al. 1995, at timestep {doc['parameters']['timestep']:g} s"]
    if "stick_slip" in doc:
        m = doc["stick_slip"]
        lines.append(f"  stick_slip: period_s {m['period_s']:.6g} s, spring force {m['spring_force_min_N']:.6g} ... "
                     f"{m['spring_force_max_N']:.6g} N, peak_velocity {m['peak_velocity']:.6g} m/s")
    if "presliding" in doc:
        d = doc["presliding"]["displacement_um"]
        lines.append("  presliding: displacement_um " + ", ".join(f"{k} s: {v:.5g}" for k, v in d.items()))
    if "frictional_lag" in doc:
        lines.append("  frictional_lag: friction at v = 1.5e-3 m/s accelerating / decelerating " + ", ".join(
            f"w {o['omega_rad_s']:g} rad/s: {o['friction_accelerating_N']:.6g} / {o['friction_decelerating_N']:.6g} N"
            for o in doc["frictional_lag"]["omegas"]))
    if "breakaway_vs_rate" in doc:
        m = doc["breakaway_vs_rate"]
        pairs = [(r, f) for r, f in zip(m["rate_N_per_s"], m["breakaway_force_N"]) if f is not None]
        lines.append("  breakaway_vs_rate: the friction's first maximum " + ", ".join(f"{f:.5g} N at {r:g} N/s" for r, f in
                                                                                      (pairs[0], pairs[-1]))
                     if pairs else "  breakaway_vs_rate: no friction maximum before v = 10 vs at any rate")
    if "pid_hunting" in doc:
        m = doc["pid_hunting"]
        lines.append(f"  pid_hunting: slip interval {m['slip_interval_settled_s']:.6g} s (settled, "
                     f"{len(m['slip_interval_s'])} intervals), rest_offset {m['rest_offset']:.6g} m")
    conv = doc.get("convergence")
    if conv:
        worst = max(((c["change_rel"], f"{n}.{k}") for n, nums in conv.items() if isinstance(nums, dict)
                     for k, c in nums.items() if c["change_rel"] is not None), default=None)
        if worst is not None:
            lines.append(f"  at half the timestep ({conv['half_timestep_s']:g} s) every headline number changes by at most "
                         f"{worst[0]:.2g} (relative; {worst[1]})")
    return lines


def _write_csv(path: Path, traces: dict[str, np.ndarray], max_rows: int = 20000) -> None:
    names = list(traces)
    data = np.column_stack([np.asarray(traces[k], dtype=float) for k in names])
    data = data[:: max(1, math.ceil(len(data) / max_rows))]
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")


def _figure(e: Experiment, p: Lugre1995) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 6.0), dpi=100, layout="constrained")
    tr, mt = e.traces, e.metrics
    if e.name == "stick_slip":
        a, b = fig.subplots(2, 1, sharex=True)
        a.plot(tr["t_s"], tr["x_m"], label="mass x")
        a.plot(tr["t_s"], tr["spring_end_m"], "--", label="spring end y = 0.1 t")
        a.set_ylabel("position [m]")
        b.plot(tr["t_s"], tr["spring_force_N"], label="spring force k(y - x)")
        b.plot(tr["t_s"], tr["friction_N"], lw=0.8, label="friction F")
        b.plot(tr["t_s"], tr["v_m_per_s"], label="velocity v [m/s]")
        b.set_ylabel("force [N], velocity [m/s]")
        b.set_xlabel("time t [s]")
        a.set_title(f"LuGre 1995, stick-slip: period {mt['period_s']:.4f} s")
        for ax in (a, b):
            ax.legend(loc="upper left", fontsize=8)
            ax.grid(True, alpha=0.3)
    elif e.name == "presliding":
        a, b = fig.subplots(1, 2)
        a.plot(tr["x_um"], tr["applied_force_N"])
        for c, x in mt["displacement_um"].items():
            a.plot(x, float(presliding_force(float(c))), "o", ms=4)
            a.annotate(f"{c} s", (x, float(presliding_force(float(c)))), fontsize=7, xytext=(3, 3), textcoords="offset points")
        a.set_xlabel("displacement x [um]")
        a.set_ylabel("applied force u [N]")
        a.set_title("LuGre 1995, presliding hysteresis")
        b.plot(tr["t_s"], tr["x_um"], label="x [um]")
        b2 = b.twinx()
        b2.plot(tr["t_s"], tr["applied_force_N"], "C1", lw=0.8, label="u [N]")
        b.set_xlabel("time t [s]")
        b.set_ylabel("displacement x [um]")
        b2.set_ylabel("applied force u [N]")
        for ax in (a, b):
            ax.grid(True, alpha=0.3)
    elif e.name == "frictional_lag":
        ax = fig.subplots()
        for o in mt["omegas"]:
            sel = tr["omega_rad_s"] == o["omega_rad_s"]
            ax.plot(tr["v_m_per_s"][sel], tr["friction_N"][sel], label=f"w = {o['omega_rad_s']:g} rad/s")
        vv = np.linspace(LAG_MEAN - LAG_AMPLITUDE, LAG_MEAN + LAG_AMPLITUDE, 200)
        ax.plot(vv, p.steady_state(vv), "k--", lw=0.8, label="steady state g(v) + sigma2 v")
        ax.axvline(LAG_MEAN, color="0.6", lw=0.6)
        ax.set_xlabel("velocity v [m/s]")
        ax.set_ylabel("friction F [N]")
        ax.set_title("LuGre 1995, frictional lag: the upper branch accelerates")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    elif e.name == "breakaway_vs_rate":
        ax = fig.subplots()
        r = np.asarray(mt["rate_N_per_s"])
        pk = [np.nan if x is None else x for x in mt["breakaway_force_N"]]
        ax.semilogx(r, pk, "o-", label="break-away: the friction's first maximum")
        ax.semilogx(r, mt["at_stribeck_velocity"]["applied_force_N"], "s--", label="applied force r t at v = vs")
        ax.semilogx(r, mt["at_stribeck_velocity"]["friction_force_N"], "^--", label="friction force at v = vs")
        ax.axhline(p.static, color="0.5", ls="--", lw=0.8, label="Fs")
        ax.axhline(p.coulomb, color="0.5", ls=":", lw=0.8, label="Fc")
        ax.set_xlabel("force rate r [N/s]")
        ax.set_ylabel("break-away force [N]")
        ax.set_title("LuGre 1995, varying break-away force")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    else:
        a, b = fig.subplots(2, 1, sharex=True)
        a.plot(tr["t_s"], tr["x_m"], label="x")
        a.axhline(mt["setpoint_m"], color="0.5", ls="--", lw=0.8, label="set point")
        a.set_ylabel("position [m]")
        a.set_title(f"LuGre 1995, PID hunting: slips every {mt['slip_interval_settled_s']:.3f} s, "
                    f"rest offset {mt['rest_offset'] * 1e3:.2f} mm")
        b.plot(tr["t_s"], tr["v_m_per_s"], label="v [m/s]")
        b.plot(tr["t_s"], tr["u_N"], lw=0.8, label="u [N]")
        b.set_xlabel("time t [s]")
        for ax in (a, b):
            ax.legend(loc="upper right", fontsize=8)
            ax.grid(True, alpha=0.3)
    return fig


def _save_png(fig: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")


def reproduce_lugre1995(out_dir: str | Path, params: Lugre1995 | None = None, convergence: bool = True,
                        experiments: Sequence[str] | None = None, progress: Callable[[float, float], None] | None = None,
                        stop: StopRequest | None = None) -> dict[str, Any]:
    """Run the paper's experiments and write ``lugre1995.json``, ``<experiment>.csv`` and ``<experiment>.png``.

    ``params`` default :class:`Lugre1995` (the paper's values, timestep 1e-4 s); ``convergence``: also run
    everything at half the timestep and report each headline number's change (section ``convergence``);
    ``experiments``: a subset of :data:`EXPERIMENTS` (default all). Returns the JSON document. Bad input
    (parameters, experiment names, ``out_dir``) is refused with a one-line ScenarioError before anything
    is written; a run that diverges or is interrupted still writes ``lugre1995.json`` with what was
    finished and an ``unfinished`` section (where it stopped and why), then re-raises.

    ``progress(done, total)`` is told the work done in units of :data:`COST` (the half-timestep runs
    count twice); ``stop``: once ``stop.requested``, the running experiment stops within a few thousand
    steps and :class:`~actuator_bench.runs.stop.Interrupted` is raised (after ``lugre1995.json`` is written).
    """
    p = check_params(params if params is not None else Lugre1995())
    names = list(EXPERIMENTS) if experiments is None else list(experiments)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise ScenarioError("experiments", unknown[0], "one of " + ", ".join(EXPERIMENTS))
    out = Path(out_dir)
    ensure_writable_dir(out, create=True)
    doc: dict[str, Any] = {
        "paper": PAPER,
        "parameters": {f.name: getattr(p, f.name) for f in fields(p)},
        "units": {f.name: f.metadata["unit"] for f in fields(p)},
        "model": ("unit mass on a MuJoCo slide joint, implicitfast; friction: the bench's native LuGre element "
                  "(csrc/native.c ab_passive + ab_act_dyn, the same as plant.friction.model: lugre), sigma2 the "
                  "joint damper"),
        "record_convention": "the state at t and the forces computed from it (applied over the step from t)",
    }
    results: dict[str, Experiment] = {}
    stage = "?"
    total = sum(COST[n] for n in names) * (3.0 if convergence else 1.0)
    done = 0.0

    def stage_report(cost: float) -> Callable[[float], None]:
        base = done

        def report(fraction: float) -> None:
            if stop is not None and stop.requested:
                raise Interrupted(stop.signum or signal.SIGINT)
            if progress is not None:
                progress(base + cost * min(max(fraction, 0.0), 1.0), total)
        return report

    def staged(name: str, q: Lugre1995, cost: float) -> Experiment:
        nonlocal done
        report = stage_report(cost)
        report(0.0)
        token = _REPORT.set(report)
        try:
            e = EXPERIMENTS[name](q)
        finally:
            _REPORT.reset(token)
        done += cost
        return e

    try:
        for name in names:
            stage = name
            e = staged(name, p, COST[name])
            results[name] = e
            doc[name] = e.metrics
            _write_csv(out / f"{name}.csv", e.traces)
            _save_png(_figure(e, p), out / f"{name}.png")
        if convergence:
            half = replace(p, timestep=p.timestep / 2.0)
            conv: dict[str, Any] = {"timestep_s": p.timestep, "half_timestep_s": half.timestep}
            for name in names:
                stage = f"{name} at the half timestep"
                a, b = _key_numbers(results[name]), _key_numbers(staged(name, half, 2.0 * COST[name]))
                conv[name] = {k: {"timestep": a[k], "half_timestep": b[k],
                                  "change_rel": abs(a[k] - b[k]) / abs(b[k]) if b[k] != 0 else None,
                                  "change_abs": abs(a[k] - b[k])} for k in a}
            doc["convergence"] = conv
        native.verify()
    except BaseException as exc:   # interrupted or diverged: keep what was finished, say where it stopped
        doc["unfinished"] = {"stopped_in": stage, "reason": f"{type(exc).__name__}: {exc}",
                             "finished": list(results)}
        write_json(out / "lugre1995.json", doc)
        raise
    write_json(out / "lugre1995.json", doc)
    return doc
