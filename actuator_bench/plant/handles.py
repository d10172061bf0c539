"""The model and data of one run: the ``MjData`` made from a built model, and the addresses the stepper reads.

:func:`mj_handles` is the construction step of :class:`~actuator_bench.plant.stepper.Plant`: one
``MjData`` of the compiled model, the qpos/dof addresses of the reducer and slack joints, which
actuators are the motors (a contiguous slice when they are), and the live views of ``ctrl``,
``userdata`` and the warning counters the per-step calls use. Nothing here steps the physics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from . import native as passive
from .builder import BuiltModel

__all__ = ["MjHandles", "mj_handles"]


@dataclass(frozen=True, eq=False)
class MjHandles:
    """One run's ``MjModel``/``MjData`` and the addresses into them."""

    #: the compiled model (faults switch some of its values) and its one data
    m: mujoco.MjModel
    d: mujoco.MjData
    #: qpos addresses of the reducer and slack joints, and their dof addresses
    qr: int
    qs: int
    ir: int
    isl: int
    #: the motors' actuator ids, in motor order
    motor_ids: np.ndarray
    #: the motors' actuators as one slice when they are contiguous (else None)
    motor_slice: slice | None
    #: whether the motors are every actuator of the model, in order
    all_motors: bool
    #: what indexes the motors in ``ctrl``: ``motor_slice``, or ``motor_ids`` when not contiguous
    ctl_src: Any
    #: number of actuators (motors, shorted windings, the LuGre state actuator)
    nact: int
    #: the slice of ``userdata`` where the sensor callback records each actuator's first-substep force
    ud_motor: slice
    #: live views: the actuators' ctrl, ``userdata``, the warning counters
    ctrl: np.ndarray
    ud: np.ndarray
    warn: np.ndarray


def mj_handles(built: BuiltModel) -> MjHandles:
    """A fresh ``MjData`` of ``built.model`` and the addresses the stepper uses."""
    m = built.model
    d = mujoco.MjData(m)
    ids = list(built.motor_ids)
    contiguous = ids == list(range(min(ids), max(ids) + 1))
    motor_slice = slice(min(ids), max(ids) + 1) if contiguous else None
    motor_ids = np.array(ids, dtype=int)
    nact = int(m.nactuator)
    return MjHandles(
        m=m, d=d,
        qr=int(m.jnt_qposadr[m.joint("reducer").id]), qs=int(m.jnt_qposadr[m.joint("slack").id]) if built.dof_slack >= 0 else -1,
        # qs -1: no play (the slack joint absent)
        ir=built.dof_reducer, isl=built.dof_slack,
        motor_ids=motor_ids, motor_slice=motor_slice, all_motors=ids == list(range(m.nu)),
        ctl_src=motor_slice if motor_slice is not None else motor_ids,
        nact=nact, ud_motor=slice(passive.NUSERDATA, passive.NUSERDATA + nact),
        ctrl=d.ctrl, ud=d.userdata, warn=d.warning.number)
