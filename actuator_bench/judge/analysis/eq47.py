"""The paper's eq (43)-(50): the error model of eq (47), its Lyapunov matrix, and why (49) -> (50) cannot hold. Units SI."""


from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import control
import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from ...config.scenario import Scenario
from ...control.kinds.eq42 import ObserverGains
from ...control.laws import b_breakaway_at_rest, contact_half_width, dead_zone_decay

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
    o = c.section(ObserverGains)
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


def _pairs(z: np.ndarray) -> list[list[float]]:
    zz = sorted(np.asarray(z, dtype=complex).tolist(), key=lambda c: (-c.real, -c.imag))
    return [[float(c.real), float(c.imag)] for c in zz]
