"""The backlash-aware dual-encoder servo (dead-zone inverse + collocated servo + speed-gated integral): kind ``backlash_servo``.

A compensator that is stiff and precise without hunting against the reducer's stiction and the play
(issue 21, item 5; mechanism, derivation of the gains and the measured evidence: docs/compensators.md).
Units SI, torques and angles on the reducer output shaft, e = theta_load - theta_ref.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...errors import ScenarioError
from ...fields import param
from ..base import BuiltIn, ControllerContext, Kind, LinearLaw, Term, Tunable
from ..laws import dead_zone_inverse
from ..ops import FLOAT
from ..sensors import Measurement

__all__ = ["BacklashServoGains", "BacklashServo", "smooth_tustin_friction", "BACKLASH_SERVO_KIND"]


@dataclass(frozen=True)
class BacklashServoGains:
    """The backlash-aware dual-encoder servo (kind ``backlash_servo``): every gain derived from the nominal model
    unless set; the design constants chosen on the task suite (docs/compensators.md)."""

    load_hz: float | None = param(None, "Hz", "f_l of the load loop on the nominal load inertia J2: Kp = J2*w_l^2, "
                                              "Kd = 2*zeta_l*J2*w_l, w_l = 2*pi*f_l; null = a quarter of the nominal "
                                              "anti-resonance sqrt(K/J2)/(2*pi)", gt=0, le=1000, optional=True)
    load_zeta: float = param(1.0, "-", "zeta_l, damping ratio of the load loop", ge=0.01, le=10)
    motor_hz: float = param(20.0, "Hz", "f_m of the collocated servo on the nominal reducer-side inertia J1: "
                                        "k1 = J1*w_m^2, k2 = 2*zeta_m*J1*w_m", ge=0.1, le=200)
    motor_zeta: float = param(0.7, "-", "zeta_m, damping ratio of the collocated servo", ge=0.01, le=10)
    ki_ratio: float = param(0.3, "-", "the motor loop's integral gain Ki = ki_ratio*k1*w_l (0: no integral)", ge=0,
                            le=10)
    gate_speed: float | None = param(None, "rad/s", "v_g: the integral integrates only while |omega_ref| > v_g/2 (fully "
                                                    "above v_g) and the reducer is anchored to the load estimate below "
                                                    "v_g; null = the nominal Stribeck velocity 1/beta", ge=1e-6, le=100,
                                     optional=True)
    leak_tau: float = param(0.2, "s", "time constant of the integral's leak while gated off (>= the control period)", gt=0,
                            le=100)
    width_rest: float = param(2.0, "N*m", "width of the flank switch tanh(C*/w) with the reference at rest", gt=0,
                              le=1000)
    width_move: float = param(0.5, "N*m", "width of the flank switch while tracking (blended with the anchor weight)",
                              gt=0, le=1000)
    lead: float = param(0.01, "s", "the flank switch reads C* + lead*d(J2*alpha_ref)/dt (anticipates a flank change)",
                        ge=0, le=1)
    observer_hz: float | None = param(None, "Hz", "double pole of the load-velocity observer; null = 8 x the load "
                                                  "loop's w_l", gt=0, le=200, optional=True)
    chatter_budget: float = param(0.015, "-", "the flank switch is widened until k1*j0/w x the measured noise of C* "
                                              "stays below this fraction of the drive limit (0: off)", ge=0, le=1)
    noise_tau: float = param(0.5, "s", "averaging time of the noise estimate of C* (mean |second difference|; >= the "
                                       "control period)", gt=0, le=100)
    ff_gate: float = param(0.25, "-", "C* is fed forward only over the last ff_gate*j0 before the flank it calls for "
                                      "(measured by both encoders)", ge=0.01, le=1)
    impact_torque: float | None = param(None, "N*m", "the servo approaches at most at the speed whose impact transmits "
                                                     "this torque; null = the drive limit", gt=0, optional=True)
    ff_smooth: float = param(0.01, "rad/s", "width of the tanh that smooths the sign of the friction feed-forward",
                             gt=0, le=10)


def smooth_tustin_friction(op: Any, omega: Any, coulomb: float, stiction: float, viscous: float, stribeck: float,
                           width: float) -> Any:
    """Eq (2) with its sign smoothed: (alpha0 + alpha1*exp(-beta*|w|))*tanh(w/width) + alpha2*w  [N*m].

    ``omega`` [rad/s], ``width`` [rad/s] > 0; the alphas [N*m, N*m, N*m*s/rad] and beta [s/rad] as in
    :func:`~actuator_bench.control.laws.tustin_friction`, which it equals for |w| >> width.
    """
    return (coulomb + stiction * op.exp(-stribeck * abs(omega))) * op.tanh(omega / width) + viscous * omega


class BacklashServo(BuiltIn):
    """``backlash_servo``: C* for the load, the dead-zone inverse to place the reducer, a collocated servo to put it there.

    Every period (T the control period; J1 the nominal reducer-side inertia, J2 the nominal load
    inertia, K and j0 the nominal mesh stiffness and half play, F eq (2) with the nominal alphas):

    1. the torque the load needs (the load has no friction of its own):
       C* = clip(J2*alpha_ref - Kp*e - Kd*(w_hat - omega_ref), +-limit), w_hat from an observer
       J2*dw/dt = g*C* + l2*(theta_load - theta_hat), dtheta_hat/dt = w_hat + l1*(theta_load - theta_hat),
       g in [0, 1] the contact with the flank C* calls for, measured with both encoders
       (p = theta_motor/N - theta_load: g ramps from p*sign(C*) = j0/2 to j0);
    2. where the reducer must be to transmit it: p* = C_s/K + j0*tanh(C_s/w) (the smooth dead-zone
       inverse, :func:`~actuator_bench.control.laws.dead_zone_inverse`), C_s = C* + lead*d(J2*alpha_ref)/dt,
       w = b*width_rest + (1 - b)*width_move, widened to k1*j0*sigma_C/(chatter_budget*limit) by the
       measured noise sigma_C of C*;
    3. a servo on the motor encoder to theta_r* = theta_ref + p* + b*(theta_hat - theta_ref),
       omega_r* = omega_ref + b*(w_hat - omega_ref), b = 1 - min(1, |omega_ref|/v_g) (at rest the
       reducer follows the floating load):
       u = clip(g_ff*C* + J1*alpha_ref + F(omega_r*) + k2*(omega_r* + sat(k1/k2*er, v_imp) - omega_r) + Ki*I),
       er = theta_r* - theta_r, g_ff the contact over the last ff_gate*j0, v_imp = impact_torque/sqrt(K*J_eff);
    4. dI/dt = g_v*er - (1 - g_v)*I/leak_tau, g_v = clip((|omega_ref| - v_g/2)/(v_g/2), 0, 1), frozen
       where it would push the command further beyond the limit.
    """

    __slots__ = ("gear", "dt", "limit", "j1", "j2", "K", "j0", "a0", "a1", "a2", "beta", "ff_smooth", "kp", "kd",
                 "k1", "k2", "ki", "v_gate", "v_imp", "width_rest", "width_move", "lead", "noise_a", "noise_gain",
                 "leak_rate", "ff_gate", "l1", "l2",
                 "started", "th_hat", "w_hat", "c1", "c2", "n_c", "c_noise", "cref_prev", "integral", "c_star",
                 "p_star", "anchor", "u")
    SIGNAL_NAMES: tuple[str, ...] = ("c_star", "p_star", "anchor", "integral", "load_velocity_hat", "c_noise")

    def __init__(self, ctx: ControllerContext) -> None:
        g = ctx.section(BacklashServoGains)
        nom = ctx.nominal
        self.op = FLOAT
        self.gear = ctx.gear_ratio
        self.dt = ctx.control_period
        self.limit = ctx.torque_limit
        self.j1 = nom.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count)
        self.j2 = nom.load_inertia
        self.K = nom.backlash.stiffness
        self.j0 = nom.backlash.half_width
        f = nom.friction
        self.a0, self.a1, self.a2, self.beta = f.coulomb, f.stiction, f.viscous, f.stribeck
        self.ff_smooth = g.ff_smooth
        wl = load_omega(ctx)
        self.kp = self.j2 * wl * wl
        self.kd = 2.0 * g.load_zeta * self.j2 * wl
        wm = 2.0 * math.pi * g.motor_hz
        self.k1 = self.j1 * wm * wm
        self.k2 = 2.0 * g.motor_zeta * self.j1 * wm
        self.ki = g.ki_ratio * self.k1 * wl
        self.v_gate = g.gate_speed if g.gate_speed is not None else 1.0 / f.stribeck
        j_eff = self.j1 * self.j2 / (self.j1 + self.j2)
        self.v_imp = (g.impact_torque if g.impact_torque is not None else self.limit) / math.sqrt(self.K * j_eff)
        self.width_rest, self.width_move, self.lead = g.width_rest, g.width_move, g.lead
        self.noise_a = self.dt / g.noise_tau
        # sigma_C = sqrt(pi/2)/sqrt(6) * mean|second difference| (white noise); width >= k1*j0*sigma_C/(budget*limit)
        self.noise_gain = (self.k1 * self.j0 * math.sqrt(math.pi / 2.0) / math.sqrt(6.0) / (g.chatter_budget * self.limit)
                           if g.chatter_budget > 0 else 0.0)
        self.leak_rate = self.dt / g.leak_tau
        self.ff_gate = g.ff_gate
        wo = 2.0 * math.pi * g.observer_hz if g.observer_hz is not None else 8.0 * wl
        self.l1, self.l2 = 2.0 * wo, wo * wo
        self.started = 0.0
        self.th_hat = 0.0
        self.w_hat = 0.0
        self.c1 = self.c2 = 0.0
        self.n_c = 0.0
        self.c_noise = 0.0
        self.cref_prev = 0.0
        self.integral = 0.0
        self.c_star = self.p_star = self.anchor = self.u = 0.0

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> BacklashServo:
        return cls(ctx)

    def update(self, meas: Measurement) -> Any:
        op = self.op
        dt, j0 = self.dt, self.j0
        started = self.started > 0.0
        th_hat = op.where(started, self.th_hat, meas.theta_load)
        w_hat = self.w_hat
        th_r = meas.theta_motor / self.gear
        w_r = meas.omega_motor / self.gear
        e = meas.theta_load - meas.theta_ref
        # 1. the torque the load needs
        c = op.clip(self.j2 * meas.alpha_ref - self.kp * e - self.kd * (w_hat - meas.omega_ref), -self.limit, self.limit)
        # the regime: b = 1 with the reference at rest, 0 above the gate speed
        b = 1.0 - op.clip(abs(meas.omega_ref) / self.v_gate, 0.0, 1.0)
        width = b * self.width_rest + (1.0 - b) * self.width_move
        # the white noise of C* (its second difference) -> the narrowest flank switch that does not chatter
        d2 = c - 2.0 * self.c1 + self.c2
        c_noise = op.where(self.n_c >= 2.0, self.c_noise + self.noise_a * (abs(d2) - self.c_noise), self.c_noise)
        noise_width = self.noise_gain * c_noise
        width = op.where(noise_width > width, noise_width, width)
        # 2. the reducer's place in the play that transmits it
        cref = self.j2 * meas.alpha_ref
        dcref = op.where(started, (cref - self.cref_prev) / dt, 0.0)
        ps = dead_zone_inverse(c + self.lead * dcref, self.K, j0, width)
        # 3. the collocated servo, anchored to the reference while tracking and to the load estimate at rest
        th_rs = meas.theta_ref + ps + b * (th_hat - meas.theta_ref)
        w_rs = meas.omega_ref + b * (w_hat - meas.omega_ref)
        er = th_rs - th_r
        # the contact with the flank C* calls for, from both encoders (0 in the play, 1 on the flank)
        d = (th_r - meas.theta_load) * op.where(c > 0.0, 1.0, -1.0)
        gate = op.clip((d - 0.5 * j0) / (0.5 * j0), 0.0, 1.0)
        fg = self.ff_gate
        gate_ff = op.clip((d - (1.0 - fg) * j0) / (fg * j0), 0.0, 1.0)
        v_pos = op.clip(self.k1 / self.k2 * er, -self.v_imp, self.v_imp)
        f_ff = smooth_tustin_friction(op, w_rs, self.a0, self.a1, self.a2, self.beta, self.ff_smooth)
        u_free = gate_ff * c + self.j1 * meas.alpha_ref + f_ff + self.k2 * (w_rs + v_pos - w_r)
        # 4. the speed-gated leaky integral, frozen where it would push further beyond the limit
        v = self.v_gate
        g_v = op.clip((abs(meas.omega_ref) - 0.5 * v) / (0.5 * v), 0.0, 1.0)
        integral = self.integral * (1.0 - (1.0 - g_v) * self.leak_rate) + g_v * er * dt
        u_try = u_free + self.ki * integral
        hold = (abs(u_try) > self.limit) & (u_try * er > 0.0)
        integral = op.where(hold, self.integral, integral)
        u = op.clip(u_free + self.ki * integral, -self.limit, self.limit)
        # the load observer, driven by C* only where the reducer is on the flank C* calls for
        r = meas.theta_load - th_hat
        self.th_hat = th_hat + dt * (w_hat + self.l1 * r)
        self.w_hat = w_hat + dt * (gate * c / self.j2 + self.l2 * r)
        self.c2, self.c1 = self.c1, c
        self.n_c = op.where(self.n_c >= 2.0, 2.0, self.n_c + 1.0)
        self.c_noise = c_noise
        self.cref_prev = cref
        self.started = self.started * 0.0 + 1.0   # (an array stays an array in a batch)
        self.integral = integral
        self.c_star, self.p_star, self.anchor, self.u = c, ps, b, u
        return u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.c_star, self.p_star, self.anchor, self.integral, self.w_hat, self.c_noise)


def load_omega(ctx: ControllerContext) -> float:
    """w_l [rad/s]: 2*pi*``load_hz``, or a quarter of the nominal anti-resonance sqrt(K/J2) (``pid``'s rule)."""
    f = ctx.section(BacklashServoGains).load_hz
    return 2.0 * math.pi * f if f is not None else math.sqrt(ctx.nominal.backlash.stiffness / ctx.nominal.load_inertia) / 4.0


#: what the load-encoder loop below leaves out
_LEFT_OUT = ("the collocated servo on the motor encoder (k1, k2, Ki: a second measured output), which is the stiff "
             "loop, and the mesh's reference anchoring through it",
             "the smooth dead-zone inverse placing the reducer (switching on the flank)",
             "the contact-gated load-velocity observer (its w_hat replaces the measured velocity)",
             "the speed-gated integral and the anchoring to the load estimate at rest")


def _linear(ctx: ControllerContext) -> LinearLaw:
    """Its load loop C* = Kp*e + Kd*e_dot on the load encoder (the observer's velocity taken as the measured one) - not
    the loop it closes: its stiff loop is collocated on the motor encoder, a second output the single-output model
    u = -C(z)*y does not hold, so it is marked not covered (analyze's verdict stays conservative)."""
    wl = load_omega(ctx)
    g = ctx.section(BacklashServoGains)
    j2 = ctx.nominal.load_inertia
    kp, kd = j2 * wl * wl, 2.0 * g.load_zeta * j2 * wl
    return LinearLaw((Term("y", kp), Term("v", kd)), {"kp": kp, "kd": kd}, ("Kp", "Kd*v"), _LEFT_OUT, covered=False)


def _check(ctx: ControllerContext) -> None:
    """The default gate speed, the nominal Stribeck velocity 1/beta, lies in gate_speed's own range (1e-6 to 100 rad/s:
    beta from 0.01 to 1e6 s/rad), or a gate_speed is set; the impact speed limit's K*J_eff is not 0; the two time
    constants are not shorter than the control period (a discrete leak or average faster than one period is unstable)."""
    g = ctx.section(BacklashServoGains)
    beta = ctx.nominal.friction.stribeck
    if g.gate_speed is None and not 0.01 <= beta <= 1e6:
        raise ScenarioError("nominal.friction.stribeck", beta,
                            "0.01 to 1e6 s/rad for backlash_servo's default gate speed 1/beta (1e-6 to 100 rad/s), or set "
                            "controller.backlash_servo.gate_speed")
    nom = ctx.nominal
    j1 = nom.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count)
    if not math.sqrt(nom.backlash.stiffness * (j1 * nom.load_inertia / (j1 + nom.load_inertia))) > 0:
        raise ScenarioError("nominal.backlash.stiffness", nom.backlash.stiffness,
                            "a stiffness whose impact speed limit is defined for backlash_servo: K*J1*J2/(J1 + J2) > 0 "
                            "in double precision")
    for name in ("leak_tau", "noise_tau"):
        value = getattr(g, name)
        if value < ctx.control_period:
            raise ScenarioError(f"controller.backlash_servo.{name}", value,
                                f">= the control period {ctx.control_period:g} s")


