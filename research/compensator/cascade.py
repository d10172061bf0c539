"""Research prototype (iteration tool, not the winner): a PD/PID on the nominal rigid model whose
damping may sit on the motor encoder, with switchable integral variants and friction feed-forward.

Plug-in: ``research/compensator/cascade.py:Cascade``; every option is a ``controller.params`` key
(defaults below). Model values only from ``ctx.nominal``; measurements only from the Measurement.
Units SI, output shaft.
"""

from __future__ import annotations

import math
from typing import Any


def tustin(w: float, a0: float, a1: float, a2: float, beta: float, smooth: float) -> float:
    """Eq (2) of the reference velocity, sign smoothed over ``smooth`` [rad/s] (tanh; 0 = sign)."""
    s = math.tanh(w / smooth) if smooth > 0 else (1.0 if w > 0 else -1.0 if w < 0 else 0.0)
    a = abs(w)
    return (a0 + a1 * math.exp(-beta * a)) * s + a2 * w


DEFAULTS: dict[str, Any] = {
    "bandwidth_hz": None,      # closed-loop triple pole [Hz]; None: sqrt(K/J_load)/4 (as pid)
    "d_motor": 1.0,            # share of Kd on the motor-side velocity (omega_motor/gear) [-]
    "ki_scale": 0.0,           # Ki = ki_scale * J * w^3 (0 = no integral)
    "ff": True,                # friction feed-forward eq (2) on omega_ref (nominal alphas)
    "ff_smooth": 0.0,          # [rad/s] tanh width of the feed-forward's sign
    "acc_ff": True,            # J_total * alpha_ref
    "p_deadband": 0.0,         # [rad] deadband on the load error of the P term
    "i_deadband": 0.0,         # [rad] no integration while |e| < this
    "i_leak": 0.0,             # [1/s] integrator leakage
    "i_freeze_rest": False,    # freeze the integrator while the reducer (motor encoder) is at rest
    "rest_speed": 0.005,       # [rad/s] "at rest" threshold of the reducer velocity
    "b_gap": 0.0,              # gap damping on (omega_r - omega_load) as a fraction of 2*J1/T [-]
}


class Cascade:
    def __init__(self, ctx: Any) -> None:
        p = dict(DEFAULTS)
        given = ctx.params
        unknown = set(given) - set(p)
        if unknown:
            raise ValueError(f"unknown params {sorted(unknown)}; allowed {sorted(p)}")
        p.update(given)
        nom = ctx.nominal
        self.gear = ctx.gear_ratio
        self.dt = ctx.control_period
        self.limit = ctx.torque_limit
        J = ctx.total_inertia
        K, j2 = nom.backlash.stiffness, nom.load_inertia
        wc = 2 * math.pi * p["bandwidth_hz"] if p["bandwidth_hz"] else math.sqrt(K / j2) / 4.0
        self.kp = 3 * J * wc ** 2
        self.kd = 3 * J * wc
        self.ki = p["ki_scale"] * J * wc ** 3
        self.J = J if p["acc_ff"] else 0.0
        j1 = nom.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count)
        self.bg = p["b_gap"] * 2.0 * j1 / ctx.control_period
        f = nom.friction
        self.fr = (f.coulomb, f.stiction, f.viscous, f.stribeck)
        self.p = p
        self.integral = 0.0
        self.u = 0.0
        self.f_ff = 0.0

    def update(self, m: Any) -> float:
        p = self.p
        e = m.theta_load - m.theta_ref
        w_r = m.omega_motor / self.gear
        ev = p["d_motor"] * (w_r - m.omega_ref) + (1 - p["d_motor"]) * (m.omega_load - m.omega_ref)
        db = p["p_deadband"]
        ep = e - db * max(-1.0, min(1.0, e / db)) if db > 0 else e
        self.f_ff = tustin(m.omega_ref, *self.fr, p["ff_smooth"]) if p["ff"] else 0.0
        u_free = -self.kp * ep - self.kd * ev + self.J * m.alpha_ref + self.f_ff - self.bg * (w_r - m.omega_load)
        if self.ki:
            step = e * self.dt
            if abs(e) < p["i_deadband"]:
                step = 0.0
            if p["i_freeze_rest"] and abs(w_r) < p["rest_speed"]:
                step = 0.0
            integral = self.integral * (1 - p["i_leak"] * self.dt) + step
            u = u_free - self.ki * integral
            if not (abs(u) > self.limit and u * e < 0):
                self.integral = integral
        self.u = max(-self.limit, min(self.limit, u_free - self.ki * self.integral))
        return self.u

    def signals(self) -> dict[str, float]:
        return {"integral": self.integral, "friction_ff": self.f_ff}
