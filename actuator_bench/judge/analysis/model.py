"""The linear model of a scenario's loop: the two-mass mechanics and the controller's linear part (units SI,
output shaft; the package docstring of :mod:`actuator_bench.judge.analysis` gives the model)."""


from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ...config.scenario import Scenario
from ...control.base import ControllerContext, NoLinearModel
from ...control.registry import kind_of
from ...control.sensors import SensorsConfig
from ...errors import ScenarioError

# ---------------------------------------------------------------------------------------------------
# the mechanics


@dataclass(frozen=True)
class TwoMass:
    """Two-mass drive train on the output shaft.

    ``j1`` reducer side [kg*m^2] (output gear + reflected rotors), ``j2`` load [kg*m^2],
    ``stiffness`` K [N*m/rad] and ``damping`` D [N*m*s/rad] of the backlash in contact,
    ``viscous`` alpha2 [N*m*s/rad] on the reducer side, ``half_width`` j0 [rad],
    ``torque_limit`` [N*m] of the drive, ``coulomb`` and ``breakaway`` [N*m] (not in the linear model).
    """

    j1: float
    j2: float
    stiffness: float
    damping: float
    viscous: float
    half_width: float
    torque_limit: float
    coulomb: float
    breakaway: float

    @property
    def resonance(self) -> float:
        """Contact-mode natural frequency sqrt(K (1/J1 + 1/J2)) [rad/s] (undamped: the u -> theta2 poles)."""
        return math.sqrt(self.stiffness * (1.0 / self.j1 + 1.0 / self.j2))

    @property
    def antiresonance(self) -> float:
        """Load-side locked frequency sqrt(K/J2) [rad/s] (the zeros of u -> theta1)."""
        return math.sqrt(self.stiffness / self.j2)


def two_mass_of(sc: Scenario, which: str = "plant") -> TwoMass:
    """The :class:`TwoMass` of scenario ``sc`` with the ``plant`` values or the ``nominal`` ones."""
    p = sc.plant
    if which == "plant":
        j1 = p.reducer_side_inertia
        return TwoMass(j1, p.load_inertia, p.backlash.stiffness, p.backlash.damping, p.friction.viscous,
                       p.backlash.half_width, p.torque_limit_output, p.friction.coulomb, p.friction.breakaway)
    if which == "nominal":
        n = sc.nominal
        return TwoMass(n.reducer_side_inertia(p.gear_ratio, p.motors.count), n.load_inertia, n.backlash.stiffness, 0.0,
                       n.friction.viscous, n.backlash.half_width, p.torque_limit_output, n.friction.coulomb,
                       n.friction.breakaway)
    raise ValueError(f"which: expected plant or nominal, got {which!r}")


def mechanics(m: TwoMass, mode: str = "contact") -> control.StateSpace:
    """Continuous state space of the drive train, state (theta1, omega1, theta2, omega2).

    ``mode``: ``"contact"`` (spring K and damper D in the loop), ``"free"`` (in the play: no
    coupling) or ``"rigid"`` (one mass J1 + J2, state (theta, omega), theta1 = theta2 = theta).
    Inputs (u, C_ext): the drive torque and an external transmitted torque (+C_ext on the reducer,
    -C_ext on the load, as the backlash's C). Outputs (theta2, dtheta, theta1).
    """
    if mode == "rigid":
        j = m.j1 + m.j2
        A = [[0.0, 1.0], [0.0, -m.viscous / j]]
        B = [[0.0, 0.0], [1.0 / j, 0.0]]
        C = [[1.0, 0.0], [0.0, 0.0], [1.0, 0.0]]
        return control.ss(A, B, C, np.zeros((3, 2)), inputs=["u", "c"], outputs=["theta2", "dtheta", "theta1"])
    k, d = (m.stiffness, m.damping) if mode == "contact" else (0.0, 0.0)
    if mode not in ("contact", "free"):
        raise ValueError(f"mode: expected contact, free or rigid, got {mode!r}")
    j1, j2 = m.j1, m.j2
    # C = k (theta2 - theta1) + d (omega2 - omega1): +C on the reducer, -C on the load
    A = [[0.0, 1.0, 0.0, 0.0],
         [-k / j1, -(m.viscous + d) / j1, k / j1, d / j1],
         [0.0, 0.0, 0.0, 1.0],
         [k / j2, d / j2, -k / j2, -d / j2]]
    B = [[0.0, 0.0], [1.0 / j1, 1.0 / j1], [0.0, 0.0], [0.0, -1.0 / j2]]
    C = [[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
    return control.ss(A, B, C, np.zeros((3, 2)), inputs=["u", "c"], outputs=["theta2", "dtheta", "theta1"])


# ---------------------------------------------------------------------------------------------------
# the controller's linearisation


@dataclass(frozen=True)
class LinearController:
    """The linear part of a controller: u = -C(z) y, y the load encoder reading [rad].

    ``tf`` discrete (dt = control period), ``gains`` the gains it used (output shaft, SI),
    ``terms`` the terms in the model, ``left_out`` what the linear model leaves out, ``covered``
    whether the loop is covered completely (not for ``paper`` with its friction or w estimate in
    the loop, nor for the practitioners' compensators): what the kind's
    :class:`~actuator_bench.control.base.LinearLaw` says.
    """

    kind: str
    tf: control.TransferFunction
    gains: dict[str, float]
    terms: tuple[str, ...]
    left_out: tuple[str, ...]
    covered: bool


def velocity_estimator(period: float, filter_hz: float) -> control.TransferFunction:
    """V(z): backward difference of the reading over ``period`` [s] through the first-order filter
    of cut-off ``filter_hz`` [Hz] (0 = none), as :class:`sensors.SensorBank` computes it."""
    alpha = 1.0 - math.exp(-2.0 * math.pi * filter_hz * period) if filter_hz > 0 else 1.0
    # v_k = v_{k-1} + alpha ((y_k - y_{k-1})/T - v_{k-1})  ->  V = alpha/T (z - 1) / (z - (1 - alpha))
    return control.tf([alpha / period, -alpha / period], [1.0, -(1.0 - alpha)], period)


def linear_controller(ctx: ControllerContext, sensors: SensorsConfig) -> LinearController:
    """The loop part of controller ``ctx.controller.kind`` (module docstring): its kind's linear law
    (:attr:`actuator_bench.control.base.Kind.linear`) as a discrete transfer function, V(z) that of ``sensors``.

    A kind without a loop (an experiment, a plug-in) is refused in one line (:class:`ScenarioError`).
    """
    kind = ctx.controller.kind
    law = kind_of(kind).linear(ctx)
    if isinstance(law, NoLinearModel):
        raise ScenarioError("controller.kind", kind, law.expected)
    T = ctx.control_period
    V = velocity_estimator(T, sensors.velocity_filter_hz)
    one = control.tf([1.0], [1.0], T)
    C: Any = None
    for term in law.terms:
        if term.what == "y":
            part = term.coef * one
        elif term.what == "v":
            part = term.coef * V
        elif term.what == "filter":
            filt = control.tf(list(term.num), list(term.den), T)
            part = filt if term.coef is None else term.coef * filt
        else:  # pragma: no cover - a kind's law is checked by the tests of every kind
            raise ValueError(f"controller.kind {kind}: unknown term {term.what!r} of its linear law")
        C = part if C is None else C + part
    return LinearController(kind, control.tf(C), dict(law.gains), tuple(law.names), tuple(law.left_out), law.covered)


