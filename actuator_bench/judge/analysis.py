"""What the loop of a scenario will do, predicted without running it: linear loops, margins, limit cycles.

Units SI; angles [rad], torques [N*m] on the reducer output shaft, frequencies [Hz] where a name
says ``_hz``, else [rad/s].

The model (:func:`two_mass_of`)
    Reducer side J1 = reducer inertia + count*rotor_inertia*gear_ratio^2 with the viscous friction
    alpha2 on it (where eq (2) acts) and the drive torque u; load J2; the backlash between them, in
    contact a spring K (and the contact damping D, 0 by default), in the play nothing:

        J1 theta1'' = u - alpha2 theta1' + C,   J2 theta2'' = -C,   dtheta = theta2 - theta1,
        C = K dtheta + D dtheta'   (contact, the offset K*j0 dropped)      or  C = 0 (in the play).

    The rigid model is J = J1 + J2 with alpha2. Coulomb friction, stiction and the Stribeck term do
    not enter the linear model: while the reducer slides they are a constant (plus the viscous
    part); see the describing functions below for what they do at velocity reversals.
    ``plant`` values come from ``sc.plant``, ``nominal`` values from ``sc.nominal`` (no contact
    damping, the drive's nameplate torque limit).

The controller (:func:`linear_controller`)
    The law the scenario's ``controller.kind`` runs, built from :func:`controllers.context_of` like
    the controller itself, as a discrete transfer function y -> -u (u = -C(z) y) on the load encoder
    reading y = theta2(t_k), sampled every control period T:

    * velocity v = backward difference of y, through the optional first-order filter
      ``sensors.velocity_filter_hz`` (alpha = 1 - exp(-2 pi f_c T)), exactly as :mod:`sensors`:
      V(z) = alpha (1 - z^-1)/T / (1 - (1 - alpha) z^-1);
    * PD: C = Kp + Kd V (``pd``, ``coulomb_ff``; ``pd_equiv`` with Kp + rho/r);
    * PID: C = Kp + Kd V + Ki T/(1 - z^-1) (the integral includes the current sample, as
      :class:`controllers.PID`); its anti-windup and clip act only at the drive limit, where the
      saturation describing function takes over;
    * eq (46) correction (``paper_smooth``, ``paper_smooth_w``, ``paper``): phi_k = E phi_{k-1} - rho G e_k
      with E = exp(-r T), G = (1 - E)/r, r = ``controller.observer.lambda_over_theta_s`` (the
      observer's exact hold-equivalent step): C += rho G / (1 - E z^-1);
    * ``paper`` feeds alpha2_nominal * v back through F_hat: C -= alpha2 V (it cancels the plant's
      viscous damping).

    The friction feed-forward of the reference (``coulomb_ff``, ``pid_ff``, the nominal part of
    mu_hat in ``paper_smooth``) and I*theta_dd_d are exogenous inputs: they do not change the loop.
    Left out, and said so in the result: the literal ``paper``'s resets of mu_hat (nominal part and
    correction) at every sign change of the measured velocity - a relay on the differentiated
    encoder that switches the loop between the PD and the PD + correction, which no linear model
    shows - and -w_hat (``paper``, ``paper_smooth_w``), a torque of at most K*j_hat that switches
    with the direct/reverse mode. For ``paper`` the verdict is therefore conservative: ``stable`` is
    never true for it.

The control period (sampled-data loop)
    The runner measures at t_k and applies the command over [t_k, t_k + T) (zero-order hold, no
    computation delay; ``compute_delay`` adds whole periods of delay if a bench has one). The
    linear loops are discretised exactly: the mechanics with a ZOH (``control.c2d``), the
    controller already discrete. Stability = closed-loop poles inside the unit circle; the margins
    are those of L(z) = C(z) P(z) broken at the plant input (``control.stability_margins``).

Sensor quantisation and noise: noise only, not in the linear model (an encoder count is a bounded
error of the measured angle; the velocity filter sets how much of it reaches u).

Describing functions (:func:`limit_cycles`)
    The nonlinearity is cut out where it sits, between reducer and load: input dtheta, output C.
    With the controller closed around the free two-mass model (no spring) the linear part is
    G(jw) = -dtheta/C; the dead zone of half-width j0 and slope K (with the contact damping D,
    gated the same way) has the describing function N(A) = (K + jwD) n(j0/A),

        n(r) = 1 - (2/pi) (asin r + r sqrt(1 - r^2))   (A > j0; 0 below),

    and the torque limit L on the command (``saturation_df``) scales the controller by
    n_s(B) = (2/pi)(asin(L/B) + (L/B) sqrt(1 - (L/B)^2)) for a command amplitude B > L. B follows
    from A and w (the load moves with C alone: theta2 = C/(J2 w^2), B = |H(jw)| |theta2|), so the
    harmonic balance 1 + N(A) G(jw; n_s) = 0 is a function of (A, w) only; a solution is a
    predicted limit cycle if it is stable by the Loeb criterion
    (dX/dA dY/dw - dX/dw dY/dA > 0 for 1 + N G = X + jY). The sampled controller enters through its
    frequency response C(e^{jwT}) times the ZOH (1 - e^{-jwT})/(jwT) (aliasing neglected: the limit
    cycles found are below a tenth of the Nyquist frequency). The contact loop being unstable and no
    stable amplitude found is reported as unbounded growth.

The paper's eq (43)-(50) (:func:`eq47_analysis`)
    The corrected A of eq (47), its eigenvalues and the Lyapunov matrix of eq (48): the paper's
    error model, kept for the equation map (docs/paper.md). It is block-triangular and Hurwitz for
    any Kp, Kd > 0, so it says nothing about the loop's stability; :func:`spr_obstruction` shows
    why the step (49)->(50) cannot hold.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> out = analyze(load_scenario("paper_simulation"))
>>> out["kind"], out["stable"], out["plant"]["limit_cycle"]["predicted"]
('pd', True, False)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import control
import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from ..config.scenario import EXPERIMENT_KINDS, Scenario, Sensors
from ..control.controllers import ControllerContext, context_of, correction_equivalent_gain, pid_bandwidth, pid_gains
from ..control.laws import b_breakaway_at_rest, contact_half_width, dead_zone_decay
from ..errors import ScenarioError

#: kinds whose error model is the paper's eq (43)-(47) (:func:`eq47_analysis`)
EQ47_KINDS = ("paper", "paper_smooth", "paper_smooth_w")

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
    the loop, nor for the compensators of :data:`COMPENSATOR_LEFT_OUT`).
    """

    kind: str
    tf: control.TransferFunction
    gains: dict[str, float]
    terms: tuple[str, ...]
    left_out: tuple[str, ...]
    covered: bool


#: the practitioners' compensators (docs/compensators.md): what of each the PD-based linear loop leaves out
COMPENSATOR_LEFT_OUT: dict[str, str] = {
    "lugre": "the LuGre observer's bristle state z_hat, driven by the measured velocity and -k*e (a nonlinear feedback path)",
    "friedland_park": "the Friedland-Park adaptation of the Coulomb level from the command and the measured velocity",
    "dob": "the disturbance observer's inverse-model loop on the motor encoder (a second measured output)",
    "backlash_inverse": "the dead-zone inverse's gap loop on both encoders (switching on the flank)",
}


def velocity_estimator(period: float, filter_hz: float) -> control.TransferFunction:
    """V(z): backward difference of the reading over ``period`` [s] through the first-order filter
    of cut-off ``filter_hz`` [Hz] (0 = none), as :class:`sensors.SensorBank` computes it."""
    alpha = 1.0 - math.exp(-2.0 * math.pi * filter_hz * period) if filter_hz > 0 else 1.0
    # v_k = v_{k-1} + alpha ((y_k - y_{k-1})/T - v_{k-1})  ->  V = alpha/T (z - 1) / (z - (1 - alpha))
    return control.tf([alpha / period, -alpha / period], [1.0, -(1.0 - alpha)], period)


