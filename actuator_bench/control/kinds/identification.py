"""The identification experiment: kind ``identification``, not a tracking controller.

It ignores the reference and makes the reducer follow a designed profile (:class:`ExperimentPlan`), so
that ``actuator-bench identify`` (:mod:`actuator_bench.studies.identify`) can estimate friction, play,
stiffness and inertias from what it measured and commanded. An experiment kind: ``compare`` leaves it
out of its default variants, ``analyze`` has no loop for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...errors import ScenarioError
from ...fields import param
from ..base import BuiltIn, ControllerContext, ControllerKeys, Kind, NoLinearModel
from ..laws import tustin_friction
from ..ops import FLOAT
from ..sensors import Measurement

__all__ = ["IdentificationExperiment", "ExperimentPlan", "experiment_plan", "Identification", "smoothstep5",
           "smoothstep5_slope", "CONTACT_DAMPING", "IDENTIFICATION_KIND"]


@dataclass(frozen=True)
class IdentificationExperiment:
    """The identification experiment of ``actuator-bench identify`` (kind ``identification``,
    :mod:`actuator_bench.studies.identify`).

    A servo on the motor encoder makes the reducer follow a designed profile: plateaus of constant
    velocity, ``max_velocity`` down to ``min_velocity`` forward (log-spaced, ``levels`` of them),
    a slow reversal, ``min_velocity`` up to ``max_velocity`` backward, a stop. During the last
    backward plateau the reducer oscillates inside the measured play while the load coasts (the
    reducer-side inertia alone). Each change of plateau is a quintic smoothstep of ``ramp_time``.
    """

    max_velocity: float = param(1.0, "rad/s", "fastest plateau velocity, output shaft", gt=0, le=20)
    min_velocity: float = param(0.01, "rad/s", "slowest plateau velocity, output shaft (the Stribeck curve is resolved "
                                               "only above it)", gt=0)
    levels: int = param(8, "-", "plateau velocities per direction, log-spaced from max_velocity to min_velocity", ge=2,
                        le=40)
    ramp_time: float = param(0.4, "s", "duration of each velocity change (quintic smoothstep)", gt=0, le=10)
    plateau_time: float = param(1.0, "s", "duration of each constant-velocity plateau", gt=0, le=60)
    bandwidth_hz: float = param(10.0, "Hz", "servo bandwidth on the nominal reducer-side inertia J_r: Kp = J_r*w^2, "
                                            "Kd = 2*J_r*w (w = 2*pi*f), plus load-velocity damping for the load in contact",
                                gt=0, le=100)
    gap_frequency: float = param(20.0, "Hz", "frequency of the reducer oscillation inside the play", gt=0, le=100)
    gap_amplitude: float = param(0.5, "-", "its amplitude as a fraction of the half-width the servo measured on the "
                                           "plateaus", gt=0, lt=1)
    gap_time: float = param(2.0, "s", "duration of the oscillation inside the play", gt=0, le=60)


def smoothstep5(x: Any) -> Any:
    """The quintic smoothstep 10x^3 - 15x^4 + 6x^5 of x in [0, 1] (0 and 1 with zero slope and curvature)."""
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def smoothstep5_slope(x: Any) -> Any:
    """d/dx of :func:`smoothstep5`: 30x^2(1 - x)^2 (peak 1.875 at x = 0.5)."""
    y = 1.0 - x
    return 30.0 * x * x * y * y


@dataclass(frozen=True)
class ExperimentPlan:
    """The timing and velocities of the identification experiment (what the estimator needs to find each phase).

    Steps i = 0 .. 2*levels, each ``ramp_time`` + ``plateau_time`` [s] long: a smoothstep from the
    previous plateau velocity to :meth:`plateau_velocity` (i), then that velocity held. Forward
    max_velocity ... min_velocity (i < levels), backward -min_velocity ... -max_velocity, then 0
    (i = 2*levels). The last backward plateau (-max_velocity) is extended by the gap phase, from
    :attr:`gap_start` to :attr:`gap_end`: ``center_time`` to bring the reducer to the middle of the
    measured play (relative to the coasting load), ``gap_time`` of oscillation at ``gap_frequency``
    [Hz] (faded in and out over :attr:`envelope_time`), ``center_time`` back to the flank, and
    ``settle_time`` at -max_velocity before the stop.
    """

    levels: int
    max_velocity: float
    min_velocity: float
    ramp_time: float
    plateau_time: float
    gap_frequency: float
    gap_amplitude: float
    gap_time: float
    center_time: float = 0.3
    settle_time: float = 0.5

    @property
    def step_time(self) -> float:
        """One ramp plus one plateau [s]."""
        return self.ramp_time + self.plateau_time

    @property
    def steps(self) -> int:
        """Number of steps, 2*levels + 1 (the last one comes to rest)."""
        return 2 * self.levels + 1

    @property
    def log_ratio(self) -> float:
        """ln of the ratio between neighbouring plateau speeds (< 0)."""
        return math.log(self.min_velocity / self.max_velocity) / (self.levels - 1)

    @property
    def gap_start(self) -> float:
        """Start of the gap phase, the end of the plateau at -max_velocity as planned [s]."""
        return 2 * self.levels * self.step_time

    @property
    def gap_end(self) -> float:
        """End of the gap phase, after ``settle_time`` back on the flank at -max_velocity [s]."""
        return self.gap_start + 2.0 * self.center_time + self.gap_time + self.settle_time

    @property
    def envelope_time(self) -> float:
        """Fade-in and fade-out of the oscillation: two periods [s]."""
        return 2.0 / self.gap_frequency

    @property
    def oscillation(self) -> tuple[float, float]:
        """(start, end) of the oscillation at full amplitude [s]."""
        a = self.gap_start + self.center_time
        b = a + self.gap_time
        return a + self.envelope_time, b - self.envelope_time

    @property
    def duration(self) -> float:
        """End of the experiment: the stop and its rest after the gap phase [s]."""
        return self.gap_end + self.step_time

    def plateau_velocity(self, i: int) -> float:
        """Velocity of plateau i [rad/s] (0 before the first and from 2*levels on)."""
        n = self.levels
        if i < 0 or i >= 2 * n:
            return 0.0
        if i < n:
            return self.max_velocity * math.exp(i * self.log_ratio)
        return -self.max_velocity * math.exp((2 * n - 1 - i) * self.log_ratio)

    def step_start(self, i: int) -> float:
        """Start of the ramp of step i [s]."""
        return i * self.step_time + (self.gap_end - self.gap_start if i >= 2 * self.levels else 0.0)

    def plateau(self, i: int) -> tuple[float, float]:
        """(start, end) of plateau i [s], without the gap phase."""
        a = self.step_start(i) + self.ramp_time
        return a, a + self.plateau_time

def experiment_plan(section: ControllerKeys) -> ExperimentPlan:
    """The :class:`ExperimentPlan` of a controller section's ``identification`` keys."""
    g = section.section(IdentificationExperiment)
    return ExperimentPlan(g.levels, g.max_velocity, g.min_velocity, g.ramp_time, g.plateau_time, g.gap_frequency,
                          g.gap_amplitude, g.gap_time)


