"""BacklashServo: a backlash-aware dual-encoder servo that is acceptable on the whole task suite.

Research prototype for issue 21 item 5 (the winner of ``NOTES.md``), a plug-in controller:
``controller.kind: research/compensator/backlash_servo.py:BacklashServo``. Model values come only
from ``ctx.nominal`` (and the drive's nameplate and control period), measurements only from the
:class:`~actuator_bench.sensors.Measurement`; it never reads the plant. Units SI, torques and
angles on the reducer output shaft; e = theta_load - theta_ref.

The law, every period (T the control period; v2, the version NOTES.md measures):

1. **What the load needs** (the load has no friction of its own, only the mesh torque acts on it):

       C* = clip(J2*alpha_ref - Kp*e - Kd*(w_hat - omega_ref), +-c_limit*limit)

   J2 the nominal load inertia; Kp = J2*w_l^2, Kd = 2*zeta_l*J2*w_l, w_l = sqrt(K/J2)/4 (``pid``'s
   rule: a quarter of the nominal anti-resonance). w_hat is the load velocity of an observer
   J2*dw/dt = g*C* corrected by the load encoder (double pole at 8*w_l), g in [0, 1] the measured
   contact on the flank C* calls for (both encoders: p = theta_motor/N - theta_load; g ramps from
   p*sign(C*) = j0/2 to j0): the load is accelerated by C* only where the reducer touches it and
   coasts in the play, which is what it does.

2. **Where the reducer must be to transmit it** (the smooth inverse of the dead zone C = K*dz(p; j0),
   after Tao & Kokotovic):

       p* = C_s/K + j0*tanh(C_s/w),   C_s = C* + lead*d(J2*alpha_ref)/dt

   ``lead`` anticipates the flank change of a fast reference. The width w blends from ``width_rest``
   (reference at rest) to ``width_move`` (tracking) with the anchor weight b below, and is widened to
   k1*j0*sigma_C/(chatter_budget*limit) when the measured noise sigma_C of C* (the mean |second
   difference| of C*, averaged over ``noise_tau``) would otherwise put more than that torque noise
   through the steep middle of the tanh.

3. **A collocated servo on the motor encoder** (theta_r = theta_motor/N, omega_r likewise) to

       theta_r* = theta_ref + p* + b*(theta_hat - theta_ref),   omega_r* = omega_ref + b*(w_hat - omega_ref)
       b = 1 - min(1, |omega_ref|/gate_speed)

   tracking (b = 0): anchored to the reference, so the stiff mesh holds the load where the reference
   is; at rest or creeping (b -> 1): anchored to the load estimate, so the reducer moves with the
   floating load and meets it softly instead of being a wall it bounces off.

       u = clip(g_ff*C* + J1*alpha_ref + F(omega_r*) + k2*(omega_r* + sat(k1/k2*er, v_imp) - omega_r) + Ki*I, +-limit)
       er = theta_r* - theta_r,   k1 = J1*w_m^2, k2 = 2*zeta_m*J1*w_m

   J1 the nominal reducer-side inertia; F = eq (2) with the nominal alphas and beta, its sign
   smoothed over ``ff_smooth``; g_ff the contact measure of step 1 over the last ``ff_gate``*j0 (C*
   is pushed only through a touching flank, not into the reducer flying across the play); the
   position error commands at most v_imp = impact_torque/sqrt(K*J1*J2/(J1+J2)) of approach speed
   (an impact at that speed transmits ``impact_torque``, by default the drive limit).

4. **An integral that cannot hunt**: dI/dt = g_v*er - (1 - g_v)*I/leak_tau with the speed gate
   g_v = clip((|omega_ref| - v/2)/(v/2), 0, 1), v = ``gate_speed`` (default the nominal Stribeck
   velocity 1/beta): it integrates only while the reference moves faster than the Stribeck velocity
   (friction a smooth, monotone function of speed) and fades out at rest, where this load needs no
   torque at all; conditional anti-windup at the drive limit. Ki = ki_ratio*k1*w_l.

Optional (off): ``learn_play`` widens the flank estimates to any gap the two encoders show (a
negative result, NOTES.md). v1 (the version of the first held-out run) is v2 with
``observer_hz=10, chatter_budget=0, contact_ff=false, impact_torque=1e9, c_limit=1e9``.

Why it does not hunt (mechanism and measurements in NOTES.md): no integral acts at rest or at
stick-slip speeds; the only fast loop (k1, k2) is collocated on the motor encoder, so the play is
not inside it; the load loop reaches the reducer through the dead-zone inverse, which places the
reducer in the middle of the play when nothing is demanded (C* = 0 -> p* = 0) instead of holding
it against a flank; at rest the reducer follows the floating load. This is an argument, not a
proof: ``analyze`` cannot model a plug-in. Where it fails: NOTES.md (held-out variations).
"""

from __future__ import annotations

import math
from typing import Any

