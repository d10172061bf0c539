"""The smooth dead-zone inverse after Tao & Kokotovic on the PD law, both encoders: kind ``backlash_inverse``.

Sources, equations, choices and held-out measurements: docs/compensators.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...fields import param
from ..base import PD_KEYS, ControllerContext, Kind, LinearLaw, Tunable
from ..laws import dead_zone_inverse
from ..sensors import Measurement
from .pd import PD_TUNABLE, Compensated, pd_linear


@dataclass(frozen=True)
class BacklashInverseGains:
    """The smooth dead-zone inverse after Tao & Kokotovic on the PD law, both encoders (kind ``backlash_inverse``)."""

    bandwidth_hz: float = param(20.0, "Hz", "f_g of the gap loop on the nominal reducer-side inertia J_r: K_g = J_r*w_g^2, "
                                            "D_g = 2*zeta*J_r*w_g, w_g = 2*pi*f_g", gt=0, le=200)
    damping_ratio: float = param(0.7, "-", "zeta of the gap loop", gt=0, le=5)
    torque_width: float = param(1.0, "N*m", "width of the smooth sign tanh(C_d/width) choosing the flank", gt=0)


class BacklashInverse(Compensated):
    """``backlash_inverse``: U = clip(C_d + |chi|*[K_g*(p_d - p)]_+ - D_g*p_dot), the smooth dead-zone inverse on two encoders.

    C_d = the PD law (the torque the load needs: it has no friction of its own); p = theta_motor/gear
    - theta_load, the measured position of the reducer relative to the load (both encoders), p_dot
    its rate; p_d = C_d/K + j0*chi, chi = tanh(C_d/width) (:func:`~actuator_bench.control.laws.dead_zone_inverse`,
    nominal K and j0): the relative position at which the mesh transmits C_d. The gap term only pushes
    towards the flank C_d calls for ([x]_+ = x where x*C_d > 0, else 0): it never holds the reducer
    back, so an underestimated play cannot keep the gears apart; the weight |chi| fades it out
    continuously where C_d changes sign. K_g = J_r*w_g^2 and D_g = 2*zeta*J_r*w_g place the gap loop
    on the nominal reducer-side inertia J_r (what moves in the gap), w_g = 2*pi*bandwidth_hz.
    """

    __slots__ = ("K", "j0", "width", "kg", "dg", "p_ref")
    SIGNAL_NAMES: tuple[str, ...] = ("gap_reference",)

    def __init__(self, ctx: ControllerContext) -> None:
        super().__init__(ctx)
        g = ctx.section(BacklashInverseGains)
        nom = ctx.nominal
        jr = nom.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count)
        wg = 2.0 * math.pi * g.bandwidth_hz
        self.K = nom.backlash.stiffness
        self.j0 = nom.backlash.half_width
        self.width = g.torque_width
        self.kg = jr * wg * wg
        self.dg = 2.0 * g.damping_ratio * jr * wg
        self.p_ref = 0.0

    def update(self, meas: Measurement) -> Any:
        c_d = self.pd_law(meas)
        gear = self.gear
        p = meas.theta_motor / gear - meas.theta_load
        p_dot = meas.omega_motor / gear - meas.omega_load
        op = self.op
        p_ref = dead_zone_inverse(c_d, self.K, self.j0, self.width)
        self.p_ref = p_ref
        push = self.kg * (p_ref - p)
        push = op.where(push * c_d > 0.0, push, 0.0) * abs(op.tanh(c_d / self.width))
        self.u = op.clip(c_d + push - self.dg * p_dot, -self.limit, self.limit)
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.p_ref,)


#: what of it the PD-based linear loop leaves out
_LEFT_OUT = "the dead-zone inverse's gap loop on both encoders (switching on the flank)"


def _linear(ctx: ControllerContext) -> LinearLaw:
    """The PD law it is built on; its compensation feeds back measurements through an estimate the linear model does
    not hold, so the verdict stays conservative (not covered)."""
    return pd_linear(ctx, (_LEFT_OUT,), covered=False)


#: Kp, Kd, the gap loop's bandwidth (log, a decade below its default 20 Hz up to its bound 200 Hz) and the width of
#: the flank's smooth sign (log, a decade either side of its default 1 N*m)
_TUNABLE = PD_TUNABLE + (Tunable("backlash_inverse.bandwidth_hz", 2.0, 200.0, True),
                         Tunable("backlash_inverse.torque_width", 0.1, 10.0, True))

BACKLASH_INVERSE_KIND = Kind(
    name="backlash_inverse", controller=BacklashInverse, family="compensator",
    sections=(("backlash_inverse", BacklashInverseGains),),
    reads=PD_KEYS + tuple(f"backlash_inverse.{n}" for n in BacklashInverseGains.__dataclass_fields__),
    linear=_linear, tunable=_TUNABLE,
    law="PD + smooth dead-zone inverse after Tao & Kokotovic on both encoders: a 20 Hz gap loop pushes the reducer to "
        "the flank the PD's torque calls for")
