"""The reference: its section (one frozen dataclass per ``reference.kind``) and the trajectory theta_d(t)
with its exact derivatives (no differentiation noise), evaluated once for every control instant, vectorised.

Example
-------
>>> import numpy as np
>>> th, om, al = reference_arrays(SineReference(amplitude=1.0, frequency=0.5), np.array([1.0]))
>>> round(float(th[0]), 12), round(float(om[0]), 12)
(0.0, -3.14159265359)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fields import param

# ---- the reference section of a scenario (reference.kind chooses the dataclass)


@dataclass(frozen=True)
class SineReference:
    """theta_d = offset + amplitude * sin(2*pi*frequency*t + phase)."""

    kind: str = param("sine", "-", "reference kind", choices=("sine",))
    amplitude: float = param(2.0, "rad", "amplitude")
    frequency: float = param(0.1, "Hz", "frequency", gt=0)
    offset: float = param(0.0, "rad", "offset")
    phase: float = param(0.0, "rad", "phase at t = 0")


@dataclass(frozen=True)
class StepReference:
    """theta_d = offset + amplitude * (t >= time)."""

    kind: str = param("step", "-", "reference kind", choices=("step",))
    amplitude: float = param(1.0, "rad", "step height")
    time: float = param(0.0, "s", "time of the step", ge=0)
    offset: float = param(0.0, "rad", "value before the step")


@dataclass(frozen=True)
class RampReference:
    """theta_d = offset + slope * max(t - start, 0)."""

    kind: str = param("ramp", "-", "reference kind", choices=("ramp",))
    slope: float = param(0.5, "rad/s", "ramp rate")
    start: float = param(0.0, "s", "time the ramp starts", ge=0)
    offset: float = param(0.0, "rad", "value before the ramp")


@dataclass(frozen=True)
class ChirpReference:
    """Linear chirp: theta_d = offset + amplitude * sin(2*pi*(f0*t + (f1-f0)*t^2/(2*sweep_time))), t <= sweep_time."""

    kind: str = param("chirp", "-", "reference kind", choices=("chirp",))
    amplitude: float = param(1.0, "rad", "amplitude")
    f0: float = param(0.05, "Hz", "start frequency", ge=0)
    f1: float = param(1.0, "Hz", "end frequency", ge=0)
    sweep_time: float = param(20.0, "s", "time over which the frequency goes from f0 to f1 (<= 1e154 s: its square is a "
                              "finite double)", gt=0, le=1e154)
    offset: float = param(0.0, "rad", "offset")


Reference = SineReference | StepReference | RampReference | ChirpReference
REFERENCE_KINDS: dict[str, type] = {"sine": SineReference, "step": StepReference,
                                    "ramp": RampReference, "chirp": ChirpReference}


# ---- the reference at run time


def reference_arrays(ref: Reference, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta_d [rad], omega_d [rad/s], alpha_d [rad/s^2] at times ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    if isinstance(ref, SineReference):
        w = 2.0 * np.pi * ref.frequency
        ph = w * t + ref.phase
        return (ref.offset + ref.amplitude * np.sin(ph), ref.amplitude * w * np.cos(ph),
                -ref.amplitude * w * w * np.sin(ph))
    if isinstance(ref, StepReference):
        th = ref.offset + ref.amplitude * (t >= ref.time)
        return th, np.zeros_like(t), np.zeros_like(t)
    if isinstance(ref, RampReference):
        on = t >= ref.start
        return ref.offset + ref.slope * np.where(on, t - ref.start, 0.0), np.where(on, ref.slope, 0.0), np.zeros_like(t)
    if isinstance(ref, ChirpReference):
        T = ref.sweep_time
        tc = np.minimum(t, T)
        k = (ref.f1 - ref.f0) / T
        # phase phi(t) = 2 pi (f0 t + k t^2 / 2) up to T, then continues at f1
        phi = np.where(t <= T, 2 * np.pi * (ref.f0 * tc + 0.5 * k * tc ** 2),
                       2 * np.pi * (ref.f0 * T + 0.5 * k * T ** 2 + ref.f1 * (t - T)))
        dphi = np.where(t <= T, 2 * np.pi * (ref.f0 + k * tc), 2 * np.pi * ref.f1)
        ddphi = np.where(t <= T, 2 * np.pi * k, 0.0)
        A = ref.amplitude
        return (ref.offset + A * np.sin(phi), A * np.cos(phi) * dphi,
                -A * np.sin(phi) * dphi ** 2 + A * np.cos(phi) * ddphi)
    raise TypeError(f"reference: unsupported kind {type(ref).__name__}")