#: every ``controller.params`` key, its default (None: derived from the nominal model), unit, meaning
PARAMS: dict[str, tuple[Any, str, str]] = {
    "load_hz": (None, "Hz", "load-loop natural frequency; None: sqrt(K/J2)/(4*2*pi)"),
    "load_zeta": (1.0, "-", "load-loop damping ratio"),
    "motor_hz": (20.0, "Hz", "motor-side servo natural frequency on J1 (the reducer-side inertia)"),
    "motor_zeta": (0.7, "-", "motor-side servo damping ratio on J1"),
    "ki_ratio": (0.3, "-", "motor-loop integral gain Ki = ki_ratio*k1*w_l (0: none)"),
    "gate_speed": (None, "rad/s", "integral gate and anchor speed; None: the nominal Stribeck velocity 1/beta"),
    "leak_tau": (0.2, "s", "leak time constant of the integral while gated off"),
    "width_rest": (2.0, "N*m", "tanh width of the flank switch with the reference at rest"),
    "width_move": (0.5, "N*m", "tanh width of the flank switch while tracking"),
    "lead": (0.01, "s", "the flank switch reads C* + lead*d(J2*alpha_ref)/dt"),
    "observer_hz": (None, "Hz", "bandwidth (double pole) of the load-velocity observer; None: 8 x the load loop's"),
    "chatter_budget": (0.015, "-", "the flank switch is widened until its noise (k1*j0/w x the measured noise of C*) "
                                   "stays below this fraction of the drive limit (0: off)"),
    "noise_tau": (0.5, "s", "averaging time of the noise estimate of C*"),
    "contact_ff": (True, "-", "feed C* forward only as far as the reducer touches the flank (measured gap)"),
    "learn_play": (False, "-", "widen the flank estimates to any gap the two encoders show (never narrower than nominal)"),
    "play_tau": (0.5, "s", "time constant of the flank estimates"),
    "play_torque": (10.0, "N*m", "flanks are learnt only while |C*| is below this (the mesh deflection C*/K is small)"),
    "play_speed": (0.02, "rad/s", "... and the reducer moves relative to the load slower than this"),
    "c_limit": (1.0, "-", "|C*| is clipped to c_limit x the drive limit (what the drive can transmit)"),
    "ff_gate": (0.25, "-", "the C* feed-forward ramps in over the last ff_gate*j0 before the flank"),
    "impact_torque": (None, "N*m", "the motor loop approaches at most at the speed whose impact transmits this; "
                                   "None: the drive limit (v = limit/sqrt(K*J1*J2/(J1+J2)))"),
    "ff_smooth": (0.01, "rad/s", "tanh width of the friction feed-forward's sign"),
}


def _params(given: dict[str, Any]) -> dict[str, Any]:
    out = {k: v[0] for k, v in PARAMS.items()}
    for k, v in given.items():
        if k not in PARAMS:
            raise ValueError(f"controller.params.{k}: unknown; allowed: {', '.join(PARAMS)}")
        if k in ("contact_ff", "learn_play"):
            if not isinstance(v, bool):
                raise ValueError(f"controller.params.{k}: {v!r} is not true or false")
        elif v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0):
            raise ValueError(f"controller.params.{k}: {v!r} is not a finite number >= 0 [{PARAMS[k][1]}]")
        out[k] = v
    return out