_NAME = "backlash_servo"
_FIELDS = tuple(BacklashServoGains.__dataclass_fields__)

#: the load loop's and the servo's bandwidths (log), the integral's ratio, the switch widths (log) and the lead
_TUNABLE = (Tunable(f"{_NAME}.load_hz", 0.2, 5.0, True), Tunable(f"{_NAME}.motor_hz", 5.0, 60.0, True),
            Tunable(f"{_NAME}.ki_ratio", 0.0, 1.0, False), Tunable(f"{_NAME}.width_rest", 0.2, 20.0, True),
            Tunable(f"{_NAME}.width_move", 0.05, 5.0, True), Tunable(f"{_NAME}.lead", 0.0, 0.05, False))

BACKLASH_SERVO_KIND = Kind(
    name=_NAME, controller=BacklashServo, family="compensator", sections=((_NAME, BacklashServoGains),),
    reads=tuple(f"{_NAME}.{n}" for n in _FIELDS),
    linear=_linear, check=_check, tunable=_TUNABLE,
    law="backlash-aware dual-encoder servo: C* for the frictionless load (observer gated by the measured contact), the "
        "smooth dead-zone inverse places the reducer, a 20 Hz collocated servo on the motor encoder puts it there "
        "(anchored to the load estimate at rest), integral only above the Stribeck velocity")