def linear_controller(ctx: ControllerContext, sensors: Sensors) -> LinearController:
    """The loop part of controller ``ctx.controller.kind`` (module docstring), from its context."""
    c = ctx.controller
    kind = c.kind
    T = ctx.control_period
    V = velocity_estimator(T, sensors.velocity_filter_hz)
    one = control.tf([1.0], [1.0], T)
    kp, kd = ctx.kp, ctx.kd
    gains: dict[str, float] = {}
    terms: list[str] = []
    left: list[str] = []
    o = c.observer
    if kind in ("pid", "pid_ff"):
        kp, ki, kd = pid_gains(ctx.total_inertia, pid_bandwidth(ctx))
        C = kp * one + kd * V + ki * control.tf([T, 0.0], [1.0, -1.0], T)
        gains = {"kp": kp, "ki": ki, "kd": kd}
        terms = ["Kp", "Kd*v", "Ki*integral (current sample included)"]
        left = ["anti-windup and clip (at the drive limit: the saturation describing function)"]
        if kind == "pid_ff" and c.use_friction_hat:
            left.append("friction feed-forward of the reference velocity (exogenous)")
    elif kind == "pd_equiv":
        kp_eq = kp + correction_equivalent_gain(o.rho, o.lambda_over_theta_s)
        C = kp_eq * one + kd * V
        gains = {"kp": kp_eq, "kd": kd}
        terms = ["Kp + rho/r", "Kd*v"]
    elif kind in ("pd", "coulomb_ff"):
        C = kp * one + kd * V
        gains = {"kp": kp, "kd": kd}
        terms = ["Kp", "Kd*v"]
        if kind == "coulomb_ff" and c.use_friction_hat:
            left.append("friction feed-forward of the reference velocity (exogenous)")
    elif kind in ("paper", "paper_smooth", "paper_smooth_w"):
        C = kp * one + kd * V
        gains = {"kp": kp, "kd": kd}
        terms = ["Kp", "Kd*v"]
        if c.use_friction_hat:
            r = o.lambda_over_theta_s
            E = math.exp(-r * T)
            G = (1.0 - E) / r
            # phi_k = E phi_{k-1} - rho G e_k  ->  phi = -rho G z/(z - E) e; u += phi, so C += rho G z/(z - E)
            C = C + control.tf([o.rho * G, 0.0], [1.0, -E], T)
            gains.update({"rho": o.rho, "r": r})
            terms.append("eq (46) correction rho/(s + r) on F_hat (held-input exact step)")
            if kind == "paper":
                C = C - ctx.nominal.friction.viscous * V
                gains["alpha2_measured"] = ctx.nominal.friction.viscous
                terms.append("-alpha2_nominal*v (F_hat's viscous term on the measured velocity)")
                left.append("resets of mu_hat and of the correction at every sign change of the measured velocity "
                            "(a relay on the differentiated encoder: not a linear loop)")
            else:
                left.append("nominal friction part of F_hat (sign of the reference below the deadband: exogenous)")
        if kind in ("paper", "paper_smooth_w") and c.use_w_hat:
            left.append("-w_hat: a torque of at most K*j_hat switching with the direct/reverse mode (a bounded "
                        "disturbance for the loop; paper_smooth_w is judged on paper_smooth's loop)")
    elif kind in COMPENSATOR_LEFT_OUT:
        # the PD law they are built on; their compensation feeds back measurements through a nonlinear
        # or adaptive estimate the linear model does not hold, so the verdict stays conservative
        C = kp * one + kd * V
        gains = {"kp": kp, "kd": kd}
        terms = ["Kp", "Kd*v"]
        left.append(COMPENSATOR_LEFT_OUT[kind])
    elif kind in EXPERIMENT_KINDS:
        raise ScenarioError("controller.kind", kind, "a tracking controller: identification is the experiment of "
                            "`actuator-bench identify`, which has no loop to analyse")
    else:  # pragma: no cover - scenario validation refuses other kinds
        raise ValueError(f"controller.kind {kind!r}: no linear model")
    # the terms the linear model leaves out: the literal paper's resets (with F_hat) and -w_hat, and the
    # compensators' own feedback paths
    covered = not (kind == "paper" and (c.use_friction_hat or c.use_w_hat)) and kind not in COMPENSATOR_LEFT_OUT
    return LinearController(kind, control.tf(C), gains, tuple(terms), tuple(left), covered)


# ---------------------------------------------------------------------------------------------------
# linear loops


def _delay(T: float, periods: int) -> control.TransferFunction:
    return control.tf([1.0], [1.0] + [0.0] * periods, T) if periods > 0 else control.tf([1.0], [1.0], T)


def loop_transfer(m: TwoMass, ctrl: LinearController, mode: str = "contact", compute_delay: int = 0) -> control.TransferFunction:
    """L(z) = C(z) P(z) broken at the plant input, P = ZOH discretisation of u -> theta2 (``mode``:
    contact or rigid), with ``compute_delay`` whole periods of delay [-]."""
    T = ctrl.tf.dt
    plant = mechanics(m, mode)[0, 0]     # u -> theta2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's conditioning note on the polynomial form; poles are checked
        Pd = control.c2d(control.ss2tf(plant), T, method="zoh")
        return control.minreal(ctrl.tf * _delay(T, compute_delay) * Pd, verbose=False)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


#: the margin keys of :func:`loop_summary` (each may be null, with its reason in ``null_reasons``)
MARGIN_KEYS = ("gain_margin_db", "phase_margin_deg", "stability_margin", "crossover_hz", "phase_crossover_hz")
#: a pole of L with | |z| - 1 | below this is on the unit circle (an integrator at z = 1, an undamped mode elsewhere)
UNIT_CIRCLE_TOL = 1e-6
#: python-control's margins are kept only where L itself confirms them at their frequency: |L(wc)| = 1,
#: 1/|L(wpc)| = GM, |1 + L(wms)| = SM within this relative tolerance, and the phase within PHASE_CHECK_DEG
MARGIN_CHECK_RTOL = 1e-2
PHASE_CHECK_DEG = 0.5
#: log-spaced frequencies (1e-4 x Nyquist to Nyquist) on which a loop without a gain crossover is checked for one
CROSSOVER_GRID = 400


def unit_circle_poles(L: control.TransferFunction) -> list[float]:
    """Frequencies [Hz] (>= 0, ascending) of the open-loop poles of the discrete L on the unit circle
    (| |z| - 1 | < :data:`UNIT_CIRCLE_TOL`): 0 for an integrator (z within 1e-4 of 1: a repeated root
    there splits by about the square root of the rounding error), the frequency of an undamped mode
    otherwise (both poles of the pair)."""
    p = np.asarray(L.poles(), dtype=complex)
    on = p[np.abs(np.abs(p) - 1.0) < UNIT_CIRCLE_TOL]
    f = np.where(np.abs(on - 1.0) < 1e-4, 0.0, np.abs(np.angle(on)) / (2.0 * math.pi * L.dt))
    return sorted(float(x) for x in f)


def _poles_note(L: control.TransferFunction) -> str:
    f = unit_circle_poles(L)
    if not f:
        return ""
    at1 = sum(1 for x in f if x == 0.0)
    parts = [f"{at1} at z = 1 ({'an integrator' if at1 == 1 else 'a double integrator' if at1 == 2 else 'integrators'})"] \
        if at1 else []
    modes = sorted({float(f"{x:.6g}") for x in f if x > 0.0})
    if modes:
        parts.append(("an undamped mode at " if len(modes) == 1 else "undamped modes at ")
                     + ", ".join(f"{x:.4g}" for x in modes) + " Hz (|L| infinite there)")
    return f"; L has {len(f)} pole{'s' if len(f) != 1 else ''} on the unit circle: " + ", ".join(parts)