class BacklashServo:
    """The controller (module docstring). ``ctx``: the bench's ControllerContext."""

    def __init__(self, ctx: Any) -> None:
        p = _params(ctx.params)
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
        self.kp = self.j2 * wl ** 2
        self.kd = 2 * p["load_zeta"] * self.j2 * wl
        wm = 2 * math.pi * p["motor_hz"]
        self.k1 = self.j1 * wm ** 2
        self.k2 = 2 * p["motor_zeta"] * self.j1 * wm
        self.ki = p["ki_ratio"] * self.k1 * wl
        self.v_gate = p["gate_speed"] if p["gate_speed"] else 1.0 / f.stribeck
        wo = 2 * math.pi * p["observer_hz"] if p["observer_hz"] else 8.0 * wl
        j_eff = self.j1 * self.j2 / (self.j1 + self.j2)
        c_imp = p["impact_torque"] if p["impact_torque"] else self.limit
        self.v_imp = c_imp / math.sqrt(self.K * j_eff)
        self.noise_a = self.dt / p["noise_tau"]
        self.c_hist: list[float] = []
        self.c_noise = 0.0   # EMA of |second difference of C*|
        self.edge_hi, self.edge_lo = self.j0, -self.j0   # the flanks of the play in p = theta_r - theta_load [rad]
        self.l1, self.l2 = 2 * wo, wo * wo
        # state
        self.th_hat: float | None = None
        self.w_hat = 0.0
        self.cref_prev: float | None = None
        self.integral = 0.0
        self.c_star = 0.0
        self.p_star = 0.0
        self.anchor = 0.0
        self.u = 0.0

    def _friction(self, w: float) -> float:
        a0, a1, a2, beta = self.fr
        return (a0 + a1 * math.exp(-beta * abs(w))) * math.tanh(w / self.p["ff_smooth"]) + a2 * w

    def update(self, m: Any) -> float:
        p = self.p
        if self.th_hat is None:
            self.th_hat = m.theta_load
        th_r = m.theta_motor / self.gear
        w_r = m.omega_motor / self.gear
        e = m.theta_load - m.theta_ref
        # 1. the torque the load needs
        c = self.j2 * m.alpha_ref - self.kp * e - self.kd * (self.w_hat - m.omega_ref)
        cl = p["c_limit"] * self.limit
        c = max(-cl, min(cl, c))
        # regime weight: 1 with the reference at rest, 0 above the gate speed
        b = 1.0 - min(1.0, abs(m.omega_ref) / self.v_gate)
        width = b * p["width_rest"] + (1.0 - b) * p["width_move"]
        # noise of C* (white part: its second difference) -> the narrowest safe flank switch
        self.c_hist = (self.c_hist + [c])[-3:]
        if len(self.c_hist) == 3:
            d2 = self.c_hist[2] - 2.0 * self.c_hist[1] + self.c_hist[0]
            self.c_noise += self.noise_a * (abs(d2) - self.c_noise)
        if p["chatter_budget"] > 0:
            sigma_c = self.c_noise * math.sqrt(math.pi / 2.0) / math.sqrt(6.0)
            width = max(width, self.k1 * self.j0 * sigma_c / (p["chatter_budget"] * self.limit))
        # 2. the reducer's place in the play that transmits it
        cref = self.j2 * m.alpha_ref
        dcref = 0.0 if self.cref_prev is None else (cref - self.cref_prev) / self.dt
        self.cref_prev = cref
        cs = c + p["lead"] * dcref
        centre, half = 0.5 * (self.edge_hi + self.edge_lo), 0.5 * (self.edge_hi - self.edge_lo)
        ps = centre + cs / self.K + half * math.tanh(cs / width)
        # 3. the collocated servo
        th_rs = m.theta_ref + ps + b * (self.th_hat - m.theta_ref)
        w_rs = m.omega_ref + b * (self.w_hat - m.omega_ref)
        er = th_rs - th_r
        # the contact with the flank C* calls for, from both encoders (0 in the play, 1 on the flank)
        p_meas = th_r - m.theta_load
        d = (p_meas - centre) * (1.0 if c > 0 else -1.0)
        gate = min(1.0, max(0.0, (d - 0.5 * half) / (0.5 * half)))
        fg = p["ff_gate"]
        gate_ff = min(1.0, max(0.0, (d - (1.0 - fg) * half) / (fg * half))) if fg > 0 else 1.0
        c_ff = gate_ff * c if p["contact_ff"] else c
        if p["learn_play"] and abs(c) < p["play_torque"] and abs(w_r - self.w_hat) < p["play_speed"]:
            # the play is at least as wide as any gap the encoders show (the mesh deflection removed):
            # an edge estimate only grows, towards a measured gap beyond it, at the rate 1/play_tau
            a = self.dt / p["play_tau"]
            edge = p_meas - c / self.K
            if edge > self.edge_hi:
                self.edge_hi = min(3 * self.j0, self.edge_hi + a * (edge - self.edge_hi))
            elif edge < self.edge_lo:
                self.edge_lo = max(-3 * self.j0, self.edge_lo + a * (edge - self.edge_lo))
        # position -> velocity with the approach speed limited to the soft-impact speed
        v_pos = max(-self.v_imp, min(self.v_imp, self.k1 / self.k2 * er))
        u_free = (c_ff + self.j1 * m.alpha_ref + self._friction(w_rs) + self.k2 * (w_rs + v_pos - w_r))
        # 4. the speed-gated leaky integral, conditional anti-windup at the drive limit
        if self.ki:
            v = self.v_gate
            g = min(1.0, max(0.0, (abs(m.omega_ref) - 0.5 * v) / (0.5 * v)))
            integral = self.integral * (1.0 - (1.0 - g) * self.dt / p["leak_tau"]) + g * er * self.dt
            u_try = u_free + self.ki * integral
            if not (abs(u_try) > self.limit and u_try * er > 0):
                self.integral = integral
        u = max(-self.limit, min(self.limit, u_free + self.ki * self.integral))
        # the load observer, driven by C* only where the reducer is on the flank C* calls for
        r = m.theta_load - self.th_hat
        self.th_hat += self.dt * (self.w_hat + self.l1 * r)
        self.w_hat += self.dt * (gate * c / self.j2 + self.l2 * r)
        self.c_star, self.p_star, self.anchor, self.u = c, ps, b, u
        return u

    def signals(self) -> dict[str, float]:
        return {"edge_hi": self.edge_hi, "edge_lo": self.edge_lo, "c_noise": self.c_noise, "c_star": self.c_star,
                "p_star": self.p_star, "anchor": self.anchor, "integral": self.integral,
                "load_velocity_hat": self.w_hat}
