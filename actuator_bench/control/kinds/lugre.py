"""The LuGre observer of Canudas de Wit, Olsson, Astrom, Lischinsky (1995) on the PD law: kind ``lugre``.

Sources, equations, choices and held-out measurements: docs/compensators.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...errors import ScenarioError
from ...fields import param
from ..base import PD_KEYS, ControllerContext, Kind, LinearLaw, Tunable
from ..observers import LuGreObserver
from ..sensors import Measurement
from .pd import PD_TUNABLE, Compensated, pd_linear


@dataclass(frozen=True)
class LuGreGains:
    """The LuGre observer of Canudas de Wit, Olsson, Astrom, Lischinsky (1995) on the PD law (kind ``lugre``)."""

    k: float | None = param(None, "1/s", "error-feedback gain k of dz_hat/dt = w - sigma0*|w|/g(w)*z_hat - k*e (default "
                                         "Kp*Kd/(2*J*sigma0): half the bound below which the loop at rest is stable, see "
                                         "docs/compensators.md)", ge=0, optional=True)
    velocity: str = param("load", "-", "velocity w the observer runs on: 'load' (load encoder) or 'reducer' (motor encoder / "
                                       "gear_ratio, the friction's own slip velocity; see docs/compensators.md)",
                          choices=("load", "reducer"))


def lugre_default_k(kp: float, kd: float, inertia: float, sigma0: float) -> float:
    """k = Kp*Kd/(2*J*sigma0) [1/s]: half the bound Kp*Kd/(J*sigma0) below which the loop at rest is stable.

    At rest (w = 0) the observer error obeys d z~/dt = k*e and F~ = sigma0*z~ + sigma1*k*e, so the
    loop J*s^2*e = -(Kp + Kd*s)*e - F~ has the characteristic polynomial
    J*s^3 + Kd*s^2 + (Kp + sigma1*k)*s + sigma0*k; Routh: stable iff Kd*(Kp + sigma1*k) > J*sigma0*k,
    which k < Kp*Kd/(J*sigma0) guarantees (sigma1 only adds margin).

    >>> lugre_default_k(10.0, 5.0, 10.0, 1e5)
    2.5e-05
    """
    return 0.5 * kp * kd / (inertia * sigma0)


class LuGre(Compensated):
    """``lugre``: U = clip(PD + use_f*F_hat), F_hat of the LuGre observer (Canudas de Wit et al. 1995).

    The observer (:class:`~actuator_bench.control.observers.LuGreObserver`) runs on the measured velocity
    ``controller.lugre.velocity`` names and the load error e of the PD law, with the nominal alpha0,
    alpha1, alpha2, sigma0, sigma1, omega_s.
    """

    __slots__ = ("use_f", "lo", "f_hat")
    SIGNAL_NAMES: tuple[str, ...] = ("friction_hat", "z_hat")

    def __init__(self, ctx: ControllerContext) -> None:
        super().__init__(ctx, velocity=ctx.section(LuGreGains).velocity)
        f = ctx.nominal.friction
        k = ctx.section(LuGreGains).k
        if k is None:
            k = lugre_default_k(ctx.kp, ctx.kd, ctx.total_inertia, f.bristle_stiffness)
        self.use_f = 1.0 if ctx.controller.use_friction_hat else 0.0
        self.lo = LuGreObserver(f.coulomb, f.stiction, f.viscous, f.stribeck_velocity, f.bristle_stiffness,
                                f.bristle_damping, k)
        self.f_hat = 0.0

    def update(self, meas: Measurement) -> Any:
        u = self.pd_law(meas)
        self.f_hat = self.lo.update(self.velocity(meas), self.e, self.dt)
        self.u = self.op.clip(u + self.use_f * self.f_hat, -self.limit, self.limit)
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.f_hat, self.lo.z)


def _check(ctx: ControllerContext) -> None:
    """alpha0 > 0: g(w) = alpha0 + alpha1*exp(-(w/omega_s)^2) divides the bristle dynamics."""
    if not ctx.nominal.friction.coulomb > 0:
        raise ScenarioError("nominal.friction.coulomb", ctx.nominal.friction.coulomb,
                            f"> 0 for controller.kind {ctx.controller.kind}: g(w) = alpha0 + alpha1*exp(-(w/omega_s)^2), which "
                            "tends to alpha0 at speed, divides its bristle dynamics")


#: what of it the PD-based linear loop leaves out
_LEFT_OUT = "the LuGre observer's bristle state z_hat, driven by the measured velocity and -k*e (a nonlinear feedback path)"


def _linear(ctx: ControllerContext) -> LinearLaw:
    """The PD law it is built on; its compensation feeds back measurements through an estimate the linear model does
    not hold, so the verdict stays conservative (not covered)."""
    return pd_linear(ctx, (_LEFT_OUT,), covered=False)


#: Kp, Kd and the observer's error feedback k (log, around its default rule Kp*Kd/(2*J*sigma0), lugre_default_k)
_TUNABLE = PD_TUNABLE + (Tunable("lugre.k", 1.0e-7, 1.0e-3, True),)

LUGRE_KIND = Kind(
    name="lugre", controller=LuGre, family="compensator", sections=(("lugre", LuGreGains),),
    reads=PD_KEYS + ("use_friction_hat",) + tuple(f"lugre.{n}" for n in LuGreGains.__dataclass_fields__),
    linear=_linear, tunable=_TUNABLE, check=_check,
    law="PD + F_hat of the LuGre observer (Canudas de Wit et al. 1995): z_hat driven by the measured load velocity with "
        "the -k*e feedback, F_hat = sigma0*z_hat + sigma1*dz_hat/dt + alpha2*w (sigma0, sigma1, omega_s: "
        "nominal.friction.{bristle_stiffness, bristle_damping, stribeck_velocity})")
