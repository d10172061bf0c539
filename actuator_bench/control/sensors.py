"""What a real bench measures: encoders (quantised, noisy), sampled every control period.

The sensors see the true angles the plant hands them and return a :class:`Measurement`; nothing
else crosses to the controller. Velocities are obtained as a bench drive does: backward difference
of the *measured* angle over the control period, optionally through a first-order low-pass filter.
No MuJoCo here.

Scheduled encoder faults (``plant.faults`` with ``sensor``: dropout, stuck, offset, spike) act on
the reading here, so the controller only ever sees the faulty reading (``fault_events``; one run only).

Noise comes from ``numpy.random.default_rng(seed)`` (one child stream per encoder), drawn a block of
control steps at a time (:meth:`SensorBank.draw`; a block of draws is the same stream as one draw of
the whole run), so a run is bit-identical for a seed, memory does not grow with the duration, and one
encoder's settings do not change the other's noise.

One bank serves one run (floats) or a batch of runs (every setting and reading an (nsim,) array,
element i bit-identical to the run of ``cfg[i]`` alone): pass one :class:`SensorsConfig`
or a sequence of them.

Example
-------
>>> s = SensorsConfig(load_encoder=EncoderConfig(counts_per_rev=4096))
>>> bank = SensorBank(s, control_period=1e-3, seed=0)
>>> bank.draw(2)
>>> m = bank.sample(0, 0.0, 0.001, 0.05)
>>> m.theta_load == 0.0015339807878856412   # one count of a 4096-count encoder
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..fields import MJ_MAXVAL, param
from .ops import ARRAY, FLOAT, Ops

# ---- the sensors section of a scenario


@dataclass(frozen=True)
class EncoderConfig:
    """An incremental encoder: quantisation and Gaussian noise, sampled every control period."""

    counts_per_rev: int = param(0, "counts/rev", "resolution on its own shaft (0 = ideal, no quantisation)", ge=0)
    noise_std: float = param(0.0, "rad", "standard deviation of Gaussian noise added before quantisation (<= mjMAXVAL = "
                             "1e10 rad, the largest angle MuJoCo accepts)", ge=0, le=MJ_MAXVAL)


@dataclass(frozen=True)
class SensorsConfig:
    """What a real bench measures: a load encoder and a motor encoder."""

    load_encoder: EncoderConfig = field(default_factory=EncoderConfig)
    motor_encoder: EncoderConfig = field(default_factory=EncoderConfig)
    velocity_filter_hz: float = param(0.0, "Hz", "cut-off of the first-order filter on the differentiated angle (0 = none)", ge=0)


# ---- the sensors at run time


class Measurement:
    """One control period's measurement record: all the controller may know.

    Angles [rad] (``theta_motor`` on the motor shaft), velocities [rad/s] estimated from the
    encoders, the reference and the time [s]. Floats (one run) or (nsim,) arrays (a batch). The same
    object is updated in place every control period: copy the numbers you keep.

    Attributes
    ----------
    time : float
        t_k = k*T [s].
    theta_ref, omega_ref, alpha_ref : float
        The reference theta_d and its first two derivatives [rad, rad/s, rad/s^2].
    theta_load : float
        The load encoder's reading (quantised and noisy as the scenario's sensors say) [rad].
    theta_motor : float
        The motor encoder's reading, on the **motor shaft** (theta_motor/gear_ratio is the reducer
        output) [rad].
    omega_load, omega_motor : float
        Backward differences of the readings over T, through ``sensors.velocity_filter_hz`` [rad/s].
    """

    __slots__ = ("time", "theta_load", "theta_motor", "omega_load", "omega_motor",
                 "theta_ref", "omega_ref", "alpha_ref")

    def __init__(self) -> None:
        self.time = 0.0
        self.theta_load: Any = 0.0
        self.theta_motor: Any = 0.0
        self.omega_load: Any = 0.0
        self.omega_motor: Any = 0.0
        self.theta_ref: Any = 0.0
        self.omega_ref: Any = 0.0
        self.alpha_ref: Any = 0.0


def nearest_count(theta: Any, q: Any) -> Any:
    """``theta`` rounded to the nearest multiple of the count ``q`` [rad] (floats or arrays)."""
    return q * (np.floor if isinstance(theta, np.ndarray) else math.floor)(theta / q + 0.5)


class _Channel:
    """One encoder and its velocity estimator, for one run (floats) or a batch ((nsim,) arrays)."""

    __slots__ = ("op", "quantised", "q", "std", "rngs", "noise", "prev", "vel", "alpha", "first", "noisy", "rounding",
                 "faults", "f_pos", "f_offset", "f_hold", "f_k")

    def __init__(self, encs: Sequence[EncoderConfig], rngs: Sequence[np.random.Generator], alpha: Sequence[float],
                 op: Ops) -> None:
        self.op = op
        batch = op is ARRAY

        def param(values: list[Any]) -> Any:
            return np.array(values) if batch else values[0]

        self.quantised = param([e.counts_per_rev > 0 for e in encs])
        self.q = param([2.0 * math.pi / e.counts_per_rev if e.counts_per_rev > 0 else 1.0 for e in encs])
        self.std = [e.noise_std for e in encs]
        self.rngs = list(rngs)
        self.alpha = param(list(alpha))
        self.noise: Any = None
        self.prev: Any = 0.0
        self.vel: Any = 0.0
        self.first = True
        # structural shortcuts, kept because they measured well above the 5 % bar (docs/speed.md):
        # no noise is added where no encoder has any (adding -0.0 would give the same bits), and
        # the rounding is skipped / applied without a select where no / every encoder quantises
        self.noisy = any(std > 0 for std in self.std)
        n_q = sum(e.counts_per_rev > 0 for e in encs)
        self.rounding = "none" if n_q == 0 else "all" if n_q == len(encs) else "some"
        self.set_faults(())

    def set_faults(self, events: Sequence[tuple[int, str, float]]) -> None:
        """Scheduled encoder faults, (control step, kind, value) in time order (see
        :mod:`actuator_bench.plant.faults`): ``offset`` adds value [rad] from its step on, ``spike`` adds
        value to that one sample, ``stuck`` reads value from then on, ``dropout`` holds the last
        reading given before its step. The velocity estimate differentiates the faulty reading."""
        if events and self.op is ARRAY:
            raise ValueError("encoder faults are simulated by one run only (a batch refuses plant.faults)")
        self.faults = list(events)
        self.f_pos = 0
        self.f_offset = 0.0
        self.f_hold: float | None = None
        self.f_k = 0          # the control step of the next reading

    def _faulty(self, k: int, y: Any) -> Any:
        ev = self.faults
        spike = 0.0
        while self.f_pos < len(ev) and ev[self.f_pos][0] <= k:
            step, kind, value = ev[self.f_pos]
            self.f_pos += 1
            if kind == "offset":
                self.f_offset += value
            elif kind == "spike":
                spike += value if step == k else 0.0
            elif kind == "stuck":
                self.f_hold = value
            elif kind == "dropout":
                # the last reading given (at step 0 there is none yet: the first reading is held)
                self.f_hold = (y + self.f_offset) if self.first else self.prev
        if self.f_hold is not None:
            return self.f_hold
        return y + self.f_offset + spike

    def draw(self, nb: int) -> None:
        """The noise of the next ``nb`` samples [rad]; -0.0 for a noiseless encoder (theta + -0.0 is theta, bit for bit)."""
        if not self.noisy:
            return
        cols = [rng.standard_normal(nb) * std if std > 0 else np.full(nb, -0.0) for rng, std in zip(self.rngs, self.std)]
        self.noise = np.stack(cols, axis=1) if self.op is ARRAY else cols[0].tolist()

    def read(self, j: int, theta_true: Any, T: float) -> tuple[Any, Any]:
        """(reading [rad], velocity estimate [rad/s]) at sample ``j`` of the drawn block from the true angle."""
        theta = theta_true + self.noise[j] if self.noisy else theta_true
        rounding = self.rounding
        if rounding == "none":
            y = theta
        elif rounding == "all":
            y = nearest_count(theta, self.q)
        else:
            y = self.op.where(self.quantised, nearest_count(theta, self.q), theta)
        if self.faults:
            y = self._faulty(self.f_k, y)
            self.f_k += 1
        if self.first:
            self.first = False
            raw = 0.0 * y
        else:
            raw = (y - self.prev) / T
        self.vel = self.vel + self.alpha * (raw - self.vel)
        self.prev = y
        return y, self.vel

    def reader(self, T: float) -> Callable[[int, Any], tuple[Any, Any]]:
        """:meth:`read` of one run (floats) as a closure over prebound locals, the channel's state in
        the closure (the same operations, so the same bits; fewer instructions per control step).
        A channel with encoder faults, or a batch, reads through :meth:`read`."""
        if self.op is not FLOAT or self.faults:
            generic = self.read
            return lambda j, theta_true: generic(j, theta_true, T)
        alpha, q, noisy, floor = self.alpha, self.q, self.noisy, math.floor
        quantised = self.rounding == "all"     # one run: its one encoder quantises or not
        ch = self
        prev, vel, first = self.prev, self.vel, self.first

        def read(j: int, theta_true: float) -> tuple[float, float]:
            nonlocal prev, vel, first
            theta = theta_true + ch.noise[j] if noisy else theta_true
            y = q * floor(theta / q + 0.5) if quantised else theta    # nearest_count on a float
            if first:
                first = False
                raw = 0.0 * y
            else:
                raw = (y - prev) / T
            vel = vel + alpha * (raw - vel)
            prev = y
            return y, vel

        return read


class SensorBank:
    """Both encoders and their velocity estimators.

    ``cfg`` and ``seed``: one :class:`SensorsConfig` and an int (one run), or
    sequences of them (a batch: readings are (nsim,) arrays). ``control_period`` [s] is the sample
    period. ``fault_events`` (one run): {"load" | "motor": [(control step, kind, value), ...]}. Call
    :meth:`draw` before each block of samples.
    """

    def __init__(self, cfg: SensorsConfig | Sequence[SensorsConfig], control_period: float, seed: int | Sequence[int],
                 fault_events: Mapping[str, Sequence[tuple[int, str, float]]] | None = None) -> None:
        batch = not isinstance(cfg, SensorsConfig)
        cfgs = list(cfg) if not isinstance(cfg, SensorsConfig) else [cfg]
        seeds = list(seed) if not isinstance(seed, int) else [seed]
        if len(seeds) != len(cfgs):
            raise ValueError(f"SensorBank: {len(cfgs)} sensor settings but {len(seeds)} seeds")
        streams = [[np.random.default_rng(s) for s in np.random.SeedSequence(sd).spawn(2)] for sd in seeds]
        T = control_period
        alpha = [1.0 - math.exp(-2.0 * math.pi * c.velocity_filter_hz * T) if c.velocity_filter_hz > 0 else 1.0
                 for c in cfgs]
        op = ARRAY if batch else FLOAT
        self.T = T
        self.load = _Channel([c.load_encoder for c in cfgs], [s[0] for s in streams], alpha, op)
        self.motor = _Channel([c.motor_encoder for c in cfgs], [s[1] for s in streams], alpha, op)
        for name, events in (fault_events or {}).items():   # {'load' | 'motor': [(step, kind, value), ...]}
            getattr(self, name).set_faults(events)
        self.meas = Measurement()
        if not batch:   # one run: the per-step call as a closure over prebound locals (the same bits)
            self.sample = self._bind_sample()  # type: ignore[method-assign, assignment]

    def _bind_sample(self) -> Callable[[int, float, float, float], Measurement]:
        m = self.meas
        load, motor = self.load.reader(self.T), self.motor.reader(self.T)

        def sample(j: int, time: float, theta_load_true: float, theta_motor_true: float) -> Measurement:
            m.time = time
            m.theta_load, m.omega_load = load(j, theta_load_true)
            m.theta_motor, m.omega_motor = motor(j, theta_motor_true)
            return m

        sample.__doc__ = SensorBank.sample.__doc__
        return sample

    def draw(self, nb: int) -> None:
        """Draw the noise of the next ``nb`` samples (indices 0..nb-1 of :meth:`sample`)."""
        self.load.draw(nb)
        self.motor.draw(nb)

    def sample(self, j: int, time: float, theta_load_true: Any, theta_motor_true: Any) -> Measurement:
        """Measure at sample ``j`` of the drawn block (at ``time`` [s]) from the true load and motor angles [rad]."""
        m = self.meas
        m.time = time
        T = self.T
        m.theta_load, m.omega_load = self.load.read(j, theta_load_true, T)
        m.theta_motor, m.omega_motor = self.motor.read(j, theta_motor_true, T)
        return m
