"""The per-step record of the dcmotor drives' plant signals, and the per-motor traces derived from it.

Per control period (dcmotor drives only) :meth:`DriveRecord.record` keeps one row of each actuator's
first-substep force (the native sensor callback copied it into ``userdata``) and one of the motors'
ctrl as set; after the run :meth:`DriveRecord.traces` derives each motor's torque, current and
terminal voltage from them (vectorised, with the motor faults' log). Truth only: the judge reads these.
"""

from __future__ import annotations

import numpy as np

from ..config.sections import Scenario
from .builder import BuiltModel
from .drives import MotorConstants
from .handles import MjHandles

__all__ = ["DriveRecord"]


class DriveRecord:
    """The dcmotor drives' per-step record of one run (:attr:`active` False: a torque drive, nothing kept)."""

    def __init__(self, h: MjHandles, built: BuiltModel, sc: Scenario, constants: MotorConstants) -> None:
        mo = sc.plant.motors
        self.active = mo.is_dcmotor
        self.built = built
        self.constants = constants
        self.drive = mo.drive
        self.gear = sc.plant.gear_ratio
        self.n_motors = mo.count
        self.supply_voltage = mo.supply_voltage if mo.supply_voltage is not None else 0.0
        self.current_limit = mo.current_limit if mo.current_limit is not None else 0.0
        self._motor_ids = h.motor_ids
        self.rows = sc.sim.n_control
        self._frc = np.zeros((self.rows, h.nact) if self.active else (0, 0))
        self._ctl = np.zeros((self.rows, self.n_motors) if self.active else (0, 0))
        self._ud, self._ud_motor, self._ctrl, self._ctl_src = h.ud, h.ud_motor, h.ctrl, h.ctl_src
        #: rows recorded
        self.k = 0

    def record(self) -> None:
        """Keep this period's first-substep actuator forces and the motors' ctrl (after the physics step)."""
        k = self.k
        if k < self.rows:
            self._frc[k] = self._ud[self._ud_motor]
            self._ctl[k] = self._ctrl[self._ctl_src]
            self.k = k + 1

    def traces(self, rows: int, omega_reducer: np.ndarray, fault_log: list[tuple[int, int, str, float]]) -> dict[str, np.ndarray]:
        """Per-motor traces of the first ``rows`` control periods (dcmotor drives; {} otherwise).

        ``motor_torque_i`` [N*m, motor side]: motor i's electromagnetic torque in the period's first
        substep (its actuator, or its shorted winding after a short; cogging is not in it);
        ``motor_current_i`` [A] = motor_torque_i / Kt_i (the winding current after the drive's
        current limit; 0 when open); ``motor_voltage_i`` [V]: the terminal voltage the drive applies
        (voltage drive: the command clipped at the supply; current drive: the drive law
        clip(R*I* + Ke*omega_motor, +-V_supply) with the cold R; 0 while shorted);
        ``motor_current`` [A]: the sum over motors. ``omega_reducer`` [rad/s]: the output speed at t_k;
        ``fault_log``: the motor faults switched, (step, motor index, kind, factor).
        """
        if not self.active or rows == 0:
            return {}
        rows = min(rows, self.k)
        frc = self._frc[:rows]                         # (rows, nactuator)
        ctl = self._ctl[:rows]                         # (rows, count)
        n = self.n_motors
        cst = self.constants
        kt = np.repeat(cst.kt[None, :], rows, axis=0)
        shorted = np.zeros((rows, n), dtype=bool)
        for step, j, kind, v in fault_log:
            if kind == "weak":
                kt[step:, j] *= v
            elif kind == "short":
                shorted[step:, j] = True
            else:
                shorted[step:, j] = False
        torque = frc[:, list(self._motor_ids)]
        for mot, (sid, _) in self.built.short_ids.items():
            torque[:, mot - 1] = torque[:, mot - 1] + frc[:, sid]
        current = torque / kt
        vs, i_lim = self.supply_voltage, self.current_limit
        if self.drive == "voltage":
            volt = np.clip(ctl, -vs, vs)
        else:
            i_set = np.clip(ctl / kt, -i_lim, i_lim)       # MuJoCo clamps the set point at its ctrlrange
            emf = (cst.ke[None, :] * (kt / cst.kt[None, :])) * (self.gear * omega_reducer[:rows, None])
            volt = np.clip(cst.resistance[None, :] * i_set + emf, -vs, vs)
        volt = np.where(shorted, 0.0, volt)
        out: dict[str, np.ndarray] = {}
        for j in range(n):
            out[f"motor_torque_{j + 1}"] = np.ascontiguousarray(torque[:, j])
            out[f"motor_current_{j + 1}"] = np.ascontiguousarray(current[:, j])
            out[f"motor_voltage_{j + 1}"] = np.ascontiguousarray(volt[:, j])
        out["motor_current"] = current.sum(axis=1)
        return out