def _response(L: control.TransferFunction, w: float) -> complex:
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return complex(L(np.exp(1j * w * L.dt)))


def _bisect(L: control.TransferFunction, a: float, b: float, g: Any) -> float | None:
    """A root [Hz] of g(L(e^{j 2 pi f T})) between a and b (g changes sign there), by bisection; None
    where L is not finite (a pole)."""
    ga = g(_response(L, 2.0 * math.pi * a))
    for _ in range(60):
        m = 0.5 * (a + b)
        r = _response(L, 2.0 * math.pi * m)
        if not math.isfinite(abs(r)):
            return None
        if (g(r) > 0) == (ga > 0):
            a, ga = m, g(r)
        else:
            b = m
    return 0.5 * (a + b)


def grid_crossings(L: control.TransferFunction, f: np.ndarray, resp: np.ndarray) -> tuple[list[float], list[float]]:
    """The gain crossovers (|L| = 1) and phase crossovers (phase -180 deg: Im L = 0 with Re L < 0) [Hz]
    of L between neighbours of the frequency grid ``f`` [Hz] (``resp``: L there), refined by bisection.
    A sign change of Im L through a pole (through infinity, not zero) is not a crossing."""
    fin = np.isfinite(resp[:-1]) & np.isfinite(resp[1:])
    mag = np.abs(resp)
    gain = []
    for i in np.nonzero(fin & ((mag[:-1] > 1.0) != (mag[1:] > 1.0)))[0]:
        x = _bisect(L, float(f[i]), float(f[i + 1]), lambda r: abs(r) - 1.0)
        if x is not None:
            gain.append(x)
    phase = []
    for i in np.nonzero(fin & (np.sign(resp[:-1].imag) * np.sign(resp[1:].imag) < 0)
                        & ((resp[:-1].real < 0) | (resp[1:].real < 0)))[0]:
        x = _bisect(L, float(f[i]), float(f[i + 1]), lambda r: r.imag)
        r = _response(L, 2.0 * math.pi * x) if x is not None else complex(math.nan)
        if x is not None and math.isfinite(abs(r)) and r.real < 0 and abs(r.imag) <= 1e-6 * abs(r):
            phase.append(x)
    return gain, phase


def margins_of(L: control.TransferFunction) -> tuple[dict[str, float | None], dict[str, str]]:
    """The margins of the discrete loop L (``control.stability_margins``) and why any of them is null.

    Returns ``(values, null_reasons)``: ``values`` has :data:`MARGIN_KEYS` (``gain_margin_db`` [dB],
    ``phase_margin_deg`` [deg], ``stability_margin`` (min |1 + L|), ``crossover_hz`` (|L| = 1) and
    ``phase_crossover_hz`` (phase -180 deg) [Hz]); ``null_reasons`` maps each null one to a reason:
    ``infinite: ...`` (the phase never reaches -180 deg: no gain limit), ``no gain crossover: ...``
    (|L| = 1 found nowhere below the Nyquist frequency), or ``not computed: ...`` when python-control
    fails on the loop (e.g. its frequency-response fallback on a double integrator, which it cannot
    evaluate near z = 1), when its value is not confirmed by L at its own frequency (e.g. a "phase
    crossover" at an undamped mode, where |L| is infinite and no margin is defined), or when L,
    evaluated on :data:`CROSSOVER_GRID` log-spaced frequencies from 1e-4 x Nyquist up to Nyquist
    (:func:`grid_crossings`), has a crossing python-control missed that would decide the margin (a
    gain crossover of smaller |PM| by more than :data:`PHASE_CHECK_DEG`, a phase crossover of GM
    nearer 0 dB by more than 0.1 dB, or any where it reports none). Never raises on a valid loop.
    """
    T = L.dt
    nyq = 0.5 / T
    vals: dict[str, float | None] = dict.fromkeys(MARGIN_KEYS)
    why: dict[str, str] = {}

    def hz(w: float) -> float | None:
        return _finite(w / (2.0 * math.pi)) if w is not None and math.isfinite(w) and w > 0 else None

    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # python-control falls back to its frequency-response method: noted, fine
            gm, pm, sm, wpc, wgc, wms = (float(x) for x in control.stability_margins(L))
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        reason = (f"not computed: python-control's stability_margins failed on this loop ({type(exc).__name__}"
                  f"{': ' + msg if msg else ''}){_poles_note(L)}")
        return vals, dict.fromkeys(MARGIN_KEYS, reason)
    f = np.geomspace(1e-4 * nyq, nyq * (1.0 - 1e-6), CROSSOVER_GRID)   # [Hz]: the crossings python-control may miss
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = np.asarray(L(np.exp(2j * math.pi * f * T)), dtype=complex).reshape(-1)
    grid_gain, grid_phase = grid_crossings(L, f, resp)
    grid = f"{CROSSOVER_GRID} frequencies from {f[0]:.3g} Hz to the Nyquist frequency {nyq:.4g} Hz"
    note = _poles_note(L)
    fpc, fgc = hz(wpc), hz(wgc)
    # gain margin and its phase crossover
    if not math.isfinite(gm):
        why["gain_margin_db"] = why["phase_crossover_hz"] = (
            f"infinite: the phase of L crosses -180 deg at none of {grid}; python-control finds no crossing either"
            if not grid_phase else
            f"not computed: python-control finds no phase crossover, but the phase of L crosses -180 deg at "
            f"{grid_phase[0]:.4g} Hz{note}")
    elif gm > 0 and fpc is not None:
        r = _response(L, wpc)
        other = [(x, 20.0 * math.log10(1.0 / abs(_response(L, 2.0 * math.pi * x)))) for x in grid_phase
                 if abs(x / fpc - 1.0) > 1e-3]
        gm_db = 20.0 * math.log10(gm)
        closer = [(x, g) for x, g in other if abs(g) < abs(gm_db) - 0.1]
        if not (math.isfinite(abs(r)) and abs(abs(r) * gm - 1.0) <= MARGIN_CHECK_RTOL
                and abs(abs(math.degrees(np.angle(r))) - 180.0) <= PHASE_CHECK_DEG):
            why["gain_margin_db"] = why["phase_crossover_hz"] = (
                f"not computed: python-control's phase crossover at {wpc / (2 * math.pi):.4g} Hz (GM {gm:.4g}) is "
                f"not confirmed by L there (|L| = {abs(r):.4g}, phase {math.degrees(np.angle(r)):.4g} deg){note}")
        elif closer:
            x, g = min(closer, key=lambda c: abs(c[1]))
            why["gain_margin_db"] = why["phase_crossover_hz"] = (
                f"not computed: python-control's phase crossover at {wpc / (2 * math.pi):.4g} Hz ({gm_db:.4g} dB) is "
                f"not the one nearest 0 dB: L also crosses -180 deg at {x:.4g} Hz ({g:.4g} dB){note}")
        else:
            vals["gain_margin_db"], vals["phase_crossover_hz"] = gm_db, fpc
    else:
        why["gain_margin_db"] = why["phase_crossover_hz"] = \
            f"not computed: python-control gave GM {gm:.4g} at {wpc:.4g} rad/s{note}"
    # phase margin and its gain crossover
    if not math.isfinite(wgc) or not math.isfinite(pm):
        mag = np.abs(resp)
        fin = np.isfinite(mag)
        if grid_gain:
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"not computed: python-control finds no gain crossover, but |L| = 1 at {grid_gain[0]:.4g} Hz{note}")
        else:
            side = (f"|L| < 1 (at most {mag[fin].max():.3g})" if fin.any() and mag[fin].max() < 1.0 else
                    f"|L| > 1 (at least {mag[fin].min():.3g})" if fin.any() else "|L| not finite")
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"no gain crossover: {side} at {grid}; python-control finds none either")
    else:
        r = _response(L, wgc)
        ph = float(np.remainder(math.degrees(np.angle(r)), 360.0) - 180.0)
        other = [(x, float(np.remainder(math.degrees(np.angle(_response(L, 2.0 * math.pi * x))), 360.0) - 180.0))
                 for x in grid_gain if fgc is None or abs(x / fgc - 1.0) > 1e-3]
        closer = [(x, p) for x, p in other if abs(p) < abs(pm) - PHASE_CHECK_DEG]
        if not (math.isfinite(abs(r)) and abs(abs(r) - 1.0) <= MARGIN_CHECK_RTOL and abs(ph - pm) <= PHASE_CHECK_DEG
                and fgc is not None):
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"not computed: python-control's gain crossover at {wgc / (2 * math.pi):.4g} Hz (PM {pm:.4g} deg) is not "
                f"confirmed by L there (|L| = {abs(r):.4g}){note}")
        elif closer:
            x, p = min(closer, key=lambda c: abs(c[1]))
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"not computed: python-control's gain crossover at {wgc / (2 * math.pi):.4g} Hz (PM {pm:.4g} deg) is not "
                f"the one of smallest |PM|: |L| = 1 also at {x:.4g} Hz (PM {p:.4g} deg){note}")
        else:
            vals["phase_margin_deg"], vals["crossover_hz"] = pm, fgc
    # stability margin: the Nyquist plot's closest approach to -1
    if math.isfinite(sm):
        r = _response(L, wms) if math.isfinite(wms) else complex(math.nan)
        if math.isfinite(wms) and math.isfinite(abs(r)) and abs(abs(1.0 + r) - sm) <= MARGIN_CHECK_RTOL * max(sm, 1e-12):
            vals["stability_margin"] = sm
        else:
            why["stability_margin"] = (f"not computed: python-control's min |1 + L| = {sm:.4g} at {wms / (2 * math.pi):.4g} Hz "
                                       f"is not confirmed by L there{note}")
    else:
        why["stability_margin"] = f"not computed: python-control found no minimum of |1 + L| (it gave {sm}){note}"
    return vals, why


