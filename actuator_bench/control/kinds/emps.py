"""The EMPS benchmark's position controller (kind ``emps``): a cascade P / P loop on the motor encoder.

The law of the EMPS data set (A. Janot, M. Gautier, M. Brunot, "Data Set and Reference Models of
EMPS", 2019; data/emps/README.md), written once here (:func:`emps_command`) and used by the bench's
closed loop and by :mod:`actuator_bench.studies.synthetic`::

    nu(k)  = sat_limit( kv*( kp*(qg(k) - qm(k)) - qf_dot(k) ) )              [V]
    qf(k)  = (qm(k) + qm(k-1))/2,   qf_dot(k) = (qf(k) - qf(k-1))/T = (qm(k) - qm(k-2))/(2*T)

with qm the motor encoder referred to the axis (``theta_motor/gear_ratio``), qg the reference, T the
control period. ``nu(k)`` reaches the drive ``delay`` control periods after its sample (1: the
report's loop, the command applied one sample later; 0: during the next period, a zero-order hold).
The drive turns volts into force: the controller's command to the bench is ``drive_gain*nu`` [N on a
prismatic axis, N*m on a rotary one], the belief ``g_tau`` of the drive's gain. Before the first
sample the axis is taken at rest at its first reading (qm(-1) = qm(-2) = qm(0)) and the held command is 0.

It reads the measurements and its own gains only (no nominal model); it is the benchmark's loop,
not a compensator: ``compare`` leaves it out (its gains in volts fit the EMPS rig only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...fields import param
from ..base import BuiltIn, ControllerContext, Kind, LinearLaw, Term
from ..ops import FLOAT, Ops
from ..sensors import Measurement

__all__ = ["EMPSGains", "EMPS", "emps_command", "EMPS_KIND"]


@dataclass(frozen=True)
class EMPSGains:
    """The EMPS loop's gains (kind ``emps``); the defaults are those of DATA_EMPS.mat."""

    kp: float = param(160.18, "1/s", "outer position-loop gain kp of nu = kv*(kp*(qg - qm) - qf_dot)", ge=0)
    kv: float = param(243.45, "V*s/m", "inner velocity-loop gain kv [V per m/s; V per rad/s on a rotary axis]", ge=0)
    drive_gain: float = param(35.15, "N/V", "g_tau: force per volt of command [N/V; N*m/V on a rotary axis]: the "
                              "command to the bench is drive_gain*nu", gt=0)
    limit: float = param(10.0, "V", "saturation of nu at +-limit", gt=0)
    delay: int = param(1, "control periods", "nu(k) is applied delay periods after its sample: 1 the EMPS loop, 0 a "
                       "zero-order hold over the next period", ge=0, le=1)


def emps_command(kp: Any, kv: Any, reference: Any, reading: Any, reading_2_before: Any, period: float, limit: Any,
                 op: Ops = FLOAT) -> Any:
    """The EMPS law's command [V]: ``kv*(kp*(reference - reading) - (reading - reading_2_before)/(2*period))``,
    saturated at +-``limit``.

    ``(reading - reading_2_before)/(2*period)`` is the two-tap FIR velocity ``(qf(k) - qf(k-1))/T``
    with ``qf(k) = (qm(k) + qm(k-1))/2``. kp [1/s], kv [V per unit/s], positions in the axis's unit
    (m or rad), ``period`` [s], ``limit`` [V]. Floats or (nsim,) arrays (``op``).

    >>> emps_command(2.0, 3.0, 1.0, 0.5, 0.5, 1e-3, 10.0)
    3.0
    >>> emps_command(2.0, 3.0, 10.0, 0.5, 0.5, 1e-3, 10.0)   # saturated
    10.0
    """
    nu = kv * (kp * (reference - reading) - (reading - reading_2_before) / (2.0 * period))
    return op.clip(nu, -limit, limit)


class EMPS(BuiltIn):
    """``emps``: the command ``drive_gain*nu(k - delay)`` [N or N*m], nu the EMPS law (module docstring).

    Signals: ``emps_command`` nu(k) [V] as the law wrote it at this sample (the recording's ``vir``),
    ``emps_applied`` the volts this period's command carries (nu(k - delay)).
    """

    __slots__ = ("kp", "kv", "gain", "limit", "period", "gear", "delayed", "prev1", "prev2", "started", "nu", "held",
                 "applied")
    SIGNAL_NAMES: tuple[str, ...] = ("emps_command", "emps_applied")

    def __init__(self, g: EMPSGains, period: float, gear_ratio: float) -> None:
        self.op = FLOAT
        self.kp, self.kv, self.gain, self.limit = g.kp, g.kv, g.drive_gain, g.limit
        self.period = period
        self.gear = gear_ratio
        self.delayed = float(g.delay)
        self.prev1 = self.prev2 = 0.0
        self.started = 0.0
        self.nu = self.held = self.applied = 0.0

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> EMPS:
        return cls(ctx.section(EMPSGains), ctx.control_period, ctx.gear_ratio)

    def update(self, meas: Measurement) -> Any:
        op = self.op
        qm = meas.theta_motor / self.gear
        first = self.started == 0.0
        p1 = op.where(first, qm, self.prev1)
        p2 = op.where(first, qm, self.prev2)
        nu = emps_command(self.kp, self.kv, meas.theta_ref, qm, p2, self.period, self.limit, op)
        self.applied = op.where(self.delayed == 1.0, self.held, nu)
        self.held = nu
        self.nu = nu
        self.prev2, self.prev1 = p1, qm
        self.started = 1.0 + 0.0 * qm
        return self.gain * self.applied

    def signal_values(self) -> tuple[Any, ...]:
        return (self.nu, self.applied)


def _linear(ctx: ControllerContext) -> LinearLaw:
    """C(z) = g_tau*kv*(kp + (1 - z^-2)/(2T))*z^-delay on the axis position (the saturation left out)."""
    g = ctx.section(EMPSGains)
    a = g.drive_gain * g.kv
    T = ctx.control_period
    num = (a * (g.kp + 0.5 / T), 0.0, -a * 0.5 / T)
    den = (1.0, 0.0, 0.0) + ((0.0,) if g.delay == 1 else ())
    left_out = ("the +-limit saturation",
                "reads the motor encoder (theta_motor/gear_ratio), the same as the load encoder only without play")
    return LinearLaw((Term("filter", None, num, den),), {"g_tau*kv*kp": a * g.kp, "g_tau*kv": a},
                     ("g_tau*kv*(kp + FIR velocity)",), left_out, covered=True)


EMPS_KIND = Kind(
    name="emps", controller=EMPS, family="emps", sections=(("emps", EMPSGains),),
    reads=tuple(f"emps.{n}" for n in EMPSGains.__dataclass_fields__), linear=_linear, compared=False,
    law="the EMPS benchmark's loop: g_tau*sat(kv*(kp*(qg - qm) - FIR velocity)), applied one sample later")
