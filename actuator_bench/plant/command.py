"""The drive's command bookkeeping of one run: the output-shaft torque split into each motor's ctrl.

The controller's torque u [N*m, output shaft] becomes each motor's drive input u / divisor (motor
torque, current set point or terminal voltage: :func:`actuator_bench.plant.drives.drive_divisor`,
with the NOMINAL constants the controller's designer believes), times a per-motor factor from the
drive input to the actuator's ctrl: the current drive's set point I* times the motor's true Kt, a
weak motor fault's factor. :class:`DriveCommand` keeps those factors and each motor's torque constant
now (the motor faults of :mod:`actuator_bench.plant.fault_switch` change them) and writes the ctrl.
"""

from __future__ import annotations

import numpy as np

from ..config.sections import Scenario
from . import drives
from .drives import MotorConstants
from .handles import MjHandles

__all__ = ["DriveCommand"]


class DriveCommand:
    """The split of an output-shaft torque over the motors' ctrl, and the drive's per-motor state.

    ``scale`` (the per-motor factor from the drive input to the ctrl; None: all ones), ``uniform``
    (that factor when every motor's is alike, else None) and ``kt_now`` (each motor's torque
    constant now [N*m/A]) start as built (:meth:`reset`); a weak motor fault changes them.
    """

    def __init__(self, h: MjHandles, sc: Scenario, constants: MotorConstants) -> None:
        mo, nm = sc.plant.motors, sc.nominal.motors
        self.drive = mo.drive
        self.n_motors = mo.count
        #: the controller's conversion of its torque into the drive inputs (nominal constants): u / divisor per motor
        self.divisor = drives.drive_divisor(mo.drive, mo.count, sc.plant.gear_ratio, nm.resistance, nm.torque_constant)
        self.constants = constants
        self._ctrl = h.ctrl
        self._ctl_src, self._motor_slice, self._motor_ids, self._all_motors = h.ctl_src, h.motor_slice, h.motor_ids, h.all_motors
        self.scale: np.ndarray | None = None
        self.uniform: float | None = None
        self.kt_now = constants.kt.copy()
        self.reset()

    def reset(self) -> None:
        """The factors and torque constants as built (no fault)."""
        cst = self.constants
        self.scale = cst.kt.copy() if self.drive == "current" else None
        self.set_uniform()
        self.kt_now = cst.kt.copy()

    def set_uniform(self) -> None:
        """Note whether every motor's factor is alike (after a change of :attr:`scale`)."""
        s = self.scale
        self.uniform = float(s[0]) if s is not None and bool(np.all(s == s[0])) else None

    def set_command(self, u_output: float) -> None:
        """Split an output-shaft torque [N*m] evenly over the motors into their ctrl (MuJoCo clips it at
        each actuator's ``ctrlrange``)."""
        per_motor = u_output / self.divisor
        if self.uniform is not None:      # every motor's factor alike (current drive, no spread/fault)
            self._ctrl[self._ctl_src] = per_motor * self.uniform
        elif self.scale is not None:
            per = per_motor * self.scale
            if self._motor_slice is not None:
                self._ctrl[self._motor_slice] = per
            else:
                self._ctrl[self._motor_ids] = per
        elif self._all_motors:
            self._ctrl.fill(per_motor)
        elif self._motor_slice is not None:
            self._ctrl[self._motor_slice] = per_motor
        else:
            self._ctrl[self._motor_ids] = per_motor