def loop_summary(L: control.TransferFunction) -> dict[str, Any]:
    """Closed-loop stability (poles of L/(1 + L) inside the unit circle) and the margins of L.

    ``gain_margin_db`` (negative: the loop is unstable, or only a gain *reduction* destabilises
    it), ``phase_margin_deg``, ``crossover_hz`` (where |L| = 1), ``phase_crossover_hz``,
    ``stability_margin`` (min |1 + L|), each null where it is infinite or undefined or python-control
    cannot compute it, with the reason in ``null_reasons`` (:func:`margins_of`); ``max_pole_abs``
    (largest closed-loop |z|), ``dominant_pole_hz`` and ``dominant_pole_rate`` [1/s] (its continuous
    equivalent), ``unit_circle_poles_hz`` (the open-loop poles of L on the unit circle).
    """
    T = L.dt
    cl = control.feedback(L, 1)
    poles = np.asarray(cl.poles(), dtype=complex)
    rmax = float(np.max(np.abs(poles))) if poles.size else 0.0
    vals, why = margins_of(L)
    # the dominant closed-loop pole's continuous equivalent
    dom = poles[np.argmax(np.abs(poles))] if poles.size else 0.0
    s_dom = np.log(dom) / T if abs(dom) > 0 else complex(-np.inf)
    return {"stable": bool(rmax < 1.0), "max_pole_abs": rmax,
            "dominant_pole_hz": abs(float(s_dom.imag)) / (2.0 * math.pi),
            "dominant_pole_rate": float(s_dom.real),
            **vals, "null_reasons": why, "unit_circle_poles_hz": unit_circle_poles(L)}


def loop_margins(ctx: ControllerContext, sensors: Sensors, nominal: TwoMass | None = None) -> dict[str, Any]:
    """For compare: the controller's linear loop on the **nominal** rigid and contact two-mass model.

    ``nominal`` defaults to the nominal two-mass model of the context (its inertias, viscous
    friction, backlash stiffness; no contact damping). Returns ``{"rigid": {...}, "contact": {...}}``
    with the keys of :func:`loop_summary`, and the kind and its gains.
    """
    if nominal is None:
        n = ctx.nominal
        nominal = TwoMass(n.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count), n.load_inertia, n.backlash.stiffness,
                          0.0, n.friction.viscous, n.backlash.half_width, ctx.torque_limit, n.friction.coulomb,
                          n.friction.breakaway)
    lc = linear_controller(ctx, sensors)
    return {"kind": lc.kind, "gains": lc.gains,
            "rigid": loop_summary(loop_transfer(nominal, lc, "rigid")),
            "contact": loop_summary(loop_transfer(nominal, lc, "contact"))}


# ---------------------------------------------------------------------------------------------------
# describing functions


def dead_zone_df(amplitude: Any, half_width: float, slope: float = 1.0) -> Any:
    """Describing function of a dead zone of half-width j0 [rad] and slope K outside, for a sine of
    amplitude A [rad]: K (1 - (2/pi)(asin(j0/A) + (j0/A) sqrt(1 - (j0/A)^2))) for A > j0, else 0.

    >>> round(float(dead_zone_df(2.0, 1.0)), 6)          # 1 - (2/pi)(pi/6 + sqrt(3)/4)
    0.391002
    """
    a = np.asarray(amplitude, dtype=float)
    r = np.clip(half_width / np.where(a > 0, a, np.inf), 0.0, 1.0)
    out = slope * (1.0 - (2.0 / math.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r)))
    return float(out) if out.ndim == 0 else out


def saturation_df(amplitude: Any, limit: float) -> Any:
    """Describing function of a unit-slope saturation at +-``limit`` for a sine of amplitude B:
    1 for B <= limit, (2/pi)(asin(L/B) + (L/B) sqrt(1 - (L/B)^2)) above (the dead zone's complement).

    >>> round(float(saturation_df(2.0, 1.0)), 6)
    0.608998
    """
    a = np.asarray(amplitude, dtype=float)
    r = np.clip(limit / np.where(a > 0, a, np.inf), 0.0, 1.0)
    out = np.where(a <= limit, 1.0, (2.0 / math.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r)))
    return float(out) if out.ndim == 0 else out


def biased_dead_zone_df(bias_torque: float, amplitude: Any, half_width: float, slope: float,
                        points: int = 512) -> tuple[Any, Any]:
    """Dual-input describing function of the dead zone when it must transmit a mean torque C0.

    For dtheta = b + A sin(wt) the output's mean is set to ``bias_torque`` C0 [N*m] (the load's mean
    acceleration demand, e.g. J2*|theta_dd_d|: it holds the load on one flank) by the offset b, and
    the fundamental's gain N_A = (1/(pi A)) * integral of y sin is returned with b: ``(N_A [N*m/rad], b [rad])``.
    Computed by quadrature on ``points`` phases (the closed form :func:`dead_zone_df` is the C0 = 0 case).

    >>> n, b = biased_dead_zone_df(0.0, 2.0, 1.0, 1.0)    # closed form 0.391002 (512-phase quadrature)
    >>> round(float(n), 5), float(b)
    (0.391, 0.0)
    """
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    th = (np.arange(points) + 0.5) * (2.0 * math.pi / points)
    sn = np.sin(th)

    def dz(x: np.ndarray) -> np.ndarray:
        return slope * np.sign(x) * np.maximum(np.abs(x) - half_width, 0.0)

    lo = np.zeros_like(A)
    hi = half_width + abs(bias_torque) / slope + A
    if bias_torque != 0.0:
        for _ in range(60):   # bisection on b: the mean output grows monotonically with b
            mid = 0.5 * (lo + hi)
            y0 = dz(mid[:, None] + A[:, None] * sn[None, :]).mean(axis=1)
            big = y0 > abs(bias_torque)
            hi = np.where(big, mid, hi)
            lo = np.where(big, lo, mid)
    b = 0.5 * (lo + hi) if bias_torque != 0.0 else lo
    y = dz(b[:, None] + A[:, None] * sn[None, :])
    n = 2.0 * (y * sn[None, :]).mean(axis=1) / A
    if np.ndim(amplitude) == 0:
        return float(n[0]), float(b[0])
    return n.reshape(np.shape(amplitude)), b.reshape(np.shape(amplitude))


