"""The interface of a physics backend: what the control-step loop reads, commands and steps.

The loop (:func:`actuator_bench.runs.runner.control_steps`) is written once over :class:`Physics`;
:class:`~actuator_bench.plant.stepper.Plant` (one ``MjData``, Python floats) and
:class:`~actuator_bench.plant.batch.BatchPlant` (one ``mujoco.batch`` lane, (nsim,) arrays) implement it.
What a backend returns is named by :data:`STATE` and :data:`FORCES`, which become trace columns: a
backend that reports more (e.g. a motor current) adds a name and a value, and the record follows.

Sign conventions (output shaft):
  ``friction_true`` = F of eq (1)/(2): the friction torque the physics applied, positive when it
      opposes positive motion (sum of the frictionloss constraint force, the joint damper and the
      Stribeck term and the asymmetric part of the friction, negated: :func:`applied_friction`;
      ``plant.offset`` is in the recorded passive force but is not friction: the backends subtract it);
  ``torque_transmitted`` = C of eq (3): minus the backlash limit force on the slack joint, so that
      outside the dead zone C = K*(dtheta - j0*sign(dtheta)) and -C accelerates the load.
"""

from __future__ import annotations

from typing import Any, Protocol

__all__ = ["STATE", "FORCES", "Physics", "applied_friction"]

#: what ``read()`` returns, in order: reducer output angle [rad] and velocity [rad/s] (N*theta_e,
#: the gear side of the backlash), backlash deflection dtheta = theta_s - N*theta_e [rad] and its rate [rad/s]
STATE: tuple[str, ...] = ("theta_reducer", "omega_reducer", "delta_theta", "delta_omega")
#: what ``step()`` returns, in order [N*m, output shaft]: the torque the motors applied after their
#: limits, F of eq (2) as the physics applied it, C of eq (3) (all of the period's first substep)
FORCES: tuple[str, ...] = ("u", "friction_true", "torque_transmitted")


def applied_friction(constraint: Any, passive: Any) -> Any:
    """F of eq (2) as the physics applied it [N*m]: the frictionloss constraint force and the passive
    force (joint damper + the Stribeck term of :mod:`actuator_bench.plant.native`) on the reducer dof,
    negated (positive when opposing positive motion). Floats (one run) or arrays (a batch)."""
    return -(constraint + passive)


class Physics(Protocol):
    """The physics backend the control-step loop drives (floats for one run, (nsim,) arrays for a batch)."""

    STATE: tuple[str, ...]
    FORCES: tuple[str, ...]

    def read(self) -> tuple[Any, ...]:
        """The true state at the current time, in :attr:`STATE` order (fresh values, not live views)."""
        ...

    def step(self, u_output: Any) -> tuple[Any, ...]:
        """Apply the output-shaft torque command [N*m] and advance one control period; the forces of
        its first substep in :attr:`FORCES` order."""
        ...

    def warned(self) -> bool:
        """Whether a MuJoCo warning was raised since the last :meth:`on_warning`."""
        ...

    def on_warning(self, step: int) -> bool:
        """Take note of the simulations that raised a warning during control step ``step`` (they stop
        there); whether any simulation is still running."""
        ...
