"""The PD law and the static friction feed-forward: kinds ``pd`` and ``coulomb_ff``; the compensators' common base.

``pd`` is eq (42) without F_hat and w_hat; ``coulomb_ff`` adds eq (2) of the reference velocity with
the nominal alphas (the textbook baseline). :class:`Compensated` is the PD law plus a compensation,
clipped at the drive's limit, that the practitioners' compensators (:mod:`.lugre`, :mod:`.friedland_park`,
:mod:`.dob`, :mod:`.backlash_inverse`) are built on.
"""

from __future__ import annotations

from typing import Any

from ..base import PD_KEYS, BuiltIn, ControllerContext, Kind, LinearLaw, Term, Tunable
from ..laws import tustin_friction
from ..nominal import NominalModel
from ..ops import FLOAT
from ..sensors import Measurement

__all__ = ["PD", "CoulombFF", "Compensated", "pd_linear", "PD_KIND", "COULOMB_FF_KIND", "PD_TUNABLE"]

#: Kp and Kd, log-scale, a factor 100 either side of the field defaults (10 N*m/rad, 5 N*m*s/rad; output shaft)
PD_TUNABLE = (Tunable("kp", 0.1, 1000.0, True), Tunable("kd", 0.05, 500.0, True))


class PD(BuiltIn):
    """Eq (42) without F_hat and w_hat: U = -Kp*e - Kd*e_dot + I*theta_dd_d, e = theta - theta_d.

    ``e`` uses the measured load angle; ``e_dot`` the encoder-differentiated load velocity minus the
    reference velocity; I = ``inertia`` (0 when the acceleration feed-forward is off).
    """

    __slots__ = ("kp", "kd", "inertia", "e", "u")

    def __init__(self, kp: float, kd: float, inertia: float) -> None:
        self.op = FLOAT
        self.kp = kp
        self.kd = kd
        self.inertia = inertia
        self.e = 0.0
        self.u = 0.0

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> PD:
        return cls(ctx.kp, ctx.kd, ctx.feedforward_inertia)

    def pd_law(self, meas: Measurement) -> Any:
        """-Kp*e - Kd*e_dot + I*theta_dd_d [N*m] (stores e)."""
        e = meas.theta_load - meas.theta_ref
        self.e = e
        return -self.kp * e - self.kd * (meas.omega_load - meas.omega_ref) + self.inertia * meas.alpha_ref

    def update(self, meas: Measurement) -> Any:
        self.u = self.pd_law(meas)
        return self.u


class CoulombFF(PD):
    """PD + static friction feed-forward: U = PD + use_f * F(omega_ref), F = eq (2) with the nominal alphas and beta.

    The textbook baseline: the friction a perfectly tracking load would meet, computed from the
    reference velocity (no measurement in it, so it cannot chatter on velocity noise).
    """

    __slots__ = ("a0", "a1", "a2", "beta", "use_f", "f_hat")
    SIGNAL_NAMES: tuple[str, ...] = ("friction_hat",)

    def __init__(self, kp: float, kd: float, inertia: float, nominal: NominalModel, use_f: bool) -> None:
        super().__init__(kp, kd, inertia)
        f = nominal.friction
        self.a0, self.a1, self.a2, self.beta = f.coulomb, f.stiction, f.viscous, f.stribeck
        self.use_f = 1.0 if use_f else 0.0
        self.f_hat = 0.0

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> CoulombFF:
        return cls(ctx.kp, ctx.kd, ctx.feedforward_inertia, ctx.nominal, ctx.controller.use_friction_hat)

    def update(self, meas: Measurement) -> Any:
        self.f_hat = tustin_friction(meas.omega_ref, self.a0, self.a1, self.a2, self.beta) * self.use_f
        self.u = self.pd_law(meas) + self.f_hat
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.f_hat,)


class Compensated(PD):
    """PD + a compensation, clipped at +-``limit`` [N*m] (the drive's output-shaft limit).

    So that the torque it records is the torque the motors apply (the DOB and Friedland-Park
    observers use it). Friction acts on the reducer, before the backlash; the motor encoder measures
    that side (theta_motor/gear_ratio), the load encoder the load. ``use_reducer`` (0.0/1.0, from a
    ``velocity`` key: 'reducer' or 'load'): the velocity a friction observer runs on,
    omega_motor/gear_ratio or omega_load, picked by :meth:`velocity` (exact arithmetic, so the choice is
    a number and a batch may mix them; why the load velocity by default: docs/compensators.md).
    """

    __slots__ = ("gear", "dt", "limit", "use_reducer")

    def __init__(self, ctx: ControllerContext, inertia: float | None = None, velocity: str = "load") -> None:
        super().__init__(ctx.kp, ctx.kd, ctx.feedforward_inertia if inertia is None else inertia)
        self.gear = ctx.gear_ratio
        self.dt = ctx.control_period
        self.limit = ctx.torque_limit
        self.use_reducer = 1.0 if velocity == "reducer" else 0.0

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> Compensated:
        return cls(ctx)

    def velocity(self, meas: Measurement) -> Any:
        """The measured velocity the friction observer runs on [rad/s]."""
        return self.op.where(self.use_reducer == 1.0, meas.omega_motor / self.gear, meas.omega_load)


def pd_linear(ctx: ControllerContext, left_out: tuple[str, ...] = (), covered: bool = True) -> LinearLaw:
    """The PD law's linear part: C = Kp + Kd*V (the feed-forward I*theta_dd_d is exogenous)."""
    return LinearLaw((Term("y", ctx.kp), Term("v", ctx.kd)), {"kp": ctx.kp, "kd": ctx.kd}, ("Kp", "Kd*v"),
                     left_out, covered)


#: the friction feed-forward of the reference velocity, which the linear model leaves out (exogenous)
FEEDFORWARD_LEFT_OUT = "friction feed-forward of the reference velocity (exogenous)"


def _coulomb_ff_linear(ctx: ControllerContext) -> LinearLaw:
    return pd_linear(ctx, (FEEDFORWARD_LEFT_OUT,) if ctx.controller.use_friction_hat else ())


PD_KIND = Kind(
    name="pd", controller=PD, family="pd", reads=PD_KEYS, linear=pd_linear, tunable=PD_TUNABLE,
    law="eq (42) without F_hat and w_hat: -Kp*e - Kd*e_dot + I*theta_dd_d")
COULOMB_FF_KIND = Kind(
    name="coulomb_ff", controller=CoulombFF, family="pd", reads=PD_KEYS + ("use_friction_hat",),
    linear=_coulomb_ff_linear, tunable=PD_TUNABLE,
    law="textbook baseline: PD + eq (2) of the reference velocity (nominal alphas)")