def coulomb_df(velocity_amplitude: Any, coulomb: float, mean_velocity: float = 0.0) -> Any:
    """Describing function of Coulomb friction F = Fc*sign(v) for v = v0 + V sin(wt), as a damping
    [N*m*s/rad]: the fundamental of F is in phase with the velocity, c_f = (4 Fc/(pi V)) sqrt(1 - (v0/V)^2)
    for V > |v0| (the velocity reverses every cycle), 0 for V <= |v0| (the shaft slides one way: F constant).

    >>> round(float(coulomb_df(2.0, 8.0)), 6), float(coulomb_df(1.0, 8.0, 2.0))
    (5.092958, 0.0)
    """
    v = np.asarray(velocity_amplitude, dtype=float)
    vv = np.where(v > 0, v, np.inf)
    q = np.clip(abs(mean_velocity) / vv, 0.0, 1.0)
    out = np.where(v > abs(mean_velocity), 4.0 * coulomb / (math.pi * vv) * np.sqrt(1.0 - q * q), 0.0)
    return float(out) if out.ndim == 0 else out


def _zoh(w: np.ndarray, T: float) -> np.ndarray:
    x = w * T
    return np.where(x > 0, (1.0 - np.exp(-1j * x)) / (1j * np.where(x > 0, x, 1.0)), 1.0)


