"""The PID with anti-windup, tuned by rule on the nominal model: kinds ``pid`` and ``pid_ff`` (+ friction feed-forward).

A triple closed-loop pole at -2*pi*``controller.pid.bandwidth_hz`` on the nominal rigid inertia
(default: a quarter of the nominal anti-resonance frequency); the command clipped at the drive's limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...errors import ScenarioError
from ...fields import DBL_MAX, param
from ..base import ControllerContext, Kind, LinearLaw, Term, Tunable
from ..laws import tustin_friction
from ..nominal import NominalModel
from ..sensors import Measurement
from .pd import FEEDFORWARD_LEFT_OUT, CoulombFF

__all__ = ["PIDTuning", "PID", "PIDFF", "pid_gains", "pid_bandwidth", "PID_KIND", "PID_FF_KIND"]


@dataclass(frozen=True)
class PIDTuning:
    """Tuning of ``pid``/``pid_ff``: a triple closed-loop pole at -2*pi*bandwidth_hz on the nominal rigid model."""

    bandwidth_hz: float | None = param(None, "Hz", "closed-loop bandwidth f_c: Kp = 3*J*w^2, Ki = J*w^3, Kd = 3*J*w with "
                                                  "w = 2*pi*f_c and J the nominal total inertia (load + reducer + reflected "
                                                  "rotors); null = a quarter of the nominal anti-resonance frequency "
                                                  "sqrt(K/J_load)/(2*pi)", gt=0, optional=True)


class PIDFF(CoulombFF):
    """``pid_ff``: PID with conditional-integration anti-windup and the friction feed-forward; clipped to the drive limit.

    U = clip(-Kp*e - Kd*e_dot - Ki*integral(e) + I*theta_dd_d + use_f*F(omega_ref), +-torque_limit),
    F = eq (2) with the nominal alphas and beta (``pid_ff``; ``pid`` has use_f = 0). The integral is
    frozen while the unclipped command is beyond the limit and e would push it further.

    Tuning rule (:func:`pid_gains`, :func:`pid_bandwidth`, key ``controller.pid.bandwidth_hz``): a
    triple closed-loop pole at -omega_c on the nominal rigid model J*theta_dd = U with
    J = :attr:`ControllerContext.total_inertia` (load + reducer + reflected rotors, as the gear
    train moves in contact); omega_c by default a quarter of the nominal anti-resonance frequency.
    Friction and backlash are left to the feedback (and, for ``pid_ff``, to the feed-forward).
    """

    __slots__ = ("ki", "limit", "dt", "integral")

    def __init__(self, kp: float, ki: float, kd: float, inertia: float, limit: float, dt: float,
                 nominal: NominalModel, use_f: bool) -> None:
        super().__init__(kp, kd, inertia, nominal, use_f)
        self.ki = ki
        self.limit = limit
        self.dt = dt
        self.integral = 0.0

    def update(self, meas: Measurement) -> Any:
        self.f_hat = tustin_friction(meas.omega_ref, self.a0, self.a1, self.a2, self.beta) * self.use_f
        u_free = self.pd_law(meas) + self.f_hat
        e = self.e
        step = e * self.dt
        integral = self.integral
        u = u_free - self.ki * (integral + step)
        lim = self.limit
        # anti-windup: no integration where it would push further into the limit, i.e. where
        # |u| > lim with u and e of opposite signs; step - step*hold is step or 0.0 (hold is a bool)
        hold = (abs(u) > lim) & (u * e < 0.0)
        integral = integral + (step - step * hold)
        self.integral = integral
        self.u = self.op.clip(u_free - self.ki * integral, -lim, lim)
        return self.u


    @classmethod
    def from_context(cls, ctx: ControllerContext) -> PIDFF:
        kp, ki, kd = pid_gains(ctx.total_inertia, pid_bandwidth(ctx))
        return cls(kp, ki, kd, ctx.feedforward_inertia, ctx.torque_limit, ctx.control_period, ctx.nominal,
                   cls.USE_FRICTION and ctx.controller.use_friction_hat)

    #: the friction feed-forward is on (with controller.use_friction_hat)
    USE_FRICTION = True


class PID(PIDFF):
    """``pid``: the PID without a friction model (use_f = 0), so it reports no friction signal."""

    __slots__ = ()
    SIGNAL_NAMES: tuple[str, ...] = ()
    USE_FRICTION = False

    def signal_values(self) -> tuple[Any, ...]:
        return ()


def pid_gains(inertia: float, omega_c: float) -> tuple[float, float, float]:
    """(Kp, Ki, Kd) placing a triple pole at -omega_c [rad/s] for J = ``inertia`` [kg*m^2].

    (J s^2 + Kd s + Kp) s + Ki = J (s + w)^3  =>  Kp = 3 J w^2, Ki = J w^3, Kd = 3 J w.

    >>> pid_gains(1.0, 2.0)
    (12.0, 8.0, 6.0)
    """
    return 3.0 * inertia * omega_c ** 2, inertia * omega_c ** 3, 3.0 * inertia * omega_c


def pid_bandwidth(ctx: ControllerContext) -> float:
    """omega_c [rad/s]: 2*pi*``controller.pid.bandwidth_hz``, or by default a quarter of the nominal anti-resonance
    frequency sqrt(K/J_load) of the two-mass drive train (the load swinging against the gear in contact).

    The default is the drive engineer's rule of thumb for a position loop around a compliant gear with
    play: keep the closed-loop bandwidth well below the anti-resonance, where the load starts to
    swing against the reducer and, with backlash, to hammer from flank to flank. It uses the nominal
    model only (``nominal.backlash.stiffness``, ``nominal.load_inertia``).

    >>> from actuator_bench.config.context import context_of
    >>> from actuator_bench.config.scenario import load_scenario
    >>> round(pid_bandwidth(context_of(load_scenario("paper_simulation", ["controller.kind=pid"]))), 4)  # sqrt(1e4/10.77)/4
    7.6178
    """
    f = ctx.section(PIDTuning).bandwidth_hz
    if f is not None:
        return 2.0 * math.pi * f
    return math.sqrt(ctx.nominal.backlash.stiffness / ctx.nominal.load_inertia) / 4.0


def _check_pid(ctx: ControllerContext) -> None:
    """The gains 3*J*w^2 and J*w^3 are finite doubles (J the nominal total inertia, w :func:`pid_bandwidth`'s)."""
    f, nom = ctx.section(PIDTuning).bandwidth_hz, ctx.nominal
    j = nom.load_inertia + nom.reducer_inertia + ctx.motor_count * nom.motors.rotor_inertia * (
        ctx.gear_ratio * ctx.gear_ratio)
    # pid_bandwidth: 2*pi*f, or a quarter of the nominal anti-resonance sqrt(K/J_load)
    w = 2.0 * math.pi * f if f is not None else math.sqrt(nom.backlash.stiffness / nom.load_inertia) / 4.0
    w_max = (DBL_MAX / (3.0 * j)) ** (1.0 / 3.0) if j * 3.0 <= DBL_MAX else 0.0
    if not (j * 3.0 * w) * w * w <= DBL_MAX:
        if f is not None:
            raise ScenarioError("controller.pid.bandwidth_hz", f,
                                f"<= {w_max / (2.0 * math.pi):.4g} Hz on the nominal inertia {j:.4g} kg*m^2 (its "
                                "gains 3*J*w^2 and J*w^3 must be finite doubles)")
        raise ScenarioError("nominal.backlash.stiffness", nom.backlash.stiffness,
                            f"<= {16.0 * w_max * w_max * nom.load_inertia:.4g} N*m/rad for the pid's default bandwidth "
                            f"sqrt(K/J_load)/4 on the nominal inertia {j:.4g} kg*m^2 (its gains 3*J*w^2 and J*w^3 must "
                            "be finite doubles), or set controller.pid.bandwidth_hz")


def _pid_linear(ctx: ControllerContext) -> LinearLaw:
    """C = Kp + Kd*V + Ki*T/(1 - z^-1) (the integral includes the current sample, as :class:`PIDFF`); its anti-windup
    and clip act only at the drive limit, where the saturation describing function takes over."""
    kp, ki, kd = pid_gains(ctx.total_inertia, pid_bandwidth(ctx))
    T = ctx.control_period
    left = ["anti-windup and clip (at the drive limit: the saturation describing function)"]
    if ctx.controller.kind == PID_FF_KIND.name and ctx.controller.use_friction_hat:
        left.append(FEEDFORWARD_LEFT_OUT)
    return LinearLaw((Term("y", kp), Term("v", kd), Term("filter", ki, (T, 0.0), (1.0, -1.0))),
                     {"kp": kp, "ki": ki, "kd": kd}, ("Kp", "Kd*v", "Ki*integral (current sample included)"), tuple(left))


#: the closed-loop bandwidth, log-scale, from 0.1 Hz to 10 Hz (the default rule gives 1.21 Hz on the built-in plant)
_TUNABLE = (Tunable("pid.bandwidth_hz", 0.1, 10.0, True),)
_SECTIONS: tuple[tuple[str, type], ...] = (("pid", PIDTuning),)

PID_KIND = Kind(
    name="pid", controller=PID, family="pid", reads=("acceleration_feedforward", "pid.bandwidth_hz"), sections=_SECTIONS,
    linear=_pid_linear, check=_check_pid, tunable=_TUNABLE,
    law="PID with anti-windup, clipped at the drive limit; triple closed-loop pole at -2*pi*controller.pid.bandwidth_hz on "
        "the nominal rigid inertia (default: a quarter of the nominal anti-resonance)")
PID_FF_KIND = Kind(
    name="pid_ff", controller=PIDFF, family="pid", reads=("acceleration_feedforward", "use_friction_hat", "pid.bandwidth_hz"),
    sections=_SECTIONS, linear=_pid_linear, check=_check_pid, tunable=_TUNABLE,
    law="pid + eq (2) of the reference velocity with the nominal alphas (the industrial PID + friction feed-forward)")
