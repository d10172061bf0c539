"""A known rigid axis in the EMPS closed loop, simulated exactly: the truth that estimators are tested against.

The axis (prismatic or rotary; SI units of the recording, see
:data:`~actuator_bench.studies.recording.UNITS`) obeys
``M*q'' = f - Fv*q' - Fc*sign(q') - offset`` with ``f = gain*(command + pulse) + disturbance`` held
constant over each control period (zero-order hold), and sticks at ``q' = 0`` while
``|f - offset| <= Fc`` (Karnopp's model of ``sign(0)``). Between control instants the motion is
integrated in closed form (a first-order linear ODE in ``q'`` on each side of zero, with the exact
time at which ``q'`` reaches zero), so the simulation has no integration error.

The controller is the bench's ``emps`` kind (:class:`~actuator_bench.control.kinds.emps.EMPS`, the one
implementation of the EMPS benchmark's law, data/emps/README.md):
``nu(k) = kv*(kp*(qg(k) - qm(k)) - (qf(k) - qf(k-1))/T)``, ``qf(k) = (qm(k) + qm(k-1))/2``, ``nu``
saturated at +-``limit``, on the quantised encoder reading ``qm``; it acts ``delay`` control
periods after its sample (0: during the next period, as a zero-order hold; 1: one sample later, the
README's description). This module is the estimators' test truth, not the bench's plant (the
bench simulates its axes in MuJoCo).

Example
-------
>>> import numpy as np
>>> ref = np.full(200, 1e-3)
>>> sim = simulate_axis(ref, 1e-3, inertia=95.0, viscous=200.0, coulomb=20.0, offset=-3.0,
...                     kp=160.18, kv=243.45, gain=35.15)
>>> abs(float(sim["position_true"][-1]) - 1e-3) < 1e-4
True
"""

from __future__ import annotations

import math

import numpy as np

from ..control.kinds.emps import EMPS, EMPSGains, emps_command
from ..control.sensors import Measurement

__all__ = ["emps_command", "advance", "simulate_axis", "ar1_disturbance"]


def advance(position: float, velocity: float, force: float, duration: float, inertia: float, viscous: float,
            coulomb: float, offset: float) -> tuple[float, float]:
    """Position and velocity after ``duration`` [s] under a constant ``force``, integrated exactly.

    ``inertia*q'' = force - viscous*q' - coulomb*sign(q') - offset``; at ``q' = 0`` the axis sticks
    while ``|force - offset| <= coulomb``. Requires ``inertia > 0`` and ``viscous > 0``.

    >>> q, v = advance(0.0, 0.0, 10.0, 1.0, 1.0, 1.0, 20.0, 0.0)   # below breakaway: stays
    >>> (q, v)
    (0.0, 0.0)
    """
    tau = inertia / viscous
    q, v, rem = position, velocity, duration
    while rem > 0.0:
        if v == 0.0:
            net = force - offset
            if abs(net) <= coulomb:
                return q, 0.0
            s = 1.0 if net > 0.0 else -1.0
        else:
            s = 1.0 if v > 0.0 else -1.0
        v_inf = (force - offset - coulomb * s) / viscous
        if v != 0.0 and v_inf * s < 0.0:   # decelerating toward zero: when does q' reach it?
            t_zero = tau * math.log((v - v_inf) / (-v_inf))
            if t_zero < rem:
                q += v_inf * t_zero + (v - v_inf) * tau * (1.0 - math.exp(-t_zero / tau))
                v, rem = 0.0, rem - t_zero
                continue
        e = math.exp(-rem / tau)
        q += v_inf * rem + (v - v_inf) * tau * (1.0 - e)
        v = v_inf + (v - v_inf) * e
        if v * s < 0.0:   # rounding at the zero crossing
            v = 0.0
        rem = 0.0
    return q, v


def simulate_axis(reference: np.ndarray, period: float, *, inertia: float, viscous: float, coulomb: float,
                  offset: float, kp: float, kv: float, gain: float, limit: float = 10.0, delay: int = 0,
                  quantum: float = 0.0, disturbance: np.ndarray | None = None,
                  pulses: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The axis in the EMPS loop driven by ``reference`` (one value per control period ``period`` [s]).

    Starts at rest at 0. ``quantum``: the encoder's step (0: no quantisation); ``disturbance``: a
    force [N or N*m] per period added to the drive's; ``pulses``: volts per period added to the
    command after its saturation. Returns ``time`` [s], ``position`` (the quantised reading the
    controller used), ``command`` (nu(k) as the controller wrote it) and ``position_true``,
    ``velocity_true`` at each control instant.
    """
    ref = np.asarray(reference, dtype=float)
    n = ref.size
    reading = np.empty(n)
    command = np.empty(n)
    q_true = np.empty(n)
    v_true = np.empty(n)
    q = v = 0.0
    law = EMPS(EMPSGains(kp=kp, kv=kv, drive_gain=gain, limit=limit, delay=delay), period, 1.0)
    meas = Measurement()
    for k in range(n):
        q_true[k], v_true[k] = q, v
        r = round(q / quantum) * quantum if quantum > 0.0 else q
        reading[k] = r
        meas.theta_motor = meas.theta_load = r
        meas.theta_ref = float(ref[k])
        f = law.update(meas) + gain * (float(pulses[k]) if pulses is not None else 0.0)
        command[k] = law.nu
        if disturbance is not None:
            f += float(disturbance[k])
        q, v = advance(q, v, f, period, inertia, viscous, coulomb, offset)
    return {"time": np.arange(n) * period, "position": reading, "command": command,
            "position_true": q_true, "velocity_true": v_true}


def ar1_disturbance(samples: int, period: float, correlation_time: float, rms: float, seed: int) -> np.ndarray:
    """A stationary first-order autoregressive force [N or N*m]: correlation exp(-lag/``correlation_time``),
    standard deviation ``rms``, started from its stationary distribution (seeded, reproducible).

    >>> d = ar1_disturbance(200_000, 1e-3, 0.01, 2.0, seed=1)
    >>> bool(abs(d.std() - 2.0) < 0.05)
    True
    """
    rng = np.random.default_rng(seed)
    a = math.exp(-period / correlation_time)
    w = rng.standard_normal(samples) * rms * math.sqrt(1.0 - a * a)
    w[0] = rng.standard_normal() * rms
    from scipy import signal

    return signal.lfilter([1.0], [1.0, -a], w)
