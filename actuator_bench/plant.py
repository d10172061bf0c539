"""The plant: one MjData stepped one control period at a time; truth.

The plant owns the physics. The continuous Stribeck part of eq (2) is a generalized force on the
reducer joint applied every physics substep by the native passive callback of
:mod:`actuator_bench.passive` (MuJoCo's frictionloss and damping carry the breakaway and viscous
parts), so a control period is one ``mj_step(m, d, substeps)`` call. It splits an output-shaft torque command evenly over the motors (each motor's
control is its motor-side torque, clipped by MuJoCo at its ``ctrlrange``) and reads the true signals
from what MuJoCo computed. Nothing here reaches the controller except through the sensors.

Sign conventions (output shaft):
  ``friction_true`` = F of eq (1)/(2): the friction torque the physics applied, positive when it
      opposes positive motion (sum of the frictionloss constraint force, the joint damper and the
      Stribeck term, negated);
  ``torque_transmitted`` = C of eq (3): minus the backlash limit force on the slack joint, so that
      outside the dead zone C = K*(dtheta - j0*sign(dtheta)) and -C accelerates the load.

Example
-------
>>> from actuator_bench.scenario import load_scenario
>>> from actuator_bench.model import build_model
>>> p = Plant(build_model(load_scenario("paper_simulation")), load_scenario("paper_simulation"))
>>> p.set_command(5.0); p.advance(); p.warnings()
0
"""

from __future__ import annotations


from typing import Any

import mujoco
import numpy as np

from . import passive
from .model import BuiltModel
from .scenario import Scenario


def applied_friction(constraint: Any, passive: Any) -> Any:
    """F of eq (2) as the physics applied it [N*m]: the frictionloss constraint force and the passive
    force (joint damper + the Stribeck term of :mod:`actuator_bench.passive`) on the reducer dof,
    negated (positive when opposing positive motion). Floats (one run) or arrays (a batch)."""
    return -(constraint + passive)


class Plant:
    """Steps the actuator; all angles [rad], velocities [rad/s], torques [N*m] output side."""

    def __init__(self, built: BuiltModel, sc: Scenario) -> None:
        passive.install()   # the model's Stribeck term (again, should something have replaced it)
        self.built = built
        self.m = built.model
        self.d = mujoco.MjData(self.m)
        self.substeps = sc.sim.substeps
        self.gear = sc.plant.gear_ratio
        self.n_motors = sc.plant.motors.count
        self.ir = built.dof_reducer
        self.isl = built.dof_slack
        self.qr = int(self.m.jnt_qposadr[self.m.joint("reducer").id])
        self.qs = int(self.m.jnt_qposadr[self.m.joint("slack").id])
        ids = list(built.motor_ids)
        self._motor_slice = slice(min(ids), max(ids) + 1) if ids == list(range(min(ids), max(ids) + 1)) else None
        self._motor_ids = np.array(ids, dtype=int)
        self._ctrl = self.d.ctrl
        self._all_motors = ids == list(range(self.m.nu))
        # live views of MjData arrays, resolved once
        self._qpos, self._qvel = self.d.qpos, self.d.qvel
        self._ud = self.d.userdata
        # forces computed at the start of the last control period (state at t_k)
        self.friction_true = 0.0
        self.torque_transmitted = 0.0
        self.u_applied = 0.0

    # ---------------------------------------------------------------- commands
    def set_command(self, u_output: float) -> None:
        """Split an output-shaft torque [N*m] evenly over the motors (motor side: / (gear * count))."""
        per_motor = u_output / (self.gear * self.n_motors)
        if self._all_motors:
            self._ctrl.fill(per_motor)
        elif self._motor_slice is not None:
            self._ctrl[self._motor_slice] = per_motor
        else:
            self._ctrl[self._motor_ids] = per_motor

    # ---------------------------------------------------------------- stepping
    def advance(self) -> None:
        """One control period: ``substeps`` physics steps in one ``mj_step`` call (the Stribeck term is
        the native passive callback, :mod:`actuator_bench.passive`).

        The forces recorded (``friction_true``, ``torque_transmitted``, ``u_applied``) are those of
        the first substep, which MuJoCo computed from the state at the start of the period; the
        sensor callback copies them into ``userdata`` when the flag is set.
        """
        ud = self._ud
        ud[0] = 1.0
        mujoco.mj_step(self.m, self.d, self.substeps)
        self.friction_true = applied_friction(ud.item(1), ud.item(2))
        self.torque_transmitted = -ud.item(3)
        self.u_applied = ud.item(4)

    def step_physics(self) -> None:
        """One physics step (probes): the Stribeck term is applied by the passive callback."""
        mujoco.mj_step(self.m, self.d)

    # ---------------------------------------------------------------- truth
    def warnings(self) -> int:
        """Total count of MuJoCo warnings raised so far in this MjData."""
        return int(sum(w.number for w in self.d.warning))

    def warning_text(self) -> str:
        """Names of the MuJoCo warnings raised so far, e.g. 'mjWARN_BADQACC x1'."""
        out = []
        for i, w in enumerate(self.d.warning):
            if w.number:
                out.append(f"{mujoco.mjtWarning(i).name} x{w.number} (info {w.lastinfo})")
        return ", ".join(out)
