"""The per-step record of the dcmotor drives' plant signals, and the per-motor traces derived from it.

Per control period (dcmotor drives only) :meth:`DriveRecord.record` keeps one row of each actuator's
first-substep force (the native sensor callback copied it into ``userdata``) and one of the motors'
ctrl as set; after the run :meth:`DriveRecord.traces` derives each motor's torque, current and
terminal voltage from them (vectorised, with the motor faults' log). Truth only: the judge reads these.
"""

from __future__ import annotations

import numpy as np

from ..config.sections import Scenario
from . import native as passive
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
        # the voltage drive's current limit: the terminal voltage of each motor in the recorded substep
        # (native chopper: userdata slot chopper_slot + CHOPPER_SLOTS*j + CHOPPER_RECORDED)
        self._chop = (np.arange(self.n_motors) * passive.CHOPPER_SLOTS + built.chopper_slot + passive.CHOPPER_RECORDED
                      if built.chopper_slot >= 0 else None)
        self._ud, self._ud_motor, self._ctrl, self._ctl_src = h.ud, h.ud_motor, h.ctrl, h.ctl_src
        #: rows recorded
        self.k = 0

    def record(self) -> None:
        """Keep this period's first-substep actuator forces and the motors' ctrl (after the physics step)."""
        k = self.k
        if k < self.rows:
            self._frc[k] = self._ud[self._ud_motor]
            self._ctl[k] = self._ctrl[self._ctl_src] if self._chop is None else self._ud[self._chop]
            self.k = k + 1

    def traces(self, rows: int, omega_reducer: np.ndarray, fault_log: list[tuple[int, int, str, float]]) -> dict[str, np.ndarray]:
        """Per-motor traces of the first ``rows`` control periods (dcmotor drives; {} otherwise).

        Record convention: the row of control step k holds the values of the period's **first
        substep** [t_k, t_k + h] (h = ``sim.timestep``), computed from the state at t_k, as the other
        force traces (``friction_true``, ``torque_transmitted``, ``u``) do.

        ``motor_torque_i`` [N*m, motor side]: motor i's electromagnetic torque in that substep (its
        actuator, or its shorted winding after a short; cogging is not in it). MuJoCo applies the
        current at the substep's end (its dcmotor's exact current update, ``actearly``), so
        ``motor_current_i`` [A] = motor_torque_i / Kt_i is the winding current i(t_k + h) (0 when
        open); the voltage drive has no torque saturation, so this is the winding current itself, kept
        within the current limit by its drive; ``motor_voltage_i`` [V]: the terminal voltage during
        that substep - voltage drive: the command clipped at the supply and lowered by the current
        limit, i(t_k + h) = a*i(t_k) + (1 - a)*(v - Ke*omega_motor(t_k))/R with a = exp(-h*R/L) (a = 0
        without inductance); current drive: the drive law clip(R*I* + Ke*omega_motor, +-V_supply) with
        the cold R; 0 while shorted; an open motor's back-EMF Ke*omega_motor (no current flows);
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
        opened = np.zeros((rows, n), dtype=bool)
        for step, j, kind, v in fault_log:
            if kind == "weak":
                kt[step:, j] *= v
            elif kind == "short":
                shorted[step:, j] = True
                opened[step:, j] = False
            else:
                shorted[step:, j] = False
                opened[step:, j] = True
        torque = frc[:, list(self._motor_ids)]
        for mot, (sid, _) in self.built.short_ids.items():
            torque[:, mot - 1] = torque[:, mot - 1] + frc[:, sid]
        current = torque / kt
        vs, i_lim = self.supply_voltage, self.current_limit
        # back-EMF Ke*omega_motor at t_k (a weak fault scales Ke with Kt)
        emf = (cst.ke[None, :] * (kt / cst.kt[None, :])) * (self.gear * omega_reducer[:rows, None])
        if self.drive == "voltage":
            volt = np.clip(ctl, -vs, vs)     # the native chopper's voltage, within the supply already
        else:
            i_set = np.clip(ctl / kt, -i_lim, i_lim)       # MuJoCo clamps the set point at its ctrlrange
            volt = np.clip(cst.resistance[None, :] * i_set + emf, -vs, vs)
        volt = np.where(shorted, 0.0, np.where(opened, emf, volt))
        out: dict[str, np.ndarray] = {}
        for j in range(n):
            out[f"motor_torque_{j + 1}"] = np.ascontiguousarray(torque[:, j])
            out[f"motor_current_{j + 1}"] = np.ascontiguousarray(current[:, j])
            out[f"motor_voltage_{j + 1}"] = np.ascontiguousarray(volt[:, j])
        out["motor_current"] = current.sum(axis=1)
        return out
