"""Research prototype: a backlash-aware dual-encoder servo ("contact servo").

Load law (what the load needs; the load has no friction of its own):
    C* = J2*alpha_ref - Kp*e - Kd*e_dot,   e = theta_load - theta_ref
Reducer reference from the smooth dead-zone inverse of C* (nominal K, j0):
    p*  = C*/K + j0*tanh(C*/width),        theta_r* = theta_ref + p*
Motor-side (collocated) servo with friction feed-forward on the reducer reference velocity:
    u = C* + J1*alpha_ref + F(omega_r*) + k1*(theta_r* - theta_r) + k2*(omega_r* - omega_r)
theta_r = theta_motor/gear (motor encoder), J1 the nominal reducer-side inertia, J2 the nominal load.

Plug-in ``research/compensator/contact_servo.py:ContactServo``; options are ``controller.params`` keys.
Units SI, output shaft. Model values only from ``ctx.nominal``; measurements only from the Measurement.
"""

from __future__ import annotations

import math
from typing import Any

DEFAULTS: dict[str, Any] = {
    # comments: unit, meaning (every key a controller.params key of this research prototype)
    "load_hz": None,        # [Hz] load-loop natural frequency; None: sqrt(K/J2)/(4*2*pi)
    "load_zeta": 1.0,       # load-loop damping ratio
    "motor_hz": 20.0,       # [Hz] motor-side servo natural frequency on J1
    "motor_zeta": 0.7,      # its damping ratio (on J1)
    "width": 2.0,           # [N*m] tanh width of the dead-zone inverse's flank switch (at rest, with width_move)
    "ff": True,             # friction feed-forward on omega_r*
    "ff_smooth": 0.01,      # [rad/s] tanh width of the feed-forward's sign
    "pdot": True,           # p*'s rate in omega_r*: True differenced p*; "ref" dp*/dC * d(J2*alpha_ref)/dt; False none
    "vel_mix_hz": 0.0,      # [Hz] >0: load velocity = omega_r + LPF(omega_load - omega_r)
    "ki_scale": 0.0,        # motor-loop integral: Ki = ki_scale*k1*w_l (0 = none)
    "i_min_speed": 0.0,     # [rad/s] it integrates while |omega_ref| >= this, leaks (li_leak_tau) below half of it
    "i_mode": "leak",       # leak: one state | direction: one state per direction of omega_ref
    "c_limit": None,        # [N*m] clip |C*| (None: no clip)
    "switch_hz": 0.0,       # [Hz] >0: the dead-zone inverse reads C* through a first-order low-pass
    "vl_filter_hz": 0.0,    # [Hz] >0: first-order low-pass of the load velocity in C*
    "obs_hz": 0.0,          # [Hz] >0: load velocity from an observer J2*theta_dd = input, corrected by the load encoder
    "obs_input": "demand",  # observer input: demand (C*) | mesh (K*dz(theta_r - theta_load; j0)) | gated (C* x contact)
    "lead": 0.0,            # [s] the dead-zone inverse reads C* + lead*d(J2*alpha_ref)/dt
    "ff_source": "reducer_ref",   # feed-forward velocity: reducer_ref (omega_r*) | load (the load velocity estimate)
    "anchor": 0.0,          # 0: theta_r* = theta_ref + p*; 1: theta_load + p*; between: a blend; auto | demand | both
    "anchor_speed": 0.1,    # [rad/s] "auto": anchor weight 1 - min(1, |omega_ref|/anchor_speed)
    "anchor_torque": 2.0,   # [N*m] "demand": anchor weight 1 - min(1, |J2*alpha_ref|/anchor_torque)
    "width_move": None,     # [N*m] width while tracking (blended with width by the anchor weight; None = width)
    "shape": "tanh",        # flank switch: tanh(C/width) | sat (clip(C/width, -1, 1)) | smooth (smoothstep)
    "triple": False,        # load loop as a triple pole (Kp = 3 J2 w^2, Kd = 3 J2 w) instead of (J2 w^2, 2 zeta J2 w)
    "li_scale": 0.0,        # load-error integral in C*: Ki = li_scale*J2*w_l^3 (0 = none)
    "li_speed": 0.1,        # [rad/s] it integrates while |omega_ref| > li_speed, leaks below li_speed/2
    "li_leak_tau": 0.2,     # [s] leak time constant of both integrals while gated off
    "adapt_tau": 0.0,       # [s] >0: adapt Coulomb and viscous corrections on the motor-loop error
    "adapt_speed": 0.1,     # [rad/s] adapt only while |omega_ff| above this (gate ramps from half of it)
}


def _tustin(w: float, a0: float, a1: float, a2: float, beta: float, smooth: float) -> float:
    s = math.tanh(w / smooth) if smooth > 0 else (1.0 if w > 0 else -1.0 if w < 0 else 0.0)
    return (a0 + a1 * math.exp(-beta * abs(w))) * s + a2 * w