class HarmonicBalance:
    """Harmonic balance of the drive train with its controller and three nonlinearities (module docstring).

    For a dtheta = A sin(wt) the backlash transmits C = N(A) dtheta (phasors), N = n(j0/A)(K + jwD); the
    load moves with C alone, theta2 = C/(J2 w^2); the command is u = -n_s(B) H(jw) theta2 with
    B = |H theta2| and H = C(e^{jwT}) ZOH(jw) (delayed by ``compute_delay`` periods); the reducer
    angle theta1 = theta2 - dtheta must then satisfy its own equation
    (J1 s^2 + (alpha2 + c_f(V)) s) theta1 = u + C, s = jw, with the Coulomb friction's describing
    function c_f at the reducer velocity amplitude V = w |theta1| around the mean velocity
    ``mean_velocity`` [rad/s] (None: the reducer slides one way, friction constant). Everything is
    explicit in (A, w):

        Phi(A, w) = 1 + N(A) G(jw),  G = (P1 + J2 s^2 + n_s H) / (J2 s^2 P1),  P1 = J1 s^2 + (alpha2 + c_f) s,

    and Phi = 0 is a harmonic-balance solution (without friction and saturation it is 1 + N G = 0 with
    G = -dtheta/C of the loop cut at the backlash).
    """

    def __init__(self, m: TwoMass, ctrl: LinearController, compute_delay: int = 0,
                 mean_velocity: float | None = None, bias_torque: float = 0.0) -> None:
        self.m = m
        self.bias_torque = bias_torque
        self.T = float(ctrl.tf.dt)
        self.ctrl = ctrl
        self.delay = compute_delay
        self.mean_velocity = mean_velocity

    def h(self, w: np.ndarray) -> np.ndarray:
        """H(jw) = C(e^{jwT}) ZOH(jw) e^{-jw T delay}: the sampled controller seen from continuous time [N*m/rad]."""
        z = np.exp(1j * w * self.T)
        return np.asarray(self.ctrl.tf(z)) * _zoh(w, self.T) * z ** (-self.delay)

    def parts(self, A: np.ndarray, w: np.ndarray, H: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Phi and the amplitudes of the signals for (A, w) broadcast together (A [rad], w [rad/s])."""
        m = self.m
        H = self.h(w) if H is None else H
        s = 1j * w
        if self.bias_torque == 0.0:
            n = dead_zone_df(A, m.half_width)
        else:
            AA = np.asarray(A, dtype=float)
            uniq, inv = np.unique(AA, return_inverse=True)   # N_A depends on A only: once per amplitude
            nb, _ = biased_dead_zone_df(self.bias_torque, uniq, m.half_width, m.stiffness)
            n = np.asarray(nb)[inv].reshape(AA.shape) / m.stiffness
        N = n * (m.stiffness + s * m.damping)
        C = N * A
        th2 = C / (m.j2 * w * w)
        B = np.abs(H * th2)
        ns = saturation_df(B, m.torque_limit)
        V = w * np.abs(th2 - A)
        cf = 0.0 if self.mean_velocity is None else coulomb_df(V, m.coulomb, self.mean_velocity)
        P1 = m.j1 * s * s + (m.viscous + cf) * s
        G = (P1 + m.j2 * s * s + ns * H) / (m.j2 * s * s * P1)
        return {"phi": 1.0 + N * G, "command": B, "saturation_df": ns, "transmitted": np.abs(C),
                "reducer_velocity": V, "friction_df": np.broadcast_to(cf, np.shape(V))}

    def phi(self, A: float, w: float) -> complex:
        """Phi(A, w) (zero at a solution)."""
        return complex(self.parts(np.array([A]), np.array([w]))["phi"][0])


def limit_cycles(m: TwoMass, ctrl: LinearController, compute_delay: int = 0, mean_velocity: float | None = None,
                 bias_torque: float = 0.0, amplitudes: int = 240, frequencies: int = 2400,
                 w_min: float = 2 * math.pi * 0.02) -> dict[str, Any]:
    """Solutions of the harmonic balance (:class:`HarmonicBalance`) on dtheta amplitudes from j0 to 1e4 j0
    and frequencies from ``w_min`` [rad/s] to the Nyquist frequency, refined by Newton, each tested by
    Loeb's criterion (dX/dA dY/dw - dX/dw dY/dA > 0 for Phi = X + jY: a stable cycle).

    Returns ``solutions`` (each: ``amplitude_rad``, ``frequency_hz``, ``stable``, ``command_amplitude``
    [N*m], ``saturated``, ``transmitted_amplitude`` [N*m], ``reducer_velocity_amplitude`` [rad/s],
    ``equivalent_stiffness`` n(j0/A) K [N*m/rad]), sorted by amplitude.
    """
    hb = HarmonicBalance(m, ctrl, compute_delay, mean_velocity, bias_torque)
    j0 = m.half_width
    T = hb.T
    w = np.geomspace(w_min, math.pi / T * 0.999, frequencies)
    A = j0 * (1.0 + np.geomspace(1e-6, 1e4, amplitudes))
    H = hb.h(w)
    phi = hb.parts(A[:, None], w[None, :], H[None, :])["phi"]
    im, re = phi.imag, phi.real
    sols: list[dict[str, Any]] = []
    prev: list[tuple[float, float]] = []
    for i in range(A.size):
        row = im[i]
        idx = np.nonzero(np.sign(row[:-1]) * np.sign(row[1:]) < 0)[0]
        cur = []
        for k in idx:
            t = row[k] / (row[k] - row[k + 1])
            cur.append((math.exp(math.log(w[k]) + t * math.log(w[k + 1] / w[k])), re[i, k] + t * (re[i, k + 1] - re[i, k])))
        for wk, f in cur:
            for wp, fp in prev:
                if abs(math.log(wk / wp)) < 0.05 and f * fp < 0:
                    sol = _refine(hb, float(A[i - 1]), float(A[i]), math.sqrt(wk * wp))
                    if sol is not None and not any(abs(x["amplitude_rad"] / sol["amplitude_rad"] - 1) < 1e-4 and
                                                   abs(x["frequency_hz"] / sol["frequency_hz"] - 1) < 1e-4 for x in sols):
                        sols.append(sol)
        prev = cur
    return {"solutions": sorted(sols, key=lambda x: x["amplitude_rad"]), "mean_velocity": mean_velocity}


def _refine(hb: HarmonicBalance, A0: float, A1: float, w0: float) -> dict[str, Any] | None:
    """Newton (scipy ``fsolve``) on Phi(A, w) = 0 from A in [A0, A1], w0; Loeb's test at the solution."""
    from scipy.optimize import fsolve

    j0 = hb.m.half_width

    def unpack(x: np.ndarray) -> tuple[float, float]:
        return j0 * (1.0 + math.exp(x[0])), math.exp(x[1])

    def F(x: np.ndarray) -> list[float]:
        p = hb.phi(*unpack(x))
        return [p.real, p.imag]

    x0 = np.array([math.log(math.sqrt((A0 - j0) * (A1 - j0)) / j0), math.log(w0)])
    x, _, ier, _ = fsolve(F, x0, full_output=True, xtol=1e-12)
    A, w = unpack(x)
    if ier != 1 or abs(hb.phi(A, w)) > 1e-6 or not (0 < w < math.pi / hb.T) or not (A0 / 2 < A < 2 * A1):
        return None
    hA, hw = 1e-5 * (A - j0), 1e-6 * w
    dA = (hb.phi(A + hA, w) - hb.phi(A - hA, w)) / (2 * hA)
    dw = (hb.phi(A, w + hw) - hb.phi(A, w - hw)) / (2 * hw)
    loeb = dA.real * dw.imag - dw.real * dA.imag
    p = hb.parts(np.array([A]), np.array([w]))
    B = float(p["command"][0])
    return {"amplitude_rad": A, "frequency_hz": w / (2 * math.pi), "stable": bool(loeb > 0),
            "command_amplitude": B, "saturated": bool(B > hb.m.torque_limit),
            "transmitted_amplitude": float(p["transmitted"][0]),
            "reducer_velocity_amplitude": float(p["reducer_velocity"][0]),
            "equivalent_stiffness": float(abs(p["transmitted"][0]) / A)}


# ---------------------------------------------------------------------------------------------------
# the verdict


def predicted_cycle(m: TwoMass, ctrl: LinearController, cases: Sequence[tuple[float, float]], rate_bound: float,
                    compute_delay: int = 0) -> dict[str, Any]:
    """The limit-cycle verdict: harmonic balance for each (mean reducer speed [rad/s], bias torque [N*m])
    in ``cases`` (:func:`reference_cases`: the reference's peak speed with the largest torque its
    acceleration demands of the backlash, J2*max|theta_dd_d|; and rest, where the reference rests).

    A solution counts as a predicted limit cycle when it is stable (Loeb), survives the bias (the
    dual-input describing function, :func:`biased_dead_zone_df`: a load pressed on one flank by its
    acceleration demand must be pulled off it by the cycle) and its flank-to-flank contact reversals,
    two per cycle, exceed ``rate_bound`` [1/s] (``metrics.max_contact_reversal_rate``, the bound the
    run's judge applies). The reported cycle is that of the first case that predicts one;
    ``cases`` holds all, with every solution found.
    """
    out = []
    for v, bias in cases:
        r = limit_cycles(m, ctrl, compute_delay, mean_velocity=float(v), bias_torque=float(bias))
        rel = [s for s in r["solutions"] if s["stable"] and 2.0 * s["frequency_hz"] > rate_bound]
        best = min(rel, key=lambda s: s["amplitude_rad"]) if rel else None
        out.append({"mean_velocity": float(v), "bias_torque": float(bias), "predicted": best is not None,
                    "amplitude_rad": best["amplitude_rad"] if best else None,
                    "frequency_hz": best["frequency_hz"] if best else None, "cycle": best,
                    "solutions": r["solutions"]})
    hit = [c for c in out if c["predicted"]]
    first = hit[0] if hit else None
    cyc = first["cycle"] if first else None
    return {"predicted": first is not None,
            "amplitude_rad": first["amplitude_rad"] if first else None,
            "frequency_hz": first["frequency_hz"] if first else None,
            "reversal_rate": 2.0 * first["frequency_hz"] if first else None,
            "mean_velocity": first["mean_velocity"] if first else None,
            "bias_torque": first["bias_torque"] if first else None,
            "command_amplitude": cyc["command_amplitude"] if cyc else None,
            "transmitted_amplitude": cyc["transmitted_amplitude"] if cyc else None,
            "saturated": cyc["saturated"] if cyc else None,
            "mechanism": ("backlash dead zone" + (" + torque limit" if cyc["saturated"] else "")) if cyc else None,
            "rate_bound": rate_bound, "cases": out}


def analyze_model(m: TwoMass, ctrl: LinearController, cases: Sequence[tuple[float, float]] = ((0.0, 0.0),),
                  rate_bound: float = 1.0, compute_delay: int = 0) -> dict[str, Any]:
    """Linear loops (contact, rigid), describing-function limit cycles (:func:`predicted_cycle`) and the
    verdict for one model: ``stable`` is True only when every check in ``checks`` passes."""
    contact = loop_summary(loop_transfer(m, ctrl, "contact", compute_delay))
    rigid = loop_summary(loop_transfer(m, ctrl, "rigid", compute_delay))
    lc = predicted_cycle(m, ctrl, cases, rate_bound, compute_delay)
    unstable = [name for name, lo in (("contact", contact), ("rigid", rigid)) if not lo["stable"]]
    if lc["predicted"]:
        lc_detail = (f"predicted: dtheta amplitude {lc['amplitude_rad']:.4g} rad at {lc['frequency_hz']:.4g} Hz "
                     f"({lc['mechanism']}; reducer speed {lc['mean_velocity']:.3g} rad/s, bias {lc['bias_torque']:.3g} N*m)")
    elif unstable:
        lo = contact if not contact["stable"] else rigid
        lc_detail = (f"none found; the {' and '.join(unstable)} loop grows at {lo['dominant_pole_hz']:.3g} Hz "
                     f"({lo['dominant_pole_rate']:.3g} 1/s) until the torque limit and friction bound it")
    else:
        lc_detail = "none"
    checks = [
        {"name": "contact loop (backlash closed, K)", "ok": contact["stable"],
         "detail": f"largest closed-loop |z| = {contact['max_pole_abs']:.6f}"},
        {"name": "rigid loop", "ok": rigid["stable"], "detail": f"largest closed-loop |z| = {rigid['max_pole_abs']:.6f}"},
        {"name": "limit cycle (describing functions)", "ok": not lc["predicted"] and not unstable, "detail": lc_detail},
        {"name": "linear model covers the controller", "ok": ctrl.covered,
         "detail": "yes" if ctrl.covered else "no: " + "; ".join(ctrl.left_out)},
    ]
    stable = all(c["ok"] for c in checks)
    keys = ("gain_margin_db", "phase_margin_deg", "crossover_hz")
    margins = {**{k: contact[k] for k in keys},
               "null_reasons": {k: v for k, v in contact["null_reasons"].items() if k in keys}}
    return {"stable": stable, "limit_cycle": lc, "margins": margins, "contact": contact, "rigid": rigid,
            "checks": checks, "two_mass": {**asdict(m), "resonance_hz": m.resonance / (2 * math.pi),
                                           "antiresonance_hz": m.antiresonance / (2 * math.pi)}}


def reference_cases(sc: Scenario, load_inertia: float) -> list[tuple[float, float]]:
    """(mean reducer speed [rad/s], bias torque [N*m]) pairs the limit-cycle check is made at.

    The reference's peak |omega_d| over the run with the largest acceleration demand
    ``load_inertia`` * max|theta_dd_d| (a cycle that survives it is there all along; the windows of
    smaller demand around an acceleration reversal are too short for one to build up - measured, see
    docs/analysis.md), and, where the reference rests for at least 0.5 s (a step after its time, a ramp
    before its start), speed 0 with the demand there (0).
    """
    from ..control.reference import reference_arrays

    T = sc.sim.control_period
    t = np.arange(sc.sim.n_control) * T
    _, om, al = reference_arrays(sc.reference, t)
    out = []
    if om.size and float(np.max(np.abs(om))) > 0:
        out.append((float(np.max(np.abs(om))), load_inertia * float(np.max(np.abs(al)))))
    rest = np.abs(om) < 1e-12
    if not out or np.count_nonzero(rest) * T >= 0.5:
        out.append((0.0, load_inertia * float(np.max(np.abs(al[rest]))) if rest.any() else 0.0))
    return out


def analyze(sc: Scenario, compute_delay: int = 0) -> dict[str, Any]:
    """The prediction for scenario ``sc``: its controller kind's loop on the plant and on the nominal model.

    Top level: ``kind``, ``gains`` (output shaft, SI), ``stable`` (the plant's), ``plant`` and
    ``nominal`` blocks (:func:`analyze_model`: ``stable``, ``limit_cycle``, ``margins`` of the
    contact loop, the ``contact``/``rigid`` loop summaries, the ``checks``), ``linear_controller``
    (terms and what it leaves out). JSON-able.
    """
    ctx = context_of(sc)
    ctrl = linear_controller(ctx, sc.sensors)
    bound = sc.metrics.max_contact_reversal_rate
    mp, mn = two_mass_of(sc, "plant"), two_mass_of(sc, "nominal")
    plant = analyze_model(mp, ctrl, reference_cases(sc, mp.j2), bound, compute_delay)
    nominal = analyze_model(mn, ctrl, reference_cases(sc, mn.j2), bound, compute_delay)
    return {"scenario": sc.name, "kind": ctrl.kind, "gains": ctrl.gains, "stable": plant["stable"],
            "control_period": ctx.control_period, "compute_delay_periods": compute_delay,
            "velocity_filter_hz": sc.sensors.velocity_filter_hz,
            "linear_controller": {"terms": list(ctrl.terms), "left_out": list(ctrl.left_out), "covered": ctrl.covered},
            "plant": plant, "nominal": nominal}


def _margin_text(value: float | None, reason: str | None, fmt: str) -> str:
    """A margin as ``analyze`` prints it: the value, ``inf`` (no phase crossover), ``none`` (no gain
    crossover) or ``n/a`` (not computed; the reason follows on its own line)."""
    if value is not None:
        return fmt.format(value)
    if reason is None:
        return "-"
    if reason.startswith("infinite"):
        return "inf"
    return "none" if reason.startswith("no gain crossover") else "n/a"


def summary_lines(res: Mapping[str, Any]) -> list[str]:
    """The text ``analyze`` prints: a few lines saying what the JSON says."""
    g = ", ".join(f"{k} = {v:.5g}" for k, v in res["gains"].items())
    out = [f"{res['scenario']}: {res['kind']} ({g}; output shaft SI), control period {res['control_period'] * 1e3:g} ms"]
    for which in ("plant", "nominal"):
        b = res[which]
        mg = b["margins"]
        why = mg.get("null_reasons", {})
        gm = _margin_text(mg["gain_margin_db"], why.get("gain_margin_db"), "{:.3g} dB")
        pm = _margin_text(mg["phase_margin_deg"], why.get("phase_margin_deg"), "{:.3g} deg")
        fc = _margin_text(mg["crossover_hz"], why.get("crossover_hz"), "{:.3g} Hz")
        bad = [c for c in b["checks"] if not c["ok"]]
        verdict = "stable" if b["stable"] else "NOT stable: " + "; ".join(f"{c['name']}: {c['detail']}" for c in bad)
        out.append(f"  {which:<7}: contact loop {'stable' if b['contact']['stable'] else 'UNSTABLE'} (GM {gm}, PM {pm}, "
                   f"crossover {fc}), rigid loop {'stable' if b['rigid']['stable'] else 'UNSTABLE'} -> {verdict}")
        for reason in dict.fromkeys(r for r in why.values() if r.startswith("not computed")):   # why n/a, once each
            keys = [k for k, r in why.items() if r == reason]
            out.append(f"           contact loop {', '.join(keys)} n/a: {reason}")
    out.append(f"stable: {res['stable']}" + ("" if res["stable"] else " (plant: see above)"))
    return out


# ---------------------------------------------------------------------------------------------------
# measured: what the traces show (the judge of the prediction)


def measured_oscillation(traces: Mapping[str, np.ndarray], half_width: float, control_period: float,
                         settle: float = 0.0, window: np.ndarray | None = None) -> dict[str, Any]:
    """Limit-cycle indicators of a run's traces over t >= ``settle``.

    ``reversal_rate`` [1/s]: flank-to-flank contact reversals of ``delta_theta`` (beyond +-j0, one
    flank then the other) minus those of the reference (one per reversal of the reference
    acceleration sign would be the minimum a tracking load needs; counted as the sign changes of
    ``alpha_ref``), per second; ``frequency_hz``: dominant frequency of ``delta_theta`` after a
    0.2 s moving-average high-pass (Hann-windowed FFT); ``amplitude_rad``: the 99th percentile of
    |delta_theta| (the flank-to-flank excursion the oscillation reaches; j0 for a load resting on
    one flank).
    """
    t = np.asarray(traces["time"])
    sel = t >= settle - 1e-12
    d = np.asarray(traces["delta_theta"])[sel]
    dur = float(d.size * control_period)
    side = np.where(d > half_width, 1, np.where(d < -half_width, -1, 0))
    s = side[side != 0]
    rev = int(np.count_nonzero(np.diff(s) != 0)) if s.size > 1 else 0
    acc = np.asarray(traces["alpha_ref"])[sel] if "alpha_ref" in traces else np.zeros_like(d)
    sa = np.sign(acc[np.abs(acc) > 1e-9])
    ref_rev = int(np.count_nonzero(np.diff(sa) != 0)) if sa.size > 1 else 0
    n_av = max(3, int(round(0.2 / control_period)) | 1)
    freq = None
    if d.size > 4 * n_av:
        x = d - np.convolve(d, np.ones(n_av) / n_av, mode="same")
        x = x[n_av:-n_av]
        X = np.abs(np.fft.rfft(x * np.hanning(x.size)))
        f = np.fft.rfftfreq(x.size, control_period)
        freq = float(f[1 + int(np.argmax(X[1:]))]) if X.size > 1 else None
    wf = None
    if window is not None:
        dd = np.asarray(traces["delta_theta"])
        n2 = max(3, int(round(0.2 / control_period)) | 1)
        hp = dd - np.convolve(dd, np.ones(n2) / n2, mode="same")
        msk = np.asarray(window, dtype=bool).copy()
        msk[:n2] = False
        msk[-n2:] = False
        both = msk[1:] & msk[:-1]
        zc = int(np.count_nonzero((np.sign(hp[1:]) != np.sign(hp[:-1])) & both))
        span = float(np.count_nonzero(both) * control_period)
        wf = zc / (2.0 * span) if span > 0 and zc > 0 else None
    return {"window_frequency_hz": wf, "reversal_rate": max(rev - ref_rev, 0) / dur if dur > 0 else 0.0, "reversals": rev,
            "reference_reversals": ref_rev, "frequency_hz": freq,
            "amplitude_rad": float(np.percentile(np.abs(d), 99)) if d.size else None}


# ---------------------------------------------------------------------------------------------------
# the paper's eq (43)-(50): the error model and why (49) -> (50) cannot hold


def closed_loop_matrices(kp: float, kd: float, inertia: float, k: float, decay: float, gamma: float,
                         dtheta_dot: float, b: float, a: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of eq (47), typos corrected (docs/paper.md). Units: kp [N*m/rad], kd [N*m*s/rad],
    inertia [kg*m^2], k [1/s^2], decay = alpha2|theta0|/I [1/s], gamma [1/rad], dtheta_dot [rad/s],
    b, a [rad]. State eps = (e_dot, e, x3, w~), input mu~:

        d/dt e_dot = -Kd/I e_dot - Kp/I e + 1/I w~ + pi*b*a^2/(2I) mu~   (eq 45, first line)
        d/dt e     =  e_dot
        d/dt x3    =  k e - c x3                                        (eq 45, second line)
        d/dt w~    =  -gamma |dtheta_dot| w~                            (eq 33/40)

    Eq (47) as printed has -Kp/I where -Kd/I belongs (row 1, column 1) and (0, 1, 0, 0) as row 2.

    >>> A, B = closed_loop_matrices(10.0, 5.0, 10.0, 1.0, 2.0, 20.0, 0.5, 1.0, 1.0)
    >>> A[0].tolist(), A[1].tolist(), float(A[3, 3])
    ([-0.5, -1.0, 0.0, 0.1], [1.0, 0.0, 0.0, 0.0], -10.0)
    """
    A = np.array([
        [-kd / inertia, -kp / inertia, 0.0, 1.0 / inertia],
        [1.0, 0.0, 0.0, 0.0],
        [0.0, k, -decay, 0.0],
        [0.0, 0.0, 0.0, -gamma * abs(dtheta_dot)],
    ])
    B = np.array([[math.pi * b * a * a / (2.0 * inertia)], [0.0], [0.0], [0.0]])
    return A, B


def lyapunov(A: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, bool, float]:
    """P with A^T P + P A = -M, whether P > 0, and the decay rate lambda_min(M)/lambda_max(P) [1/s] of V = eps^T P eps."""
    P = solve_continuous_lyapunov(A.T, -M)
    P = 0.5 * (P + P.T)
    ev = np.linalg.eigvalsh(P)
    pos = bool(ev.min() > 0.0)
    rate = float(np.linalg.eigvalsh(0.5 * (M + M.T)).min() / ev.max()) if pos else float("nan")
    return P, pos, rate


def correction_loop_poly(kp: float, kd: float, inertia: float, rate: float, rho: float) -> np.ndarray:
    """Coefficients (s^3 .. s^0) of (I s^2 + Kd s + Kp)(s + r) + rho: the rigid loop with eq (46),
    continuous time (the sampled loop: :func:`analyze`). Routh: stable iff
    (Kd + I r)(Kp + Kd r) > I (Kp r + rho)."""
    return np.array([inertia, kd + inertia * rate, kp + kd * rate, kp * rate + rho])


def spr_obstruction(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> dict[str, Any]:
    """Why eq (49) -> (50) fails: P B = C^T with B = b1 e1 fixes P's first column to C^T / b1.

    For C = e2^T (the output e) that column is (0, 1/b1, 0, 0): P11 = 0, so no P > 0 satisfies it
    (e1^T P e1 = 0). Equivalently the transfer function mu~ -> e, C (sI - A)^-1 B, has relative
    degree 2 and is not strictly positive real. Returns ``P11_forced`` (the value P B = C^T forces),
    ``relative_degree`` (python-control's tf of (A, B, C)) and ``min_real_part`` of C (jwI - A)^-1 B
    over a log grid (negative: not positive real).
    """
    b1 = float(B[0, 0])
    col = np.asarray(C, dtype=float).reshape(-1) / b1
    tf = control.ss2tf(control.ss(A, B, C, 0.0))
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(tf.den[0][0], dtype=float), "f")
    w = np.geomspace(1e-3, 1e3, 2000)
    g = np.array([complex(tf(1j * wi)) for wi in w])
    return {"P11_forced": float(col[0]), "P_first_column_forced": col.tolist(), "relative_degree": int(den.size - num.size),
            "min_real_part": float(g.real.min())}


def eq47_analysis(sc: Scenario, dtheta_dot_range: Sequence[float] = (0.01, 1.0), n: int = 5,
                  M: np.ndarray | None = None) -> dict[str, Any]:
    """The paper's corrected eq (47) over |dtheta_dot| in ``dtheta_dot_range`` [rad/s]: eigenvalues,
    Lyapunov P (A^T P + P A = -M, M = identity by default), P > 0, decay rate; the obstruction to
    (49) -> (50) (:func:`spr_obstruction`). ``hurwitz`` is True when A is Hurwitz at every value
    checked - a property of the paper's block-triangular error model, not a stability verdict of
    the loop (that is :func:`analyze`).
    """
    lo, hi = float(min(dtheta_dot_range)), float(max(dtheta_dot_range))
    if not (lo > 0.0 and math.isfinite(hi)):
        raise ValueError(f"dtheta_dot_range: expected finite values > 0 [rad/s], got {list(dtheta_dot_range)!r}")
    c = sc.controller
    o = c.observer
    nom = sc.nominal
    g = sc.plant.gear_ratio
    kp, kd, inertia = c.kp_output(g), c.kd_output(g), nom.load_inertia
    a = contact_half_width(nom.friction.coulomb, o.sigma0) if nom.friction.coulomb > 0 else 1e-3
    b = b_breakaway_at_rest(a) if o.b is None else o.b
    decay = dead_zone_decay(nom.friction.viscous, o.theta0, inertia)
    M = np.eye(4) if M is None else np.asarray(M, dtype=float)
    values = np.geomspace(lo, hi, n) if n > 1 and hi > lo else np.array([lo])
    rows = []
    for v in values:
        A, B = closed_loop_matrices(kp, kd, inertia, o.k, decay, o.gamma, float(v), b, a)
        eig = np.linalg.eigvals(A)
        P, pos, rate = lyapunov(A, M)
        rows.append({"dtheta_dot": float(v), "eigenvalues": _pairs(eig), "hurwitz": bool(np.all(eig.real < 0.0)),
                     "lyapunov_P": P.tolist(), "P_positive": pos, "decay_rate": rate})
    A0, B0 = closed_loop_matrices(kp, kd, inertia, o.k, decay, o.gamma, lo, b, a)
    r = o.lambda_over_theta_s
    rho_max = ((kd + inertia * r) * (kp + kd * r)) / inertia - kp * r
    return {
        "eigenvalues": rows[0]["eigenvalues"], "lyapunov_P": rows[0]["lyapunov_P"],
        "hurwitz": all(row["hurwitz"] for row in rows), "P_positive": all(row["P_positive"] for row in rows),
        "decay_rate": min(row["decay_rate"] for row in rows),
        "M": M.tolist(), "A": A0.tolist(), "B": B0[:, 0].tolist(), "state": ["e_dot", "e", "x3", "w_tilde"],
        "gains": {"kp": kp, "kd": kd, "inertia": inertia, "k": o.k, "dead_zone_decay": decay, "gamma": o.gamma,
                  "a": a, "b": b},
        "dtheta_dot_range": [lo, hi], "per_dtheta_dot": rows,
        "rho_max_rigid_continuous": rho_max,
        "step_49_50": spr_obstruction(A0, B0, np.array([[0.0, 1.0, 0.0, 0.0]])),
        "note": "the paper's error model: block-triangular, Hurwitz for any Kp, Kd > 0; not the loop's stability",
    }


def jsonable(x: Any) -> Any:
    """``x`` with non-finite floats as None and numpy scalars as Python numbers (recursively)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _pairs(z: np.ndarray) -> list[list[float]]:
    zz = sorted(np.asarray(z, dtype=complex).tolist(), key=lambda c: (-c.real, -c.imag))
    return [[float(c.real), float(c.imag)] for c in zz]
