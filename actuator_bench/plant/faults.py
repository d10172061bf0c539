"""The schedule of ``plant.faults``: when each fault starts, in control steps, and the trace that marks them.

A fault scheduled at ``time`` t_f takes effect at the first control step k with k*T >= t_f (T the
control period): a motor fault changes the plant before the physics of period k is stepped, an
encoder fault changes the reading of sample k. Faults are permanent from then on, except
``spike`` (the one sample k). The controller is never told: motor faults live in the plant
(:meth:`actuator_bench.plant.stepper.Plant.apply_fault`), encoder faults in the sensors
(:class:`actuator_bench.control.sensors.SensorBank`), and the controller only sees their readings.

``fault_active`` (a trace when faults are scheduled) is a bitmask per control step: bit i (value
2**i) is set while the i-th entry of ``plant.faults`` is active. No MuJoCo here.

Example
-------
>>> from actuator_bench.config.sections import FaultConfig
>>> s = FaultSchedule((FaultConfig(time=0.0025, kind="open", motor=2), FaultConfig(time=0.001, kind="spike", sensor="load",
...                    value=0.1)), control_period=0.001, n_steps=5)
>>> s.steps, s.active_mask(5).tolist()
((3, 1), [0.0, 2.0, 0.0, 1.0, 1.0])
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..config.sections import MOTOR_FAULTS, FaultConfig, fault_step

__all__ = ["FaultSchedule", "fault_step"]


class FaultSchedule:
    """The scheduled faults of a run, as control steps; motor faults handed out in time order."""

    def __init__(self, faults: Sequence[FaultConfig], control_period: float, n_steps: int) -> None:
        self.faults = tuple(faults)
        self.steps = tuple(fault_step(f.time, control_period) for f in self.faults)
        order = sorted(range(len(self.faults)), key=lambda i: (self.steps[i], i))
        self._motor = [(self.steps[i], i) for i in order if self.faults[i].kind in MOTOR_FAULTS
                       and self.steps[i] < n_steps]
        self._pos = 0
        #: the next control step at which a motor fault starts (n_steps when none is left)
        self.next_step = self._motor[0][0] if self._motor else n_steps
        self._n = n_steps

    def due(self, k: int) -> list[tuple[int, FaultConfig]]:
        """The motor faults (index in plant.faults, fault) that start at control step ``k``; advances ``next_step``."""
        out = []
        while self._pos < len(self._motor) and self._motor[self._pos][0] <= k:
            i = self._motor[self._pos][1]
            out.append((i, self.faults[i]))
            self._pos += 1
        self.next_step = self._motor[self._pos][0] if self._pos < len(self._motor) else self._n
        return out

    def sensor_events(self, sensor: str) -> list[tuple[int, str, float]]:
        """(step, kind, value) of the faults of encoder ``sensor`` ('load' or 'motor'), in time order."""
        ev = [(self.steps[i], i, f.kind, 0.0 if f.value is None else f.value)
              for i, f in enumerate(self.faults) if f.sensor == sensor]
        return [(s, kind, v) for s, _, kind, v in sorted(ev)]

    def active_mask(self, n: int) -> np.ndarray:
        """``fault_active`` over the first ``n`` control steps: sum of 2**i over the active faults i."""
        k = np.arange(n)
        mask = np.zeros(n)
        for i, (f, s) in enumerate(zip(self.faults, self.steps)):
            on = (k == s) if f.kind == "spike" else (k >= s)
            mask += np.where(on, float(2 ** i), 0.0)
        return mask