class ContactServo:
    def __init__(self, ctx: Any) -> None:
        p = dict(DEFAULTS)
        given = ctx.params
        unknown = set(given) - set(p)
        if unknown:
            raise ValueError(f"unknown params {sorted(unknown)}; allowed {sorted(p)}")
        p.update(given)
        self.p = p
        nom = ctx.nominal
        self.gear = ctx.gear_ratio
        self.dt = ctx.control_period
        self.limit = ctx.torque_limit
        self.j1 = nom.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count)
        self.j2 = nom.load_inertia
        self.K = nom.backlash.stiffness
        self.j0 = nom.backlash.half_width
        f = nom.friction
        self.fr = (f.coulomb, f.stiction, f.viscous, f.stribeck)
        wl = 2 * math.pi * p["load_hz"] if p["load_hz"] else math.sqrt(self.K / self.j2) / 4.0
        if p["triple"]:
            self.kp, self.kd = 3 * self.j2 * wl ** 2, 3 * self.j2 * wl
        else:
            self.kp = self.j2 * wl ** 2
            self.kd = 2 * p["load_zeta"] * self.j2 * wl
        wm = 2 * math.pi * p["motor_hz"]
        self.k1 = self.j1 * wm ** 2
        self.k2 = 2 * p["motor_zeta"] * self.j1 * wm
        self.ki = p["ki_scale"] * self.k1 * wl
        self.alpha_mix = 1 - math.exp(-2 * math.pi * p["vel_mix_hz"] * self.dt) if p["vel_mix_hz"] > 0 else 0.0
        self.rel_f = 0.0
        self.alpha_sw = 1 - math.exp(-2 * math.pi * p["switch_hz"] * self.dt) if p["switch_hz"] > 0 else 1.0
        self.c_f: float | None = None
        self.alpha_vl = 1 - math.exp(-2 * math.pi * p["vl_filter_hz"] * self.dt) if p["vl_filter_hz"] > 0 else 1.0
        self.vl_f: float | None = None
        wo = 2 * math.pi * p["obs_hz"]
        self.l1, self.l2 = 2 * wo, wo * wo
        self.th_hat: float | None = None
        self.w_hat = 0.0
        self.cref_prev: float | None = None
        self.li = 0.0   # load-error integral [rad*s]
        self.ki_l = p["li_scale"] * self.j2 * wl ** 3
        self.d0 = 0.0   # Coulomb correction [N*m]
        self.d2 = 0.0   # viscous correction [N*m*s/rad]
        self.p_prev: float | None = None
        self.integral = 0.0
        self.i_dir = [0.0, 0.0]
        self.u = 0.0
        self.c_star = 0.0
        self.p_star = 0.0

    def update(self, m: Any) -> float:
        p = self.p
        th_r = m.theta_motor / self.gear
        w_r = m.omega_motor / self.gear
        e = m.theta_load - m.theta_ref
        if self.alpha_mix > 0:
            self.rel_f += self.alpha_mix * ((m.omega_load - w_r) - self.rel_f)
            w_l = w_r + self.rel_f
        else:
            w_l = m.omega_load
        if self.alpha_vl < 1.0:
            self.vl_f = w_l if self.vl_f is None else self.vl_f + self.alpha_vl * (w_l - self.vl_f)
            w_l = self.vl_f
        if self.l1 > 0:
            if self.th_hat is None:
                self.th_hat = m.theta_load
            w_l = self.w_hat
        if self.ki_l:
            vs = p["li_speed"]
            g = min(1.0, max(0.0, (abs(m.omega_ref) - 0.5 * vs) / (0.5 * vs)))
            self.li = self.li * (1.0 - (1.0 - g) * self.dt / p["li_leak_tau"]) + g * e * self.dt
        c = self.j2 * m.alpha_ref - self.kp * e - self.kd * (w_l - m.omega_ref) - self.ki_l * self.li
        if p["c_limit"] is not None:
            c = max(-p["c_limit"], min(p["c_limit"], c))
        b = p["anchor"]
        if b == "auto":
            b = 1.0 - min(1.0, abs(m.omega_ref) / p["anchor_speed"])
        elif b == "demand":
            b = 1.0 - min(1.0, abs(self.j2 * m.alpha_ref) / p["anchor_torque"])
        elif b == "both":
            b = max(1.0 - min(1.0, abs(m.omega_ref) / p["anchor_speed"]),
                    1.0 - min(1.0, abs(self.j2 * m.alpha_ref) / p["anchor_torque"]))
        if p["width_move"] is None or not isinstance(b, float):
            wdt = p["width"]
        else:
            wdt = b * p["width"] + (1 - b) * p["width_move"]
        cref = self.j2 * m.alpha_ref
        dcref = 0.0 if self.cref_prev is None else (cref - self.cref_prev) / self.dt
        self.cref_prev = cref
        self.c_f = c if self.c_f is None else self.c_f + self.alpha_sw * (c - self.c_f)
        cf = self.c_f + p["lead"] * dcref
        x = cf / wdt
        if p["shape"] == "sat":
            th, dth_dx = (max(-1.0, min(1.0, x)), 1.0 if abs(x) < 1 else 0.0)
        elif p["shape"] == "smooth":
            y = max(-1.0, min(1.0, x))
            th, dth_dx = (1.5 * y - 0.5 * y ** 3, 1.5 * (1 - y * y))
        else:
            th = math.tanh(x)
            dth_dx = 1 - th * th
        ps = cf / self.K + self.j0 * th
        if p["pdot"] == "ref":
            pdot = (1.0 / self.K + self.j0 * dth_dx / wdt) * dcref
        else:
            pdot = 0.0 if self.p_prev is None or not p["pdot"] else (ps - self.p_prev) / self.dt
        self.p_prev = ps
        th_l_src = self.th_hat if (self.l1 > 0 and self.th_hat is not None) else m.theta_load
        th_rs = m.theta_ref + ps + b * (th_l_src - m.theta_ref)
        w_rs = m.omega_ref + pdot + b * (w_l - m.omega_ref)
        w_ff = w_rs if p["ff_source"] == "reducer_ref" else w_l
        ff = _tustin(w_ff, *self.fr, p["ff_smooth"]) if p["ff"] else 0.0
        er = th_rs - th_r
        if p["adapt_tau"] > 0:
            sm = p["ff_smooth"] if p["ff_smooth"] > 0 else 0.01
            phi0, phi2 = math.tanh(w_ff / sm), w_ff
            vs = p["adapt_speed"]
            g = min(1.0, max(0.0, (abs(w_ff) - 0.5 * vs) / (0.5 * vs)))
            if g > 0:
                rate = self.k1 / p["adapt_tau"] * g * er / (phi0 * phi0 + phi2 * phi2 + 1e-9)
                a0, a2 = self.fr[0], self.fr[2]
                self.d0 = min(2 * a0, max(-a0, self.d0 + self.dt * rate * phi0))
                self.d2 = min(4 * a2 + 60.0, max(-a2, self.d2 + self.dt * rate * phi2))
            ff += self.d0 * phi0 + self.d2 * phi2
        i_applied = 0.0
        if self.ki:   # motor-loop integral: integrates while |omega_ref| >= i_min_speed, leaks below half of it
            vs = p["i_min_speed"]
            g = 1.0 if vs <= 0 else min(1.0, max(0.0, (abs(m.omega_ref) - 0.5 * vs) / (0.5 * vs)))
            if p["i_mode"] == "direction":   # one state per direction of the reference, applied with the gate
                k = 0 if m.omega_ref >= 0 else 1
                self.i_dir[k] += g * er * self.dt
                i_applied = g * self.i_dir[k]
                self.integral = i_applied
            else:
                self.integral = self.integral * (1.0 - (1.0 - g) * self.dt / p["li_leak_tau"]) + g * er * self.dt
                i_applied = self.integral
        u = c + self.j1 * m.alpha_ref + ff + self.k1 * er + self.k2 * (w_rs - w_r) + self.ki * i_applied
        self.c_star, self.p_star = c, ps
        if self.l1 > 0:   # observer step with the demanded mesh torque as the load's input
            r = m.theta_load - self.th_hat
            self.th_hat += self.dt * (self.w_hat + self.l1 * r)
            if p["obs_input"] == "mesh":
                d = th_r - m.theta_load
                ex = abs(d) - self.j0
                cin = self.K * ex * (1.0 if d > 0 else -1.0) if ex > 0 else 0.0
            elif p["obs_input"] == "gated":   # C* only while the reducer is at the flank C* calls for
                d = (th_r - m.theta_load) * (1.0 if c > 0 else -1.0)
                g = min(1.0, max(0.0, (d - 0.5 * self.j0) / (0.5 * self.j0)))
                cin = c * g
            else:
                cin = c
            self.w_hat += self.dt * (cin / self.j2 + self.l2 * r)
        self.terms = (self.k1 * er, self.k2 * (w_rs - w_r), ff, pdot)
        self.u = max(-self.limit, min(self.limit, u))
        return self.u

    def signals(self) -> dict[str, float]:
        t = getattr(self, "terms", (0.0, 0.0, 0.0, 0.0))
        return {"d_coulomb": self.d0, "d_viscous": self.d2, "c_star": self.c_star, "p_star": self.p_star,
                "integral": self.integral, "load_integral": self.li, "u_k1": t[0], "u_k2": t[1],
                "u_ff": t[2], "pdot": t[3]}
