"""The paper's laws as pure functions over floats or numpy arrays (no MuJoCo, no state).

Each function names the equation it implements. Angles [rad], velocities [rad/s], torques [N*m] on
the reducer output shaft.

Example
-------
>>> round(tustin_friction(0.0, 8.0, 1.5, 16.0, 10.0), 6), round(tustin_friction(1.0, 8.0, 1.5, 16.0, 10.0), 4)
(0.0, 24.0001)
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

Num = TypeVar("Num", float, np.ndarray)


def sign(x: Num) -> Num:
    """sign(x) with sign(0) = 0 (floats or arrays)."""
    if isinstance(x, np.ndarray):
        return np.sign(x)
    return (x > 0) - (x < 0)  # type: ignore[return-value]


def tustin_friction(omega: Num, coulomb: float, stiction: float, viscous: float, stribeck: float) -> Num:
    """Eq (2): F = (alpha0 + alpha1*exp(-beta*|w|) + alpha2*|w|) * sign(w)  [N*m].

    ``coulomb`` = alpha0 [N*m], ``stiction`` = alpha1 [N*m], ``viscous`` = alpha2 [N*m*s/rad],
    ``stribeck`` = beta [s/rad]. At w = 0 this is 0: the holding torque at rest is whatever the
    constraint needs, up to the breakaway alpha0 + alpha1.
    """
    if isinstance(omega, np.ndarray):
        a = np.abs(omega)
        return (coulomb + stiction * np.exp(-stribeck * a) + viscous * a) * np.sign(omega)
    a = abs(omega)
    return (coulomb + stiction * math.exp(-stribeck * a) + viscous * a) * sign(omega)


def stribeck_passive(omega: float, stiction: float, stribeck: float) -> float:
    """The part of eq (2) the plant applies as an explicit generalized force [N*m].

    MuJoCo's frictionloss carries the breakaway alpha0 + alpha1 (a constraint that sticks) and joint
    damping carries alpha2*w, i.e. a friction torque (alpha0 + alpha1)*sign(w) + alpha2*w. Eq (2)
    asks for alpha1*exp(-beta*|w|) instead of alpha1 while sliding, so the friction torque needs the
    term -alpha1*(1 - exp(-beta*|w|))*sign(w); as a generalized force on the joint (friction torque
    negated) that is +alpha1*(1 - exp(-beta*|w|))*sign(w). It is 0 and continuous at w = 0, so
    there is nothing to chatter at velocity reversals.

    >>> stribeck_passive(-1.0, 1.5, 10.0) < 0 < stribeck_passive(1.0, 1.5, 10.0)
    True
    """
    a = omega if omega >= 0.0 else -omega
    f = stiction * (1.0 - math.exp(-stribeck * a))
    return f if omega > 0.0 else (-f if omega < 0.0 else 0.0)


def dead_zone_torque(delta_theta: Num, stiffness: float, half_width: float) -> Num:
    """Section II.C, the backlash spring: C = 0 inside |dtheta| < j0, K*(dtheta - j0*sign(dtheta)) outside [N*m].

    ``delta_theta`` = theta_s - N*theta_e of eq (3) [rad], ``stiffness`` = K [N*m/rad],
    ``half_width`` = j0 [rad]. The torque that accelerates the load is -C.
    """
    if isinstance(delta_theta, np.ndarray):
        excess = np.abs(delta_theta) - half_width
        return stiffness * np.where(excess > 0, excess, 0.0) * np.sign(delta_theta)
    excess = abs(delta_theta) - half_width
    return stiffness * excess * sign(delta_theta) if excess > 0 else 0.0 * delta_theta


def transmitted_torque_split(delta_theta: Num, stiffness: float, half_width: float, gamma: float) -> tuple[Num, Num]:
    """Eq (3)-(4): C = C0 + w with C0 = K*dtheta and w = -K*j0*(1 - e^(-g*dtheta))/(1 + e^(-g*dtheta)).

    Returns ``(C0, w)`` [N*m]; ``gamma`` [1/rad] sets how sharp the sign approximation is
    ((1 - e^-x)/(1 + e^-x) = tanh(x/2), evaluated as such to avoid overflow).
    """
    c0 = stiffness * delta_theta
    if isinstance(delta_theta, np.ndarray):
        w = -stiffness * half_width * np.tanh(0.5 * gamma * delta_theta)
    else:
        w = -stiffness * half_width * math.tanh(0.5 * gamma * delta_theta)
    return c0, w
