"""Describing functions (dead zone, saturation, biased dead zone, Coulomb friction) and the harmonic balance that
predicts limit cycles of the loop around the backlash (units SI; :mod:`actuator_bench.judge.analysis`)."""


from __future__ import annotations

import math
from typing import Any

import numpy as np

from .model import LinearController, TwoMass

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


