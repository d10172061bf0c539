"""The physics backend of a lane of a sweep: one ``mujoco.batch.Batch`` of simulations stepped a control
period at a time, (nsim,) arrays in and out (the interface :class:`~actuator_bench.plant.physics.Physics`,
as :class:`~actuator_bench.plant.stepper.Plant` for one run).

Per control period ``step(u)`` splits each simulation's output-shaft command over its motors through
the drive's nominal conversion (:func:`actuator_bench.plant.drives.drive_divisor`), moves the worn
simulations' dead zones (:class:`~actuator_bench.plant.wear.WearSync`), runs ``substeps`` physics steps
in one ``Batch.step`` call and returns the forces of the first substep from ``userdata`` (the native
sensor callback of :mod:`actuator_bench.plant.native` copied them). A simulation that raises a MuJoCo
warning stops there; the others go on.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from mujoco import batch as mjbatch

from ..config.sections import Scenario
from . import drives, mjlog
from . import native as passive
from .builder import BuiltModel
from .physics import FORCES, STATE, applied_friction
from .wear import WearSync

__all__ = ["BatchPlant"]

mjlog.install()   # MuJoCo's warnings into the runs' reasons, never into MUJOCO_LOG.TXT in the working directory


class BatchPlant:
    """The simulations of a lane as one ``mujoco.batch.Batch`` (one compiled model per simulation).

    ``read``/``step`` take and return (nsim,) float64 arrays. A simulation that raises a warning
    stops there (it is no longer stepped); the others go on. :attr:`stop_step` (n_control where a
    simulation did not stop) and :attr:`reasons` say when and why.
    """

    STATE = STATE
    FORCES = FORCES

    def __init__(self, builts: Sequence[BuiltModel], scs: Sequence[Scenario], nthread: int | None = None) -> None:
        passive.install()
        m0 = builts[0].model
        nsim = len(builts)
        self.nsim = nsim
        self.batch = mjbatch.Batch(m0, nsim=nsim, nthread=nthread) if nthread else mjbatch.Batch(m0, nsim=nsim)
        self.batch.set_models([b.model for b in builts])
        self.substeps = scs[0].sim.substeps
        self.qr = int(m0.jnt_qposadr[m0.joint("reducer").id])
        self.ir, self.isl = builts[0].dof_reducer, builts[0].dof_slack
        self.qs = int(m0.jnt_qposadr[m0.joint("slack").id]) if self.isl >= 0 else -1   # -1: no play
        if any((x.dof_slack >= 0) != (self.isl >= 0) for x in builts):
            raise ValueError("BatchPlant: the simulations of a batch all have play, or none has")
        self.offset = np.array([sc.plant.offset for sc in scs])
        b = self.batch
        self._qpos, self._qvel, self._ctrl, self._ud = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl"), b.bind("userdata")
        ids = list(builts[0].motor_ids)
        self._motors: Any = slice(None) if ids == list(range(m0.nu)) else np.array(ids)
        # the controller's nominal conversion of its torque into each motor's drive input (as Plant.set_command)
        self._split = np.array([drives.drive_divisor(sc.plant.motors.drive, sc.plant.motors.count, sc.plant.gear_ratio,
                                                     sc.nominal.motors.resistance, sc.nominal.motors.torque_constant)
                                for sc in scs])
        # current drive: the actuator's ctrl is the set point times the motor's true Kt (nsim, count)
        self._scale = (np.stack([x.constants.kt for x in builts if x.constants is not None])
                       if scs[0].plant.motors.drive == "current" else None)
        if self._scale is not None and not isinstance(self._motors, np.ndarray):
            self._motors = np.array(ids)
        self._warn = b.warning                    # a live view of the counters, (nsim, nwarning, 2)
        self._seen = self._warn[..., 1].sum(axis=1)
        self._clean = self._warn.tobytes()
        self._ids: np.ndarray | None = None       # the simulations still stepped (None: all)
        # per-step plant hook: gear wear moves each worn simulation's slack range (its own model)
        self._wear = [(j, WearSync(x.model, sc.plant.backlash.half_width)) for j, (x, sc) in enumerate(zip(builts, scs))
                      if sc.plant.backlash.wear_rate > 0]
        self._time = b.bind("time")
        mjlog.take()   # texts of warnings raised before this batch existed are not its own
        self.alive = np.ones(nsim, dtype=bool)
        self.stop_step = np.full(nsim, scs[0].sim.n_control)
        self.reasons: dict[int, str] = {}

    def read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(theta_reducer, omega_reducer, delta_theta, delta_omega) of every simulation (copies)."""
        q, v = self._qpos, self._qvel
        if self.isl < 0:
            return q[:, self.qr].copy(), v[:, self.ir].copy(), np.zeros(self.nsim), np.zeros(self.nsim)
        return q[:, self.qr].copy(), v[:, self.ir].copy(), q[:, self.qs].copy(), v[:, self.isl].copy()

    def step(self, u_output: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Command ``u_output`` [N*m], one control period in one ``Batch.step(nstep=substeps)`` call;
        (u applied, friction_true, torque_transmitted) of its first substep [N*m]."""
        if self._scale is not None:
            self._ctrl[:, self._motors] = (u_output / self._split)[:, None] * self._scale
        else:
            self._ctrl[:, self._motors] = (u_output / self._split)[:, None]
        ud = self._ud
        if self._wear:   # the dead zone of this period: j0 + the wear integral of the MjData
            grown = passive.wear_completed(ud, self._time)
            for j, ws in self._wear:
                ws.half_width(float(grown[j]))
        ud[:, 0] = 1.0
        if self._ids is None:
            self.batch.step(nstep=self.substeps)
        else:
            self.batch.step(self._ids, nstep=self.substeps)
        return ud[:, 4].copy(), applied_friction(ud[:, 1], ud[:, 2]) - self.offset, -ud[:, 3]

    def warned(self) -> bool:
        """Whether some simulation raised a MuJoCo warning since the last :meth:`on_warning`."""
        return self._warn.tobytes() != self._clean

    def on_warning(self, step: int) -> bool:
        """The simulations with new warnings stop at control step ``step``; whether any is still running."""
        counts = self._warn[..., 1].sum(axis=1)
        newly = self.alive & (counts != self._seen)
        self._seen = np.where(newly, counts, self._seen)
        # MuJoCo's texts name no simulation: quoted only when one simulation raised them
        messages = mjlog.take()
        quoted = messages if int(newly.sum()) == 1 else []
        for j in np.flatnonzero(newly):
            self.stop_step[j] = step
            self.reasons[int(j)] = mjlog.warning_text(self._warn[j, :, 1], None, quoted)
        self.alive &= ~newly
        self._clean = self._warn.tobytes()
        self._ids = np.flatnonzero(self.alive)
        return bool(self.alive.any())
