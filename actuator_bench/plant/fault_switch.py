"""Motor faults switched in the model of one run: ``open``, ``short`` and ``weak``, and their log.

The schedule (:mod:`actuator_bench.plant.faults`) says when; :class:`MotorFaultSwitch` changes the
model and data then, before the physics of that control step (never told to the controller), and
keeps the log (control step, motor, kind, factor) the drive's per-motor traces are derived with
(:mod:`actuator_bench.plant.drive_record`). :meth:`MotorFaultSwitch.reset` puts the model back as built.
"""

from __future__ import annotations

import numpy as np

from ..config.sections import FaultConfig, MotorsConfig
from .builder import BuiltModel
from .command import DriveCommand
from .handles import MjHandles

__all__ = ["MotorFaultSwitch"]


class MotorFaultSwitch:
    """Switches the motor faults in one run's model and data; ``log``: (step, motor index, kind, factor)."""

    def __init__(self, h: MjHandles, built: BuiltModel, motors: MotorsConfig, command: DriveCommand) -> None:
        self.m, self.d = h.m, h.d
        self.built = built
        self.command = command
        self._motor_ids = h.motor_ids
        #: the dcmotor windings have an inductance (their current is an activation, the last of each motor's)
        self._inductive = motors.is_dcmotor and (motors.inductance or 0.0) > 0.0
        m = self.m
        self._pristine = (m.opt.disableactuator, m.actuator_gainprm.copy(), m.actuator_forcerange.copy(),
                          m.actuator_ctrlrange.copy())
        self.log: list[tuple[int, int, str, float]] = []

    def reset(self) -> None:
        """Put the model's fault-switched values back as built (shorted windings disabled), the drive's state too."""
        m = self.m
        m.opt.disableactuator = self._pristine[0]
        m.actuator_gainprm[:] = self._pristine[1]
        m.actuator_forcerange[:] = self._pristine[2]
        m.actuator_ctrlrange[:] = self._pristine[3]
        self.command.reset()
        self.log = []

    def apply(self, fault: FaultConfig, step: int) -> None:
        """Start a motor fault now, before the physics of control step ``step`` (never told to the controller).

        ``open``: the motor's actuator (and its shorted winding) disabled, no torque, no winding
        current; ``short``: the motor's actuator disabled and its passive shorted winding (terminal
        voltage 0) enabled, so it brakes by its back-EMF, starting from the winding's state (current,
        temperature) at the fault; ``weak``: Kt and Ke x value (the dcmotor's K, its torque saturation,
        the current drive's set-point range and factor; the torque drive's command and limit).
        """
        assert fault.motor is not None
        j = fault.motor - 1
        m, cmd = self.m, self.command
        aid = int(self._motor_ids[j])
        group = self.built.motor_groups[fault.motor]
        short = self.built.short_ids.get(fault.motor)
        if fault.kind == "open":
            m.opt.disableactuator |= 1 << group
            if short is not None:
                m.opt.disableactuator |= 1 << short[1]
            if self._inductive:   # an open winding carries no current (its last activation; a later short
                for a in (aid,) + ((short[0],) if short is not None else ()):   # starts from 0)
                    self.d.act[int(m.actuator_actadr[a]) + int(m.actuator_actnum[a]) - 1] = 0.0
            self.log.append((step, j, "open", 0.0))
        elif fault.kind == "short":
            assert short is not None
            m.opt.disableactuator |= 1 << group
            m.opt.disableactuator &= ~(1 << short[1])
            # the shorted winding is the same winding: its state (current through the inductance,
            # temperature rise) carries over, so the current decays from the drive's instead of jumping to 0
            n, src, dst = int(m.actuator_actnum[aid]), int(m.actuator_actadr[aid]), int(m.actuator_actadr[short[0]])
            if n > 0 and int(m.actuator_actnum[short[0]]) == n:
                self.d.act[dst:dst + n] = self.d.act[src:src + n]
            self.log.append((step, j, "short", 0.0))
        elif fault.kind == "weak":
            v = float(fault.value) if fault.value is not None else 1.0
            cmd.kt_now[j] *= v
            if cmd.drive == "torque":
                m.actuator_ctrlrange[aid] *= v
                if cmd.scale is None:
                    cmd.scale = np.ones(cmd.n_motors)
                cmd.scale[j] *= v
            else:
                for a in (aid,) + ((short[0],) if short is not None else ()):
                    m.actuator_gainprm[a, 1] *= v      # the dcmotor's K (= Ke of the equivalent circuit)
                    m.actuator_forcerange[a] *= v      # Kt * current limit
                if cmd.drive == "current":
                    m.actuator_ctrlrange[aid] *= v     # set point range Kt * I_limit
                    assert cmd.scale is not None
                    cmd.scale[j] *= v
            cmd.set_uniform()
            self.log.append((step, j, "weak", v))
        else:
            raise ValueError(f"not a motor fault: {fault.kind!r}")
