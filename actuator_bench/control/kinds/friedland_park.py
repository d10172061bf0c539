"""The adaptive Coulomb friction observer of Friedland & Park (1992) on the PD law: kind ``friedland_park``.

Sources, equations, choices and held-out measurements: docs/compensators.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...fields import param
from ..base import PD_KEYS, ControllerContext, Kind, LinearLaw, Tunable, within_bounds
from ..observers import FriedlandParkObserver
from ..sensors import Measurement
from .pd import PD_TUNABLE, Compensated, pd_linear


@dataclass(frozen=True)
class FriedlandParkGains:
    """The adaptive Coulomb friction observer of Friedland & Park (1992) on the PD law (kind ``friedland_park``)."""

    rate: float = param(1.0, "1/s", "convergence rate k*mu*|w|^(mu-1)/J of a_hat at |w| = 1 rad/s (sets k = rate*J/mu, "
                                    "J the nominal total inertia)", gt=0)
    mu: float = param(1.0, "-", "exponent mu of a_hat = z - k*|w|^mu (mu = 1: a rate independent of the speed)", ge=1, le=4)
    velocity: str = param("load", "-", "velocity w the observer runs on: 'load' (load encoder) or 'reducer' (motor encoder / "
                                       "gear_ratio; see docs/compensators.md)", choices=("load", "reducer"))


class FriedlandPark(Compensated):
    """``friedland_park``: U = clip(PD + use_f*(a_hat*sign(w) + alpha2*w)), a_hat of Friedland & Park (1992).

    w = the measured velocity ``controller.friedland_park.velocity`` names; the observer
    (:class:`~actuator_bench.control.observers.FriedlandParkObserver`) assumes the rigid drive train,
    J = nominal total inertia, J*dw/dt = U - a*sign(w) - alpha2*w with the nominal alpha2, and starts
    from the nominal Coulomb level. The torque it is told is the one applied (the clipped command).
    """

    __slots__ = ("use_f", "viscous", "fp", "f_hat")
    SIGNAL_NAMES: tuple[str, ...] = ("friction_hat", "coulomb_hat")

    def __init__(self, ctx: ControllerContext) -> None:
        g = ctx.section(FriedlandParkGains)
        super().__init__(ctx, velocity=g.velocity)
        f = ctx.nominal.friction
        J = ctx.total_inertia
        self.use_f = 1.0 if ctx.controller.use_friction_hat else 0.0
        self.viscous = f.viscous
        self.fp = FriedlandParkObserver(g.rate * J / g.mu, g.mu, J, f.viscous, f.coulomb)
        self.f_hat = 0.0

    def update(self, meas: Measurement) -> Any:
        w = self.velocity(meas)
        a_hat = self.fp.update(w, self.u, self.dt)
        self.f_hat = a_hat * self.op.sign(w) + self.viscous * w
        self.u = self.op.clip(self.pd_law(meas) + self.use_f * self.f_hat, -self.limit, self.limit)
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.f_hat, self.fp.a_hat)


#: what of it the PD-based linear loop leaves out
_LEFT_OUT = "the Friedland-Park adaptation of the Coulomb level from the command and the measured velocity"


def _linear(ctx: ControllerContext) -> LinearLaw:
    """The PD law it is built on; its compensation feeds back measurements through an estimate the linear model does
    not hold, so the verdict stays conservative (not covered)."""
    return pd_linear(ctx, (_LEFT_OUT,), covered=False)


#: Kp, Kd, the adaptation rate (log, a decade either side of its default 1/s) and mu over its whole allowed range
_TUNABLE = PD_TUNABLE + (Tunable("friedland_park.rate", 0.1, 10.0, True),
                         within_bounds("mu", FriedlandParkGains, "friedland_park.mu"))

FRIEDLAND_PARK_KIND = Kind(
    name="friedland_park", controller=FriedlandPark, family="compensator", sections=(("friedland_park", FriedlandParkGains),),
    reads=PD_KEYS + ("use_friction_hat",) + tuple(f"friedland_park.{n}" for n in FriedlandParkGains.__dataclass_fields__),
    linear=_linear, tunable=_TUNABLE,
    law="PD + a_hat*sgn(w) + alpha2*w, a_hat the adaptive Coulomb friction observer of Friedland & Park (1992), started "
        "from the nominal alpha0")
