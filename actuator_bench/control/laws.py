"""The paper's laws as pure functions over floats or numpy arrays (no MuJoCo, no state).

Each function names the equation it implements. Angles [rad], velocities [rad/s], torques [N*m] on
the reducer output shaft.

One implementation per law, written against :mod:`actuator_bench.control.ops`: the first argument decides
the namespace (a numpy array: :data:`~actuator_bench.control.ops.ARRAY`, anything else, numpy scalars
included: :data:`~actuator_bench.control.ops.FLOAT`), and a batch of parameters may be passed as arrays
of the same shape. An array gives element-wise the same bits as the float call on each element.

Example
-------
>>> round(tustin_friction(0.0, 8.0, 1.5, 16.0, 10.0), 6), round(tustin_friction(1.0, 8.0, 1.5, 16.0, 10.0), 4)
(0.0, 24.0001)
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

from .ops import ARRAY, FLOAT

Num = TypeVar("Num", float, np.ndarray)

_ndarray = np.ndarray


def sign(x: Num) -> Num:
    """sign(x) with sign(0) = 0 (floats or arrays; 0.0 also for -0.0 and NaN)."""
    return (ARRAY if isinstance(x, _ndarray) else FLOAT).sign(x)


def tustin_friction(omega: Num, coulomb: float, stiction: float, viscous: float, stribeck: float) -> Num:
    """Eq (2): F = (alpha0 + alpha1*exp(-beta*|w|) + alpha2*|w|) * sign(w)  [N*m].

    ``coulomb`` = alpha0 [N*m], ``stiction`` = alpha1 [N*m], ``viscous`` = alpha2 [N*m*s/rad],
    ``stribeck`` = beta [s/rad]. At w = 0 this is 0: the holding torque at rest is whatever the
    constraint needs, up to the breakaway alpha0 + alpha1.
    """
    op = ARRAY if isinstance(omega, _ndarray) else FLOAT
    a = abs(omega)
    return (coulomb + stiction * op.exp(-stribeck * a) + viscous * a) * op.sign(omega)


def stribeck_passive(omega: Num, stiction: float, stribeck: float) -> Num:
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
    op = ARRAY if isinstance(omega, _ndarray) else FLOAT
    # f with the sign of omega; f = 0 at omega = 0 (the result is then +-0.0, the sign of omega's zero)
    return op.copysign(stiction * (1.0 - op.exp(-stribeck * abs(omega))), omega)


def dead_zone_torque(delta_theta: Num, stiffness: float, half_width: float) -> Num:
    """Section II.C, the backlash spring: C = 0 inside |dtheta| < j0, K*(dtheta - j0*sign(dtheta)) outside [N*m].

    ``delta_theta`` = theta_s - N*theta_e of eq (3) [rad], ``stiffness`` = K [N*m/rad],
    ``half_width`` = j0 [rad]. The torque that accelerates the load is -C.
    """
    op = ARRAY if isinstance(delta_theta, _ndarray) else FLOAT
    excess = abs(delta_theta) - half_width
    return stiffness * op.where(excess > 0.0, excess, 0.0) * op.sign(delta_theta)


def nonlinear_transmitted_torque(torque_transmitted: Num, delta_theta: Num, stiffness: float) -> Num:
    """Eq (3) solved for w: w = C - K*dtheta [N*m] (C as the physics produced it, dtheta [rad]).

    >>> nonlinear_transmitted_torque(10.0, 0.011, 1e4)   # outside the play: w = -K*j0 with j0 = 0.01
    -100.0
    """
    return torque_transmitted - stiffness * delta_theta


def transmitted_torque_split(delta_theta: Num, stiffness: float, half_width: float, gamma: float) -> tuple[Num, Num]:
    """Eq (3)-(4): C = C0 + w with C0 = K*dtheta and w = -K*j0*(1 - e^(-g*dtheta))/(1 + e^(-g*dtheta)).

    Returns ``(C0, w)`` [N*m]; ``gamma`` [1/rad] sets how sharp the sign approximation is
    ((1 - e^-x)/(1 + e^-x) = tanh(x/2), evaluated as such to avoid overflow).
    """
    op = ARRAY if isinstance(delta_theta, _ndarray) else FLOAT
    c0 = stiffness * delta_theta
    w = -stiffness * half_width * op.tanh(0.5 * gamma * delta_theta)
    return c0, w


# --------------------------------------------------------------------------------------------------
# Section III: the observers' laws (pure; the stateful observers are in actuator_bench.control.observers)
#
# Naming. Eq (2) calls the Coulomb level alpha0 and the stiction *excess* alpha1 (breakaway =
# alpha0 + alpha1). Eq (15)-(19) use alpha0 for the level mu_hat starts from (at rest, the
# breakaway) and alpha1 for the level it decays to (sliding, the Coulomb level). The functions below
# take the physical names: ``breakaway`` = alpha0(eq 2) + alpha1(eq 2) = alpha0(eq 15-19) and
# ``coulomb`` = alpha0(eq 2) = alpha1(eq 15-19). See docs/paper.md.


def contact_half_width(coulomb: float, sigma0: float) -> float:
    """Eq (5): a = alpha0 / sigma0 [rad], with alpha0 the Coulomb level [N*m], sigma0 [N*m/rad].

    >>> contact_half_width(8.0, 1.0e4)
    0.0008
    """
    return coulomb / sigma0


def b_breakaway_at_rest(a: float) -> float:
    """The b of eq (6)/(20) that makes F_hat equal the breakaway torque at rest: b = 2a/pi [rad].

    At rest mu_hat = breakaway / a^3 (initial value of eq 19), so pi*b*a^2*mu_hat/2 = breakaway
    exactly when b = 2a/pi; then the Coulomb part of F_hat is simply a^3 * mu_hat.

    >>> a = 8e-4; abs(math.pi * b_breakaway_at_rest(a) * a**2 * (9.5 / a**3) / 2 - 9.5) < 1e-12
    True
    """
    return 2.0 * a / math.pi


def mu_hat_rhs(mu_hat: float, sign_v: float, e: float, rate: float, a: float, coulomb: float, rho_mu: float = 0.0) -> float:
    """Eq (19) with the correction of eq (46): d mu_hat/dt [N*m/(rad^3*s)].

    d mu_hat/dt = -rate*mu_hat + rate*coulomb/a^3*sign(theta_dot) - rho_mu*e

    ``rate`` = lambda/|theta_dot_s| [1/s], ``a`` of eq (5) [rad], ``coulomb`` = alpha1 of eq (19)
    (= alpha0 of eq 2) [N*m], ``e`` = theta - theta_d [rad], ``rho_mu`` = rho of eq (46)
    [N*m/(rad^4*s)]. The sign of the correction is the one that makes the Lyapunov derivative of
    eq (49)-(50) negative: a lagging load (e < 0 while theta_dot > 0) raises mu_hat.

    >>> mu_hat_rhs(8.0 / 0.1**3, 1.0, 0.0, 10.0, 0.1, 8.0)   # at the Coulomb level: no change
    0.0
    """
    return -rate * mu_hat + rate * coulomb / (a * a * a) * sign_v - rho_mu * e


def mu_hat_closed_form(t: Num, sign_v: float, rate: float, a: float, breakaway: float, coulomb: float) -> Num:
    """Eq (18) (= eq 17 times the sign): solution of eq (19) from mu_hat(0) = breakaway/a^3*sign [N*m/rad^3].

    mu_hat(t) = (coulomb + (breakaway - coulomb) * exp(-rate*t)) / a^3 * sign(theta_dot),
    ``t`` [s] the time since the velocity took its sign. Eq (18) writes the exponent as
    -rate*t*sign(theta_dot); taken literally that diverges for theta_dot < 0 and is not a solution
    of eq (19), so the exponent here uses t >= 0 for both signs (docs/paper.md).

    >>> round(mu_hat_closed_form(0.0, -1.0, 10.0, 1.0, 9.5, 8.0), 12)
    -9.5
    """
    op = ARRAY if isinstance(t, _ndarray) else FLOAT
    decay = op.exp(-rate * t)
    return (coulomb + (breakaway - coulomb) * decay) / (a * a * a) * sign_v


def friction_hat(mu_hat: Num, omega: Num, a: float, b: float, viscous: float) -> Num:
    """Eq (20): F_hat = pi*b*a^2*mu_hat/2 + alpha2*theta_dot [N*m].

    ``mu_hat`` [N*m/rad^3], ``omega`` [rad/s], ``a`` [rad], ``b`` [rad], ``viscous`` = alpha2 [N*m*s/rad].

    >>> a = 8e-4; round(friction_hat(9.5 / a**3, 0.0, a, b_breakaway_at_rest(a), 16.0), 9)
    9.5
    """
    return 0.5 * math.pi * b * a * a * mu_hat + viscous * omega


def dead_zone_rhs(j_dot: float, excitation: float, decay: float, k: float) -> tuple[float, float]:
    """Eq (22) with its correction, as the 2-state system x = (j_hat, j_hat_dot): returns dx/dt.

    d j_hat/dt = j_hat_dot;  d j_hat_dot/dt = -decay*j_hat_dot + k*excitation,
    ``decay`` = alpha2*|theta0|/I [1/s] (see :func:`dead_zone_decay`), ``k`` [1/s^2], ``excitation``
    [rad] (the paper's e; see :class:`actuator_bench.control.observers.DeadZoneObserver`).

    >>> dead_zone_rhs(2.0, 0.0, 1.5, 50.0)
    (2.0, -3.0)
    """
    return j_dot, -decay * j_dot + k * excitation


def dead_zone_decay(viscous: float, theta0: float, inertia: float) -> float:
    """The rate alpha2*|theta0|/I of eq (21)-(22) [1/s]: ``viscous`` [N*m*s/rad], ``theta0`` [rad], ``inertia`` [kg*m^2].

    >>> round(dead_zone_decay(16.0, 1.0, 10.77), 6)
    1.485608
    """
    return viscous * abs(theta0) / inertia


def dead_zone_closed_form(t: Num, j_init: float, j_dot_init: float, decay: float) -> Num:
    """Eq (21) integrated: j(t) = j(0) + j_dot(0)*(1 - exp(-decay*t))/decay [rad] (no correction, e = 0).

    >>> round(dead_zone_closed_form(1e9, 0.01, 0.015, 1.5), 12)
    0.02
    """
    op = ARRAY if isinstance(t, _ndarray) else FLOAT
    return j_init + j_dot_init * (1.0 - op.exp(-decay * t)) / decay


def w_hat_direct(delta_theta: Num, stiffness: float, j: float, gamma: float) -> Num:
    """Eq (25), direct motion (dtheta and its rate of one sign): K*j*(exp(-g|dtheta|) - 1)*sign(dtheta) [N*m].

    >>> round(w_hat_direct(1.0, 1.0e4, 0.01, 20.0), 6)   # -> -K*j*sign = w of eq (24)
    -100.0
    """
    op = ARRAY if isinstance(delta_theta, _ndarray) else FLOAT
    return stiffness * j * (op.exp(-gamma * abs(delta_theta)) - 1.0) * op.sign(delta_theta)


def w_hat_reverse(delta_theta: Num, stiffness: float, j: float, gamma: float) -> Num:
    """Eq (34), reverse motion (dtheta and its rate of opposite signs): the mirror image of eq (25) [N*m].

    >>> w_hat_reverse(0.003, 1.0e4, 0.01, 20.0) == -w_hat_direct(0.003, 1.0e4, 0.01, 20.0)
    True
    """
    return -w_hat_direct(delta_theta, stiffness, j, gamma)


def w_hat(delta_theta: Num, delta_omega: Num, stiffness: float, j: float, gamma: float,
          direct_if_tied: bool | float = True) -> Num:
    """Eq (25)/(34): ŵ switching on sign(dtheta)*sign(dtheta_dot) [N*m].

    Direct (eq 25) when the signs agree, reverse (eq 34) when they differ; when either is 0 the
    choice is ``direct_if_tied`` (the stateful observer keeps its last mode instead).

    >>> w_hat(0.005, 1.0, 1.0e4, 0.01, 20.0) < 0 < w_hat(0.005, -1.0, 1.0e4, 0.01, 20.0)
    True
    """
    op = ARRAY if isinstance(delta_theta, _ndarray) else FLOAT
    s = op.sign(delta_theta) * op.sign(delta_omega)
    tied = op.where(direct_if_tied, 1.0, -1.0)
    # eq (34) is eq (25) negated: multiply by +-1 (exact)
    return w_hat_direct(delta_theta, stiffness, j, gamma) * op.sign_or(s, tied)


def w_error_direct(delta_theta: Num, stiffness: float, j: float, gamma: float) -> Num:
    """w - ŵ of eq (26) with w of eq (24) and ŵ of eq (25): -K*j*exp(-g|dtheta|)*sign(dtheta) [N*m].

    Along any motion with |dtheta| growing (direct motion) it obeys eq (33),
    d w~/dt = -gamma*|dtheta_dot|*w~ exactly (dtheta != 0).

    >>> round(w_error_direct(0.1, 1.0e4, 0.01, 20.0), 6)   # -K*j*e^-2
    -13.533528
    """
    op = ARRAY if isinstance(delta_theta, _ndarray) else FLOAT
    return -stiffness * j * op.exp(-gamma * abs(delta_theta)) * op.sign(delta_theta)


# --------------------------------------------------------------------------------------------------
# Compensators practitioners compare with (docs/compensators.md): their pure laws. The stateful
# observers are in actuator_bench.control.observers, the controller kinds in actuator_bench.control.kinds.


def lugre_g(omega: Num, coulomb: float, stiction: float, stribeck_velocity: float) -> Num:
    """LuGre's Stribeck curve g(w) = alpha0 + alpha1*exp(-(w/omega_s)^2) [N*m] (Canudas de Wit et al. 1995, eq 4).

    ``coulomb`` alpha0 = F_C, ``stiction`` alpha1 = F_S - F_C [N*m], ``stribeck_velocity`` omega_s [rad/s].
    g > 0 needs alpha0 > 0 (g -> alpha0 at high speed).

    >>> lugre_g(0.0, 8.0, 1.5, 0.1), round(lugre_g(0.1, 8.0, 1.5, 0.1), 6)
    (9.5, 8.551819)
    """
    op = ARRAY if isinstance(omega, _ndarray) else FLOAT
    x = omega / stribeck_velocity
    x2 = x * x
    # beyond (w/omega_s)^2 = 700 the exponential is < 1e-304 (clamped so that exp does not underflow)
    return coulomb + stiction * op.exp(-op.where(x2 > 700.0, 700.0, x2))


def lugre_observer_step(z: Num, omega: Num, e: Num, dt: float, k: float, coulomb: float, stiction: float,
                        stribeck_velocity: float, bristle_stiffness: float) -> tuple[Num, Num]:
    """One period of the LuGre observer of Canudas de Wit et al. (1995), with w and e held: (z_hat, dz_hat/dt).

        dz_hat/dt = w - sigma0*|w|/g(w) * z_hat - k*e

    ``z`` z_hat [rad], ``omega`` the measured velocity w [rad/s], ``e`` the position error [rad],
    ``dt`` [s], ``k`` [1/s], sigma0 = ``bristle_stiffness`` [N*m/rad]. With w and e constant the ODE
    is linear in z_hat with rate r = sigma0*|w|/g(w) >= 0, so the step is exact:
    z_hat(dt) = z_hat*E + (w - k*e)*H with E = exp(-r*dt) and H = (1 - E)/r (= dt at r = 0, the
    pure integral of the presliding/resting regime). It is stable for any r*dt (the sliding
    regime is stiff: r*dt ~ 10 at 1 rad/s and 1 ms with the built-in values). The rate returned is
    the right-hand side at the end of the period (what sigma1*dz_hat/dt of F_hat uses).

    >>> z, zd = lugre_observer_step(0.0, 1.0, 0.0, 1.0, 0.0, 8.0, 1.5, 0.1, 1e5)   # slides: z -> g/sigma0
    >>> round(z * 1e5, 9), abs(zd) < 1e-12
    (8.0, True)
    """
    op = ARRAY if isinstance(omega, _ndarray) else FLOAT
    g = lugre_g(omega, coulomb, stiction, stribeck_velocity)
    r = bristle_stiffness * abs(omega) / g
    rdt = r * dt
    # exp(-700) ~ 1e-304: beyond it E is 0 to double precision (clamped so that exp does not underflow)
    E = op.exp(-op.where(rdt > 700.0, 700.0, rdt))
    # H = (1 - E)/r; below r*dt = 1e-5 the series dt*(1 - r*dt/2 + (r*dt)^2/6) is exact to double precision
    # (its first omitted term is (r*dt)^3/24 < 1e-16 relative) and r = 0 gives dt
    small = rdt < 1e-5
    H = op.where(small, dt * (1.0 - rdt * (0.5 - rdt / 6.0)), (1.0 - E) / op.where(small, 1.0, r))
    drive = omega - k * e
    z_next = z * E + drive * H
    return z_next, drive - r * z_next


def friedland_park_gain(omega: Num, k: float, mu: float) -> Num:
    """k*|w|^mu of Friedland & Park (1992): the velocity term of the estimate a_hat = z - k*|w|^mu [N*m].

    ``k`` [N*m/(rad/s)^mu], ``mu`` >= 1 [-]. |w|^mu by numpy's ``power`` in both worlds (one kernel for a
    scalar and an array element, see :func:`_power`).
    """
    return k * _power(abs(omega), mu)


def friedland_park_z_dot(omega: Num, u: Num, a_hat: Num, viscous: float, inertia: float, k: float, mu: float) -> Num:
    """dz/dt of Friedland & Park (1992) for J*dw/dt = u - a*sign(w) - alpha2*w [N*m/s].

        dz/dt = k*mu*|w|^(mu-1) * sign(w) * (u - a_hat*sign(w) - alpha2*w) / J

    With a_hat = z - k*|w|^mu this gives d a_hat/dt = k*mu*|w|^(mu-1)/J * (a - a_hat) wherever w != 0:
    the estimation error decays at the rate k*mu*|w|^(mu-1)/J (their result, with the known viscous
    term alpha2 = ``viscous`` [N*m*s/rad] moved to the known side). ``u`` [N*m] the applied torque,
    ``inertia`` J [kg*m^2]. At w = 0 the rate is 0 (sign(0) = 0): the estimate is held.

    >>> friedland_park_z_dot(2.0, 30.0, 8.0, 1.0, 10.0, 5.0, 1.0)   # 5*1*1*(30 - 8 - 2)/10
    10.0
    """
    op = ARRAY if isinstance(omega, _ndarray) else FLOAT
    s = op.sign(omega)
    return k * mu * _power(abs(omega), mu - 1.0) * s * (u - a_hat * s - viscous * omega) / inertia


def _power(x: Num, y: float | np.ndarray) -> Num:
    """x**y through numpy's general ``power`` loop for floats and arrays alike, bit-identically.

    The exponent is always handed over as an array: for a scalar exponent numpy takes fast paths
    (2.0 -> x*x, 0.5 -> sqrt, ...) that differ in the last bit from its general loop, which is what
    a stacked (array) exponent gets; ``math.pow`` can differ from both.
    """
    if isinstance(x, _ndarray):
        # (a full array: a stride-0 broadcast exponent takes the scalar fast paths too)
        return np.power(x, y if isinstance(y, _ndarray) else np.full(x.shape, y))
    return float(np.power(np.array([x]), np.array([y]))[0])


def binomial_lowpass(omega: Num, tau: float, order: int) -> complex | np.ndarray:
    """Q(j*w) = 1/(1 + j*w*tau)^n, the binomial low-pass of the disturbance observer (continuous time).

    ``omega`` [rad/s], ``tau`` [s] (bandwidth 1/tau rad/s per stage), ``order`` n.

    >>> round(float(abs(binomial_lowpass(10.0, 0.1, 2))), 12)   # 1/|1 + j|^2
    0.5
    """
    return 1.0 / (1.0 + 1j * np.asarray(omega) * tau) ** order


def binomial_zoh(h: float, order: int) -> tuple[list[float], list[float]]:
    """Exact zero-order-hold discretisation of a chain of ``order`` equal first-order lags 1/(tau*s + 1).

    ``h`` = T/tau [-] (sample period over the stage time constant). States x_i (output of stage i):
    x[k+1] = Phi x[k] + Gamma r[k], with Phi lower-triangular Toeplitz, Phi[i][j] = phi[i-j] =
    exp(-h)*h^(i-j)/(i-j)! (the matrix exponential of the chain's Jordan block), and
    Gamma[i] = P(i+1, h) = exp(-h)*sum_{m>i} h^m/m! (the regularised incomplete gamma function: the
    stage-(i+1) step response at t = T, summed as a series so that small h loses no digits).
    Returns (phi[0..order-1], Gamma[0..order-1]).

    >>> phi, gam = binomial_zoh(0.5, 1)
    >>> round(phi[0], 12) == round(math.exp(-0.5), 12), round(gam[0] + phi[0], 12)
    (True, 1.0)
    """
    eh = math.exp(-h)
    phi = []
    term = 1.0
    for m in range(order):
        phi.append(eh * term)
        term = term * h / (m + 1)
    gam = []
    for i in range(order):
        # sum_{m > i} h^m/m!: start at m = i+1
        t = 1.0
        for m in range(1, i + 2):
            t = t * h / m
        s, m = 0.0, i + 1
        while t > 1e-18 * max(s, 1e-300):
            s += t
            m += 1
            t = t * h / m
        gam.append(eh * s)
    return phi, gam


def dead_zone_inverse(torque: Num, stiffness: float, half_width: float, width: float) -> Num:
    """Smooth inverse of the backlash dead zone C = K*dz(p; j0) (section II.C) after Tao & Kokotovic [rad].

    The relative position p = theta_reducer - theta_load that transmits ``torque`` C_d [N*m] through a
    dead zone of half-width j0 = ``half_width`` [rad] and stiffness K = ``stiffness`` [N*m/rad]:
    p_d = C_d/K + j0*sign(C_d), with the sign smoothed as tanh(C_d/``width``) (``width`` [N*m] > 0)
    so that p_d is continuous through C_d = 0 (Tao & Kokotovic's smooth inverse).

    >>> round(dead_zone_inverse(100.0, 1e4, 0.01, 1e-6), 12), dead_zone_inverse(0.0, 1e4, 0.01, 1.0)
    (0.02, 0.0)
    """
    op = ARRAY if isinstance(torque, _ndarray) else FLOAT
    return torque / stiffness + half_width * op.tanh(torque / width)


# --------------------------------------------------------------------------------------------------
# The LuGre friction model as the plant's alternative to eq (2) (``plant.friction.model: lugre``):
# z is the mean bristle deflection [rad]; sigma0 = ``bristle_stiffness`` [N*m/rad], sigma1 =
# ``bristle_damping`` [N*m*s/rad], omega_s = ``stribeck_velocity`` [rad/s]; alpha0 = ``coulomb``,
# alpha1 = ``stiction`` (breakaway alpha0 + alpha1, as in eq 2) [N*m], alpha2 = ``viscous``
# [N*m*s/rad]. g(w) is :func:`lugre_g`; the exact step of z over a period with w held is
# :func:`lugre_observer_step` with k = 0 (the plant's bristles and the observer's share it). The
# native callback of the plant (plant/csrc/passive.c) applies these laws line for line (docs/plant.md).


def lugre_z_dot(z: Num, omega: Num, coulomb: float, stiction: float, stribeck_velocity: float,
                bristle_stiffness: float) -> Num:
    """Bristle dynamics dz/dt = w - sigma0*|w|*z/g(w) [rad/s] (the 1995 paper's eq 2).

    >>> lugre_z_dot(9.5 / 1e5, 1e-9, 8.0, 1.5, 0.1, 1e5) == 0.0   # steady state z = g/sigma0
    True
    """
    g = lugre_g(omega, coulomb, stiction, stribeck_velocity)
    return omega - bristle_stiffness * abs(omega) * z / g


def lugre_bristle_force(z: Num, omega: Num, coulomb: float, stiction: float, stribeck_velocity: float,
                        bristle_stiffness: float, bristle_damping: float) -> Num:
    """The bristle part of the LuGre friction, sigma0*z + sigma1*dz/dt [N*m] (friction sign: opposes motion).

    This is what the plant's native passive callback applies (negated, as a generalized force);
    alpha2*w is MuJoCo's joint damper, as for eq (2).
    """
    zd = lugre_z_dot(z, omega, coulomb, stiction, stribeck_velocity, bristle_stiffness)
    return bristle_stiffness * z + bristle_damping * zd


def lugre_friction(z: Num, omega: Num, coulomb: float, stiction: float, viscous: float, stribeck_velocity: float,
                   bristle_stiffness: float, bristle_damping: float) -> Num:
    """LuGre friction F = sigma0*z + sigma1*dz/dt + alpha2*w [N*m] (the 1995 paper's eq 3), positive opposing w > 0.

    >>> lugre_friction(0.0, 0.0, 8.0, 1.5, 16.0, 0.1, 1e5, 300.0)
    0.0
    """
    return (lugre_bristle_force(z, omega, coulomb, stiction, stribeck_velocity, bristle_stiffness, bristle_damping)
            + viscous * omega)


def lugre_steady_state(omega: Num, coulomb: float, stiction: float, viscous: float, stribeck_velocity: float) -> Num:
    """LuGre friction at constant velocity (dz/dt = 0, z = g(w)*sign(w)/sigma0): F = g(w)*sign(w) + alpha2*w [N*m].

    Independent of sigma0 and sigma1. At w = 0 it is 0 (the bristle holds whatever is below g(0)).

    >>> round(lugre_steady_state(1.0, 8.0, 1.5, 16.0, 0.1), 6), lugre_steady_state(0.0, 8.0, 1.5, 16.0, 0.1)
    (24.0, 0.0)
    """
    op = ARRAY if isinstance(omega, _ndarray) else FLOAT
    return lugre_g(omega, coulomb, stiction, stribeck_velocity) * op.sign(omega) + viscous * omega


def archard_wear_rate(torque_transmitted: Num, omega_reducer: Num, wear_rate: float) -> Num:
    """Growth rate of the backlash half-width, dj0/dt = k_w*|C|*|w_reducer| [rad/s] (Archard's law).

    Archard: worn volume is proportional to normal load times sliding distance; for a gear mesh the
    load is the transmitted torque C [N*m] and the sliding distance grows with the rotation of the
    gear [rad], so the play grows at k_w*|C|*|w| with ``wear_rate`` k_w [rad/(N*m*rad)].

    >>> archard_wear_rate(-20.0, 0.5, 1e-6) == 1e-6 * 20.0 * 0.5
    True
    """
    return wear_rate * abs(torque_transmitted) * abs(omega_reducer)
