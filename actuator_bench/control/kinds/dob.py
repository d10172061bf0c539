"""The disturbance observer (nominal inverse model + binomial Q-filter, motor side) on the PD law: kind ``dob``.

Sources, equations, choices and held-out measurements: docs/compensators.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...fields import param
from ..base import PD_KEYS, ControllerContext, Kind, LinearLaw, Tunable
from ..observers import DisturbanceObserver
from ..sensors import Measurement
from .pd import PD_TUNABLE, Compensated, pd_linear


@dataclass(frozen=True)
class DOBGains:
    """The disturbance observer (nominal inverse model + binomial Q-filter, motor side) on the PD law (kind ``dob``)."""

    bandwidth_hz: float = param(3.0, "Hz", "f_b of Q(s) = 1/(tau*s + 1)^n, tau = 1/(2*pi*f_b)", gt=0, le=200)
    order: int = param(2, "-", "n of the binomial Q (>= 2: Q*J_n*s^2 proper)", ge=2, le=4)
    inertia: str = param("total", "-", "J_n of the inverse model: 'total' (load + reducer + rotors: the rigid drive train, "
                                       "d_hat ~ the friction) or 'reducer' (reducer + rotors only: d_hat also holds the "
                                       "load's reaction)", choices=("total", "reducer"))


class DOB(Compensated):
    """``dob``: U = clip(PD + d_hat), d_hat = Q(s)*(U - J_n*s^2*theta_r) on the motor side.

    theta_r = theta_motor/gear_ratio (motor encoder, reducer side); J_n = the nominal total inertia
    (``controller.dob.inertia: total``) or the nominal reducer-side inertia (``reducer``); the PD's
    acceleration feed-forward uses J_n too (with the disturbance removed, the nominal plant the PD
    drives is J_n*theta_dd = U_pd). The observer (:class:`~actuator_bench.control.observers.DisturbanceObserver`)
    is told the torque applied (the clipped command).
    """

    __slots__ = ("dob",)
    SIGNAL_NAMES: tuple[str, ...] = ("disturbance_hat",)

    def __init__(self, ctx: ControllerContext) -> None:
        g = ctx.section(DOBGains)
        nom = ctx.nominal
        jn = ctx.total_inertia if g.inertia == "total" else nom.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count)
        super().__init__(ctx, jn if ctx.controller.acceleration_feedforward else 0.0)
        self.dob = DisturbanceObserver(jn, g.bandwidth_hz, g.order, ctx.control_period)

    def update(self, meas: Measurement) -> Any:
        d_hat = self.dob.update(meas.theta_motor / self.gear)
        self.u = self.op.clip(self.pd_law(meas) + d_hat, -self.limit, self.limit)
        self.dob.applied(self.u)
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.dob.d_hat,)


#: what of it the PD-based linear loop leaves out
_LEFT_OUT = "the disturbance observer's inverse-model loop on the motor encoder (a second measured output)"


def _linear(ctx: ControllerContext) -> LinearLaw:
    """The PD law it is built on; its compensation feeds back measurements through an estimate the linear model does
    not hold, so the verdict stays conservative (not covered)."""
    return pd_linear(ctx, (_LEFT_OUT,), covered=False)


#: Kp, Kd and the Q-filter's bandwidth (log, a decade either side of its default 3 Hz)
_TUNABLE = PD_TUNABLE + (Tunable("dob.bandwidth_hz", 0.3, 30.0, True),)

DOB_KIND = Kind(
    name="dob", controller=DOB, family="compensator", sections=(("dob", DOBGains),),
    reads=PD_KEYS + tuple(f"dob.{n}" for n in DOBGains.__dataclass_fields__),
    linear=_linear, tunable=_TUNABLE,
    law="PD + d_hat, disturbance observer on the motor encoder: d_hat = Q(s)*(U - J_n*s^2*theta_motor/N), the exact "
        "discrete inverse of the nominal rigid drive train, binomial Q (order 2, 3 Hz)")