#: damping ratio of the identification servo on the whole train (load in contact), through the load-velocity term
CONTACT_DAMPING = 1.5


class Identification(BuiltIn):
    """``identification``: a servo on the motor encoder driving the reducer through :class:`ExperimentPlan`.

    U = clip(use_ff*J*a* + F_nom(w*) + Kp*(theta* - theta_r) + Kd*(w* - w_r) + Kd_L*(w* - w_load), +-limit),
    theta_r = theta_motor/gear_ratio, w_r = omega_motor/gear_ratio (the bench's velocity estimate).
    Kp = J_r*w_b^2 and Kd = 2*J_r*w_b are critically damped on the nominal reducer-side inertia J_r
    (w_b = 2*pi*bandwidth_hz: the reducer alone, while the load floats in the play); the load-velocity
    term Kd_L = 2*1.5*sqrt(Kp*J) - Kd damps the whole train (J = nominal total inertia) while a ramp
    pushes the load (faded out over 0.1 s after it; off on the plateaus and in the gap phase). The
    oscillation's velocity amplitude is kept below 0.7*max_velocity (the reducer never reverses).
    J*a* uses J (J_r in the gap phase); F_nom is eq (2) with the
    nominal alphas. The profile (theta*, w*, a*) of the plateaus is computed from time alone (theta*
    integrated from the first reading, restarted from the reading at the end of each ramp). During the
    plateaus the servo records the outermost measured deflection theta_load - theta_r (low-passed,
    10 ms) on each flank; in the gap phase
    it moves the reducer to the middle between them, relative to an alpha-beta tracker of the load
    reading (5 Hz, no lag at constant velocity), and oscillates it by gap_amplitude times the measured
    half-width, with the friction feed-forward there taken from its own mean command on the plateau
    before. Everything it uses is a measurement, its own command, the nominal model or the nameplate.
    """

    __slots__ = ("gear", "dt", "limit", "kp", "kd", "kd_load", "j_contact", "j_free", "use_ff", "a0", "a1", "a2",
                 "beta", "vmax", "lnr", "levels", "ts", "tr", "tp", "t_gap", "t_gap_end", "t_center", "t_osc0",
                 "t_osc1", "t_env", "amp_frac", "wg", "cos_w", "sin_w", "trk1", "trk2", "started", "theta_prof",
                 "omega_prev", "s", "c", "load_x", "load_v", "d_lp", "d_gain", "max_p", "cnt_p", "min_m", "cnt_m",
                 "x_prev", "sum_u", "cnt_u", "theta_star", "omega_star", "u")
    SIGNAL_NAMES: tuple[str, ...] = ("reducer_reference", "reducer_velocity_reference")

    def __init__(self, ctx: ControllerContext) -> None:
        self.op = FLOAT
        plan = experiment_plan(ctx.controller)
        nom = ctx.nominal
        jr = nom.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count)
        jt = ctx.total_inertia
        wb = 2.0 * math.pi * ctx.section(IdentificationExperiment).bandwidth_hz
        self.gear = ctx.gear_ratio
        self.dt = ctx.control_period
        self.limit = ctx.torque_limit
        self.kp = jr * wb * wb
        self.kd = 2.0 * jr * wb
        self.kd_load = max(2.0 * CONTACT_DAMPING * math.sqrt(self.kp * jt) - self.kd, 0.0)
        self.j_contact = jt
        self.j_free = jr
        self.use_ff = 1.0 if ctx.controller.acceleration_feedforward else 0.0
        f = nom.friction
        self.a0, self.a1, self.a2, self.beta = f.coulomb, f.stiction, f.viscous, f.stribeck
        self.vmax = plan.max_velocity
        self.lnr = plan.log_ratio
        self.levels = plan.levels
        self.ts, self.tr, self.tp = plan.step_time, plan.ramp_time, plan.plateau_time
        self.t_gap, self.t_gap_end, self.t_center = plan.gap_start, plan.gap_end, plan.center_time
        self.t_osc0 = plan.gap_start + plan.center_time
        self.t_osc1 = self.t_osc0 + plan.gap_time
        self.t_env = plan.envelope_time
        self.amp_frac = plan.gap_amplitude
        self.wg = 2.0 * math.pi * plan.gap_frequency
        self.cos_w, self.sin_w = math.cos(self.wg * self.dt), math.sin(self.wg * self.dt)
        wt = 2.0 * math.pi * 5.0          # the load tracker's bandwidth [rad/s]
        self.trk1, self.trk2 = 2.0 * wt * self.dt, wt * wt * self.dt
        self.started = 0.0
        self.theta_prof = 0.0
        self.omega_prev = 0.0
        self.s, self.c = 0.0, 1.0
        self.load_x = self.load_v = 0.0
        self.d_lp = 0.0
        self.d_gain = 1.0 - math.exp(-self.dt / 0.01)
        self.max_p, self.min_m = -1.0e9, 1.0e9
        self.cnt_p = self.cnt_m = 0.0
        self.x_prev = 0.0
        self.sum_u = self.cnt_u = 0.0
        self.theta_star = self.omega_star = 0.0
        self.u = 0.0

    def _plateau(self, i: Any) -> Any:
        """Plateau velocity of step i [rad/s] (i clipped to -1 .. 2*levels: 0 outside the plateaus)."""
        op = self.op
        n = self.levels
        i = op.clip(i, -1.0, 2.0 * n)
        fwd = self.vmax * op.exp(i * self.lnr)
        bwd = -self.vmax * op.exp((2.0 * n - 1.0 - i) * self.lnr)
        return op.where(i < 0.0, 0.0, op.where(i < n, fwd, op.where(i < 2.0 * n, bwd, 0.0)))

    def update(self, meas: Measurement) -> Any:
        op = self.op
        t = meas.time
        gear = self.gear
        th_r = meas.theta_motor / gear
        om_r = meas.omega_motor / gear
        th_l = meas.theta_load
        dth = th_l - th_r
        first = self.started == 0.0
        in_gap = (t >= self.t_gap) & (t < self.t_gap_end)
        # --- plateaus: the profile from time alone (the gap phase holds the -max_velocity plateau)
        t_eff = op.where(t < self.t_gap, t, op.where(in_gap, self.t_gap - 0.5 * self.tp, t - (self.t_gap_end - self.t_gap)))
        i = op.floor(t_eff / self.ts) * 1.0
        x = op.clip((t_eff - i * self.ts) / self.tr, 0.0, 1.0)
        p0, p1 = self._plateau(i - 1.0), self._plateau(i)
        w_f = p0 + (p1 - p0) * smoothstep5(x)
        a_f = (p1 - p0) * smoothstep5_slope(x) / self.tr
        # the position reference restarts from the reading when a ramp ends: no catch-up after the ramp
        # (a catch-up would push the load off the flank it rests on with a relative velocity)
        theta_prof = op.where(first, th_r, self.theta_prof + 0.5 * self.dt * (self.omega_prev + w_f))
        theta_prof = op.where((x >= 1.0) & (self.x_prev < 1.0), th_r, theta_prof)
        self.theta_prof, self.omega_prev, self.x_prev = theta_prof, w_f, x
        # --- the flanks: the outermost low-passed (10 ms) deflection over each plateau (from 15 % of it on), by
        # the side the load rests on: a plateau starts with the load on its flank, it may drift off it, never past
        d_lp = op.where(first, dth, self.d_lp + self.d_gain * (dth - self.d_lp))
        self.d_lp = d_lp
        n2 = 2.0 * self.levels
        into = t_eff - i * self.ts - self.tr
        on = (into >= 0.15 * self.tp) & (i <= n2) & (t < self.t_gap) | (t >= self.t_gap_end) & (into >= 0.15 * self.tp)
        on_p = on & (i >= 1.0) & (i <= n2 - 1.0)        # after a deceleration: the load ahead
        on_m = on & ((i == 0.0) | (i == n2))             # after an acceleration: the load behind
        self.max_p = op.where(on_p & (d_lp > self.max_p), d_lp, self.max_p)
        self.min_m = op.where(on_m & (d_lp < self.min_m), d_lp, self.min_m)
        self.cnt_p = self.cnt_p + op.where(on_p, 1.0, 0.0)
        self.cnt_m = self.cnt_m + op.where(on_m, 1.0, 0.0)
        # the friction at -max_velocity as measured: the mean command over the second half of that plateau
        w_u = op.where((into >= 0.5 * self.tp) & (i == n2 - 1.0) & (t < self.t_gap), 1.0, 0.0)
        self.sum_u, self.cnt_u = self.sum_u + w_u * self.u, self.cnt_u + w_u
        f_meas = self.sum_u / op.where(self.cnt_u > 0.0, self.cnt_u, 1.0)
        seen = (self.cnt_p > 0.0) & (self.cnt_m > 0.0)
        center = op.where(seen, 0.5 * (self.max_p + self.min_m), 0.0)
        half = op.where(seen, 0.5 * (self.max_p - self.min_m), 0.0)
        amp = self.amp_frac * op.where(half > 0.0, half, 0.0)
        # and small enough that the reducer never reverses (0.7*max_velocity of velocity amplitude): it slides
        # one way throughout, no stiction in the oscillation
        amp = op.where(amp * self.wg > 0.7 * self.vmax, 0.7 * self.vmax / self.wg, amp)
        # --- the coasting load: alpha-beta tracker of its reading (no lag at constant velocity)
        pred = self.load_x + self.dt * self.load_v
        r = th_l - pred
        self.load_x = op.where(first, th_l, pred + self.trk1 * r)
        self.load_v = op.where(first, 0.0 * th_l, self.load_v + self.trk2 * r)
        # --- the gap phase: the reducer to the middle of the play, relative to the load, and oscillating there
        s, c = self.s, self.c
        self.s, self.c = s * self.cos_w + c * self.sin_w, c * self.cos_w - s * self.sin_w
        b = smoothstep5(op.clip((t - self.t_gap) / self.t_center, 0.0, 1.0)) * \
            smoothstep5(op.clip((self.t_osc1 + self.t_center - t) / self.t_center, 0.0, 1.0))
        env = smoothstep5(op.clip((t - self.t_osc0) / self.t_env, 0.0, 1.0)) * \
            smoothstep5(op.clip((self.t_osc1 - t) / self.t_env, 0.0, 1.0))
        a_env = amp * env
        th_g = theta_prof + b * (self.load_x - center - theta_prof) + a_env * s
        w_g = w_f + a_env * self.wg * c
        al_g = -a_env * self.wg * self.wg * s
        th_star = op.where(in_gap, th_g, theta_prof)
        w_star = op.where(in_gap, w_g, w_f)
        al_star = op.where(in_gap, al_g, a_f)
        j_ff = op.where(in_gap, self.j_free, self.j_contact) * self.use_ff
        # load-velocity damping while the load is pushed: during a ramp, faded out over 0.1 s after it (on a plateau
        # the load floats and the term would only feed the load encoder's noise to the reducer)
        fade = 1.0 - smoothstep5(op.clip((t_eff - i * self.ts - self.tr) / 0.1, 0.0, 1.0))
        kd_l = op.where(in_gap, 0.0, self.kd_load * fade)
        # friction feed-forward: eq (2) with the nominal alphas; in the gap phase the measured friction at the
        # plateau plus the nominal slope (a nominal error there would offset the reducer from the play's middle)
        f_ff = op.where(in_gap, f_meas + self.a2 * (w_star - w_f), tustin_friction(w_star, self.a0, self.a1, self.a2,
                                                                                     self.beta))
        u = (j_ff * al_star + f_ff
             + self.kp * (th_star - th_r) + self.kd * (w_star - om_r) + kd_l * (w_star - meas.omega_load))
        self.started = 1.0 + 0.0 * t
        self.theta_star, self.omega_star = th_star, w_star
        self.u = op.clip(u, -self.limit, self.limit)
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.theta_star, self.omega_star)

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> Identification:
        return cls(ctx)


def _check(ctx: ControllerContext) -> None:
    g = ctx.section(IdentificationExperiment)
    if not g.min_velocity < g.max_velocity:
        raise ScenarioError("controller.identification.min_velocity", g.min_velocity,
                            f"less than controller.identification.max_velocity = {g.max_velocity:g} rad/s")


def _linear(ctx: ControllerContext) -> NoLinearModel:
    return NoLinearModel(f"a tracking controller: {ctx.controller.kind} is the experiment of `actuator-bench identify`, "
                         "which has no loop to analyse")


IDENTIFICATION_KIND = Kind(
    name="identification", controller=Identification, family="experiment", experiment=True,
    sections=(("identification", IdentificationExperiment),),
    reads=("acceleration_feedforward",) + tuple(f"identification.{n}" for n in IdentificationExperiment.__dataclass_fields__),
    linear=_linear, check=_check,
    law="the identification experiment of actuator-bench identify: a servo on the motor encoder through plateaus of "
        "constant velocity, a reversal and an oscillation inside the play")
