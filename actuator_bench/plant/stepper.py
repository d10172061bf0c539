"""The plant of one run: one ``MjData`` stepped a control period at a time, and the truth read from it.

:class:`Plant` is the physics backend of a single run (the interface :class:`~.physics.Physics`, over
which the control-step loop :func:`actuator_bench.runs.runner.step_loop` is written once; a lane of a
sweep is :class:`~actuator_bench.plant.batch.BatchPlant`). It reads and returns Python floats. Its
parts, each its own small piece:

* the model and data (:func:`~.handles.mj_handles`: the ``MjData`` and the addresses it reads),
* the drive's command bookkeeping (:class:`~.command.DriveCommand`: the output-shaft torque split
  over the motors' ctrl through the drive's nominal conversion, :mod:`actuator_bench.plant.drives`),
* the motor faults switched at their control step (:class:`~.fault_switch.MotorFaultSwitch`, when
  :class:`~.faults.FaultSchedule` says),
* the dcmotor drives' per-step record and per-motor traces (:class:`~.drive_record.DriveRecord`),
* gear wear's dead zone per period (:class:`~.wear.WearSync`) and MuJoCo's warnings
  (:func:`~.mjlog.warning_text`).

Per control period the loop calls ``read()`` (the true state at t_k), then ``step(u)``: the scheduled
motor faults due start, the command is split over the motors (each motor's control is its motor-side
torque, current set point or terminal voltage, clipped by MuJoCo at its ``ctrlrange``), the
``substeps`` physics steps run in ONE call (the continuous Stribeck part of eq (2) is the native
passive callback of :mod:`actuator_bench.plant.native`; MuJoCo's frictionloss and damping carry the
breakaway and viscous parts), and the forces MuJoCo computed in the first substep, i.e. from the state
at t_k, come back from ``userdata`` where the sensor callback copied them. ``warned()`` says whether a
MuJoCo warning was raised since the last check (MuJoCo resets a state with NaN/inf, so any warning
ends a run). Nothing here reaches the controller except through the sensors. The names and signs of
what ``read``/``step`` return are :data:`~.physics.STATE` and :data:`~.physics.FORCES`.

Gear wear (``plant.backlash.wear_rate`` k_w > 0): the native sensor callback integrates
dj0/dt = k_w*|C|*|w_reducer| every physics step into the MjData (``userdata``); :meth:`Plant.advance`
moves the slack joint's range to +-(j0 + wear) before each control period. The dead zone is thus
piecewise constant over a control period T while the integral is not: the edge lags the wear by at
most one period's growth, k_w*|C|*|w|*T (docs/plant.md bounds it).

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> from actuator_bench.plant.builder import build_model
>>> sc = load_scenario("paper_simulation")
>>> p = Plant(build_model(sc), sc)
>>> u, friction, transmitted = p.step(5.0)       # 5 N*m from rest: below the breakaway, friction holds it
>>> u, round(friction, 9), abs(transmitted), p.warned()
(5.0, 5.0, 0.0, False)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from ..config.sections import FaultConfig, Scenario
from . import drives, mjlog
from . import native as passive
from .builder import BuiltModel
from .command import DriveCommand
from .drive_record import DriveRecord
from .fault_switch import MotorFaultSwitch
from .faults import FaultSchedule
from .handles import mj_handles
from .mjlog import MAX_QUOTED_WARNINGS
from .physics import FORCES, STATE, Physics, applied_friction
from .wear import WearSync

__all__ = ["Plant", "Physics", "STATE", "FORCES", "applied_friction", "MAX_QUOTED_WARNINGS"]

mjlog.install()   # MuJoCo's warnings into the runs' reasons, never into MUJOCO_LOG.TXT in the working directory


def _view(a: Any) -> Any:
    """A memoryview of an MjData array (a live view of the same memory)."""
    return memoryview(a)


class Plant:
    """One MjData stepped a control period at a time; angles [rad], velocities [rad/s], torques [N*m] output side.

    The loop's calls ``read``/``step``/``warned`` (see :class:`~.physics.Physics`) return Python floats
    (cheaper arithmetic in the laws than numpy scalars, the same IEEE values); ``step`` also starts
    the scheduled motor faults due at its control step. After ``on_warning``, :attr:`reason` says
    why (the loop knows when). ``set_command``/``advance`` are the same period in two
    calls, for the probes and tests that step the plant by hand.
    """

    STATE = STATE
    FORCES = FORCES

    def __init__(self, built: BuiltModel, sc: Scenario) -> None:
        passive.install()   # the model's native callbacks (refused if the host holds the slots)
        self.built = built
        self._make_data(built, sc)
        self._make_drive(built, sc)
        self._make_hooks(sc)
        self._watch_warnings(built)
        self._bind_steps()

    # ---------------------------------------------------------------- construction, in named steps
    def _make_data(self, built: BuiltModel, sc: Scenario) -> None:
        """The MjData and the addresses the per-step calls read (:func:`~.handles.mj_handles`)."""
        self.h = h = mj_handles(built)
        self.m, self.d = h.m, h.d
        self.qr, self.qs, self.ir, self.isl = h.qr, h.qs, h.ir, h.isl
        #: plant.offset [N*m]: in the passive force the sensor callback records, not friction (friction_true leaves it out)
        self.offset = sc.plant.offset
        self.substeps = sc.sim.substeps
        self.gear = sc.plant.gear_ratio
        self.n_motors = sc.plant.motors.count
        self.drive = sc.plant.motors.drive

    def _make_drive(self, built: BuiltModel, sc: Scenario) -> None:
        """The drive's command split, its motor-fault switch (the model as built) and its per-step record."""
        self.constants = built.constants if built.constants is not None else drives.motor_constants(sc.plant.motors)
        self.command = DriveCommand(self.h, sc, self.constants)
        self.divisor = self.command.divisor
        self.fault_switch = MotorFaultSwitch(self.h, built, sc.plant.motors, self.command)
        self.reset_faults()
        self.drive_record = DriveRecord(self.h, built, sc, self.constants)
        #: whether the per-step drive record is kept (dcmotor drives)
        self.records_drive = self.drive_record.active

    def _make_hooks(self, sc: Scenario) -> None:
        """The per-period hooks: the fault schedule and gear wear; the forces of the last period (for ``advance``)."""
        self.friction_true = 0.0
        self.torque_transmitted = 0.0
        self.u_applied = 0.0
        # gear wear: the dead zone of the next control period (half_width_true, a trace of the plant's own)
        self.half_width = sc.plant.backlash.half_width
        self._wear = WearSync(self.m, self.half_width) if sc.plant.backlash.wear_rate > 0 else None
        self.FORCES = self.forces_for(sc)
        self._rows = sc.sim.n_control
        self.faults = FaultSchedule(sc.plant.faults, sc.sim.control_period, sc.sim.n_control)

    def _watch_warnings(self, built: BuiltModel) -> None:
        """The warning counters as they are now (clean), the texts raised before this plant forgotten."""
        self._warn = self.h.warn           # a live view of the warning counters
        self._clean = self._warn.tobytes()
        self.reason = ""
        mjlog.take()   # texts of warnings raised before this plant existed are not its own
        self._compile_warnings = built.compile_warnings

    def _bind_steps(self) -> None:
        # the per-step calls as closures over prebound locals: fewer instructions per control step
        # than methods looking their attributes up (measured with callgrind: docs/speed.md)
        for name in ("read", "step", "warned"):
            if getattr(type(self), name) is not getattr(Plant, name):
                raise TypeError(f"{type(self).__name__}.{name}: override Plant._bind, which builds the per-step functions")
        self.read, self.step, self.warned = self._bind()  # type: ignore[method-assign, assignment]

    def _plain(self) -> bool:
        """Whether a control period is the command and the physics call only: torque drive on every motor,
        nothing recorded or switched per period, ``advance``/``set_command`` not overridden."""
        return (self.command.scale is None and self.h.all_motors and not self.records_drive and self._wear is None
                and self.faults.next_step >= self._rows
                and type(self).advance is Plant.advance and type(self).set_command is Plant.set_command)

    def _bind(self) -> tuple[Callable[[], tuple[float, float, float, float]], Callable[[float], tuple[float, ...]],
                             Callable[[], bool]]:
        """(read, step, warned) of this MjData as closures; a subclass changing what a control step
        does (e.g. to record or inject something) overrides this and wraps them."""
        m, d, substeps = self.m, self.d, self.substeps
        # memoryviews of the MjData's arrays: indexing one gives the same Python float as ndarray.item,
        # in about half the instructions (no method call, no numpy scalar machinery)
        qpos, qvel, ud = _view(d.qpos), _view(d.qvel), _view(self.h.ud)
        qr, ir, qs, isl = self.qr, self.ir, self.qs, self.isl
        mj_step = mujoco.mj_step
        warn_list, clean = _view(self._warn).tolist, self._warn.tolist()   # the counters (a strided view)

        def read() -> tuple[float, float, float, float]:
            return qpos[qr], qvel[ir], qpos[qs], qvel[isl]

        if isl < 0:   # no play: the load moves with the reducer
            def read() -> tuple[float, float, float, float]:
                return qpos[qr], qvel[ir], 0.0, 0.0
        offset = self.offset

        def warned() -> bool:
            return warn_list() != clean

        if self._plain():   # torque drive, no fault scheduled: the period in a few prebound calls
            fill, divisor = self.h.ctrl.fill, self.divisor

            def step(u_output: float) -> tuple[float, ...]:
                fill(u_output / divisor)
                ud[0] = 1.0      # the sensor callback records the first substep's forces into userdata
                mj_step(m, d, substeps)
                return ud[4], applied_friction(ud[1], ud[2]) - offset, -ud[3]
        else:
            faults, advance, set_command, apply_fault = self.faults, self.advance, self.set_command, self.apply_fault
            counter = [0]
            own = self.trace_values if self._wear is not None else None

            def step(u_output: float) -> tuple[float, ...]:
                k = counter[0]
                if k == faults.next_step:       # scheduled motor faults start before this period's physics
                    for _, fault in faults.due(k):
                        apply_fault(fault, k)
                counter[0] = k + 1
                set_command(u_output)
                advance()         # (a subclass may override it: the values are read from the attributes)
                out = (self.u_applied, self.friction_true, self.torque_transmitted)
                return out if own is None else out + own()

        read.__doc__ = Plant.read.__doc__
        step.__doc__ = Plant.step.__doc__
        warned.__doc__ = Plant.warned.__doc__
        return read, step, warned

    # ---------------------------------------------------------------- the loop's interface
    # (the instance's own read/step/warned are the closures of _bind; these document them)
    def read(self) -> tuple[float, float, float, float]:
        """(theta_reducer, omega_reducer, delta_theta, delta_omega) now, as Python floats."""
        raise NotImplementedError  # pragma: no cover - replaced in __init__

    def step(self, u_output: float) -> tuple[float, ...]:
        """Start the motor faults due now, command ``u_output`` [N*m], one control period in one
        ``mj_step(m, d, substeps)`` call; (u applied, friction_true, torque_transmitted) of its first substep [N*m]."""
        raise NotImplementedError  # pragma: no cover - replaced in __init__

    def warned(self) -> bool:
        """Whether MuJoCo raised a warning (it flags and resets any NaN/inf/huge qpos, qvel, qacc or ctrl)."""
        raise NotImplementedError  # pragma: no cover - replaced in __init__

    def on_warning(self, step: int) -> bool:
        """The run stops at control step ``step``: note why; nothing is left running (False)."""
        self.reason = mjlog.warning_text(self._warn, self.d.warning.lastinfo, [*self._compile_warnings, *mjlog.take()])
        return False

    @classmethod
    def forces_for(cls, sc: Scenario) -> tuple[str, ...]:
        """What ``step`` returns for scenario ``sc``: :data:`FORCES`, then the plant's own traces
        (``half_width_true`` with gear wear)."""
        return FORCES + (("half_width_true",) if sc.plant.backlash.wear_rate > 0 else ())

    # ---------------------------------------------------------------- commands and faults
    def set_command(self, u_output: float) -> None:
        """Split an output-shaft torque [N*m] evenly over the motors through the drive's nominal
        conversion (:func:`actuator_bench.plant.drives.drive_divisor`: motor torque, current set point or
        terminal voltage per motor; :meth:`~.command.DriveCommand.set_command`)."""
        self.command.set_command(u_output)

    def reset_faults(self) -> None:
        """Put the model's fault-switched values back as built (shorted windings disabled)."""
        self.fault_switch.reset()

    def apply_fault(self, fault: FaultConfig, step: int) -> None:
        """Start a motor fault now, before the physics of control step ``step`` (never told to the
        controller): :meth:`~.fault_switch.MotorFaultSwitch.apply` (``open``, ``short``, ``weak``)."""
        self.fault_switch.apply(fault, step)

    @property
    def kt_now(self) -> np.ndarray:
        """Each motor's torque constant now [N*m/A] (weak faults scale it)."""
        return self.command.kt_now

    # ---------------------------------------------------------------- stepping
    def advance(self) -> tuple[float, float, float]:
        """One control period: ``substeps`` physics steps in one ``mj_step`` call (the Stribeck term is
        the native passive callback, :mod:`actuator_bench.plant.native`); returns and keeps
        (``u_applied``, ``friction_true``, ``torque_transmitted``).

        The forces recorded are those of the first substep, which MuJoCo computed from the state at
        the start of the period; the sensor callback copies them into ``userdata`` when the flag is set.
        """
        ud = self.h.ud
        if self._wear is not None:
            self.half_width = self._wear.half_width(passive.wear_completed(ud, self.d.time))
        ud[0] = 1.0
        mujoco.mj_step(self.m, self.d, self.substeps)
        self.friction_true = applied_friction(ud.item(1), ud.item(2)) - self.offset
        self.torque_transmitted = -ud.item(3)
        self.u_applied = ud.item(4)
        if self.records_drive:
            self.drive_record.record()
        return self.u_applied, self.friction_true, self.torque_transmitted

    def drive_traces(self, rows: int, omega_reducer: np.ndarray) -> dict[str, np.ndarray]:
        """Per-motor traces of the first ``rows`` control periods (dcmotor drives; {} otherwise):
        :meth:`~.drive_record.DriveRecord.traces` with the motor faults switched. ``omega_reducer``
        [rad/s]: the output speed at t_k."""
        return self.drive_record.traces(rows, omega_reducer, self.fault_switch.log)

    def trace_values(self) -> tuple[float, ...]:
        """The plant's own traces after :data:`FORCES` (see :meth:`forces_for`) for the period just advanced (``half_width_true``:
        the half-width j0(t_k) [rad] the period ran with)."""
        return (self.half_width,) if self._wear is not None else ()

    def step_physics(self) -> None:
        """One physics step (probes): the Stribeck term is applied by the passive callback."""
        mujoco.mj_step(self.m, self.d)

    # ---------------------------------------------------------------- truth
    def warnings(self) -> int:
        """Total count of MuJoCo warnings raised so far in this MjData."""
        return int(self._warn.sum())

    def warning_text(self) -> str:
        """Names of the MuJoCo warnings raised so far, e.g. 'mjWARN_BADQACC x1 (info 0)'."""
        return mjlog.warning_text(self._warn, self.d.warning.lastinfo)
