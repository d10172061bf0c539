"""The plant: the physics stepped one control period at a time, and the truth read from it.

Two physics backends with one small interface (:class:`Physics`), over which the control-step
loop (:func:`actuator_bench.runs.runner.step_loop`) is written once:

* :class:`Plant` steps one ``MjData`` (one run; it reads and returns Python floats; it also
  switches the scheduled motor faults, :meth:`Plant.apply_fault`, and records the dcmotor drives'
  per-motor signals, :meth:`Plant.drive_traces`), and
* :class:`BatchPlant` steps one ``mujoco.batch.Batch`` (a lane of a sweep; (nsim,) arrays).

Per control period the loop calls ``read()`` (the true state at t_k), then ``step(u)``: the
output-shaft torque command is split evenly over the motors through the drive's nominal conversion
(:mod:`actuator_bench.plant.drives`: each motor's control is its motor-side torque, current set point or
terminal voltage, clipped by MuJoCo at its ``ctrlrange``), the ``substeps`` physics steps run in
ONE call (the continuous Stribeck part of eq (2) is the native passive callback of
:mod:`actuator_bench.plant.native`; MuJoCo's frictionloss and damping carry the breakaway and viscous
parts), and the forces MuJoCo computed in the first substep, i.e. from the state at t_k, come back
from ``userdata`` where the sensor callback copied them. ``warned()`` says whether a MuJoCo warning
was raised since the last check (MuJoCo resets a state with NaN/inf, so any warning ends a run).
Nothing here reaches the controller except through the sensors.

What a backend returns is named by its class attributes :attr:`Physics.STATE` and
:attr:`Physics.FORCES`, which become trace columns: a backend that reports more (e.g. a motor
current) adds a name and a value, and the record follows.

Gear wear (``plant.backlash.wear_rate`` k_w > 0): the native sensor callback integrates
dj0/dt = k_w*|C|*|w_reducer| every physics step into the MjData (``userdata``); MuJoCo's joint
range is model data, which a physics callback may not write, so :meth:`Plant.advance` moves the
slack joint's range to +-(j0 + wear) before each control period (:class:`WearSync`, shared with the
batch). The dead zone is thus piecewise constant over a control period T while the integral is not:
the edge lags the wear by at most one period's growth, k_w*|C|*|w|*T (docs/plant.md bounds it).

Sign conventions (output shaft):
  ``friction_true`` = F of eq (1)/(2): the friction torque the physics applied, positive when it
      opposes positive motion (sum of the frictionloss constraint force, the joint damper and the
      Stribeck term, negated);
  ``torque_transmitted`` = C of eq (3): minus the backlash limit force on the slack joint, so that
      outside the dead zone C = K*(dtheta - j0*sign(dtheta)) and -C accelerates the load.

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

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from ..config.sections import FaultConfig, Scenario
from . import drives, mjlog
from . import native as passive
from .builder import BuiltModel
from .faults import FaultSchedule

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


class WearSync:
    """Per-control-period hook of gear wear: the slack joint's range follows j0 + the wear integral.

    One instance per model (the models of a batch are per simulation). :meth:`half_width` is the
    half-width [rad] the next control period runs with; it writes it into the model's range.
    """

    __slots__ = ("j0", "range", "last")

    def __init__(self, model: mujoco.MjModel, half_width: float) -> None:
        self.j0 = half_width
        self.range = model.jnt_range[model.joint("slack").id]   # a live view of the model's row
        self.range[0] = -half_width
        self.range[1] = half_width
        self.last = half_width

    def half_width(self, wear: float) -> float:
        """Set the range to +-(j0 + ``wear``) ([rad], from ``userdata``); return the half-width."""
        hw = self.j0 + wear
        if hw != self.last:      # out of contact the play does not grow: nothing to write
            self.range[0] = -hw
            self.range[1] = hw
            self.last = hw
        return hw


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


mjlog.install()   # MuJoCo's warnings into the runs' reasons, never into MUJOCO_LOG.TXT in the working directory

#: most of MuJoCo's own warning texts quoted in a divergence reason
MAX_QUOTED_WARNINGS = 3


def _warning_text(counts: Any, infos: Any = None, messages: Sequence[str] = ()) -> str:
    """'mjWARN_BADQACC x1 (info 0)' for each warning counted, then MuJoCo's own text of them (distinct,
    at most :data:`MAX_QUOTED_WARNINGS`), e.g. '...: MuJoCo: Nan, Inf or huge value in QACC at DOF 0. ...'."""
    out = []
    for i in range(len(counts)):
        if counts[i]:
            info = f" (info {int(infos[i])})" if infos is not None else ""
            out.append(f"{mujoco.mjtWarning(i).name} x{int(counts[i])}{info}")
    text = ", ".join(out)
    if counts[int(mujoco.mjtWarning.mjWARN_BADCTRL)]:
        text += (f" (a motor control NaN, inf or above mjMAXVAL = {mujoco.mjMAXVAL:g}: the controller's command "
                 "overflowed, or the drive's limit is beyond MuJoCo's range)")
    distinct = list(dict.fromkeys(messages))
    if distinct:
        more = f" (+{len(distinct) - MAX_QUOTED_WARNINGS} more)" if len(distinct) > MAX_QUOTED_WARNINGS else ""
        text += ": MuJoCo: " + " | ".join(distinct[:MAX_QUOTED_WARNINGS]) + more
    return text


class Plant:
    """One MjData stepped a control period at a time; angles [rad], velocities [rad/s], torques [N*m] output side.

    The loop's calls ``read``/``step``/``warned`` (see :class:`Physics`) return Python floats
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
        mo = sc.plant.motors
        self.drive = mo.drive
        #: the dcmotor windings have an inductance (their current is an activation, the last of each motor's)
        self._inductive = mo.is_dcmotor and (mo.inductance or 0.0) > 0.0
        # the controller's conversion of its torque into the drive inputs, with NOMINAL constants
        # (sc.nominal.motors: what the controller's designer believes): u / divisor per motor
        nm = sc.nominal.motors
        self.divisor = drives.drive_divisor(mo.drive, mo.count, self.gear, nm.resistance, nm.torque_constant)
        consts = built.constants if built.constants is not None else drives.motor_constants(mo)
        self.constants = consts
        #: per-motor factor from the drive input to the actuator's ctrl (current drive: the set point
        #: I* times the motor's true Kt; a weak fault scales it); None = all ones
        self._scale: np.ndarray | None = consts.kt.copy() if mo.drive == "current" else None
        #: each motor's torque constant now [N*m/A] (weak faults scale it)
        self.kt_now = consts.kt.copy()
        self._fault_log: list[tuple[int, int, str, float]] = []   # (step, motor index, kind, factor)
        self._pristine = (self.m.opt.disableactuator, self.m.actuator_gainprm.copy(),
                          self.m.actuator_forcerange.copy(), self.m.actuator_ctrlrange.copy())
        self.reset_faults()
        # per-step record of the drive (dcmotor drives): first-substep actuator forces and the ctrl set
        self._rec_drive = mo.is_dcmotor
        self.supply_voltage = mo.supply_voltage if mo.supply_voltage is not None else 0.0
        self.current_limit = mo.current_limit if mo.current_limit is not None else 0.0
        self._nact = int(self.m.nactuator)
        self._rows = sc.sim.n_control
        self._frc = np.zeros((self._rows, self._nact) if self._rec_drive else (0, 0))
        self._ctl = np.zeros((self._rows, self.n_motors) if self._rec_drive else (0, 0))
        # the voltage drive's current limit: the terminal voltage of each motor in the recorded substep
        # (native chopper: userdata slot chopper_slot + CHOPPER_SLOTS*j + CHOPPER_RECORDED)
        self._chop = (np.arange(self.n_motors) * passive.CHOPPER_SLOTS + built.chopper_slot + passive.CHOPPER_RECORDED
                      if built.chopper_slot >= 0 else None)
        self._k = 0
        self._ud_motor = slice(passive.NUSERDATA, passive.NUSERDATA + self._nact)
        self._ctl_src = self._motor_slice if self._motor_slice is not None else self._motor_ids
        self._ud = self.d.userdata
        # forces computed at the start of the last control period (state at t_k), for advance()
        self.friction_true = 0.0
        self.torque_transmitted = 0.0
        self.u_applied = 0.0
        # gear wear: the dead zone of the next control period (half_width_true, a trace of the plant's own)
        self.half_width = sc.plant.backlash.half_width
        self._wear = WearSync(self.m, self.half_width) if sc.plant.backlash.wear_rate > 0 else None
        self.FORCES = self.forces_for(sc)
        self.faults = FaultSchedule(sc.plant.faults, sc.sim.control_period, sc.sim.n_control)
        self._warn = self.d.warning.number           # a live view of the warning counters
        self._clean = self._warn.tobytes()
        self.reason = ""
        mjlog.take()   # texts of warnings raised before this plant existed are not its own
        self._compile_warnings = built.compile_warnings
        # the per-step calls as closures over prebound locals: fewer instructions per control step
        # than methods looking their attributes up (measured with callgrind: docs/speed.md)
        for name in ("read", "step", "warned"):
            if getattr(type(self), name) is not getattr(Plant, name):
                raise TypeError(f"{type(self).__name__}.{name}: override Plant._bind, which builds the per-step functions")
        self.read, self.step, self.warned = self._bind()  # type: ignore[method-assign, assignment]

    def _bind(self) -> tuple[Callable[[], tuple[float, float, float, float]], Callable[[float], tuple[float, ...]],
                             Callable[[], bool]]:
        """(read, step, warned) of this MjData as closures; a subclass changing what a control step
        does (e.g. to record or inject something) overrides this and wraps them."""
        m, d, substeps = self.m, self.d, self.substeps
        qpos_item, qvel_item, ud = d.qpos.item, d.qvel.item, self._ud
        ud_item = ud.item
        qr, ir, qs, isl = self.qr, self.ir, self.qs, self.isl
        mj_step = mujoco.mj_step
        warn_bytes, clean = self._warn.tobytes, self._clean

        def read() -> tuple[float, float, float, float]:
            return qpos_item(qr), qvel_item(ir), qpos_item(qs), qvel_item(isl)

        def warned() -> bool:
            return warn_bytes() != clean

        plain = (self._scale is None and self._all_motors and not self._rec_drive and self._wear is None
                 and self.faults.next_step >= self._rows
                 and type(self).advance is Plant.advance and type(self).set_command is Plant.set_command)
        if plain:   # torque drive, no fault scheduled: the period in a few prebound calls
            fill, divisor = self._ctrl.fill, self.divisor

            def step(u_output: float) -> tuple[float, ...]:
                fill(u_output / divisor)
                ud[0] = 1.0      # the sensor callback records the first substep's forces into userdata
                mj_step(m, d, substeps)
                return ud_item(4), applied_friction(ud_item(1), ud_item(2)), -ud_item(3)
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
        self.reason = _warning_text(self._warn, self.d.warning.lastinfo, [*self._compile_warnings, *mjlog.take()])
        return False

    @classmethod
    def forces_for(cls, sc: Scenario) -> tuple[str, ...]:
        """What ``step`` returns for scenario ``sc``: :data:`FORCES`, then the plant's own traces
        (``half_width_true`` with gear wear)."""
        return FORCES + (("half_width_true",) if sc.plant.backlash.wear_rate > 0 else ())

    # ---------------------------------------------------------------- commands
    def set_command(self, u_output: float) -> None:
        """Split an output-shaft torque [N*m] evenly over the motors through the drive's nominal
        conversion (:func:`actuator_bench.plant.drives.drive_divisor`: motor torque, current set point or
        terminal voltage per motor)."""
        per_motor = u_output / self.divisor
        if self._uniform is not None:      # every motor's factor alike (current drive, no spread/fault)
            self._ctrl[self._ctl_src] = per_motor * self._uniform
        elif self._scale is not None:
            per = per_motor * self._scale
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

    # ---------------------------------------------------------------- faults
    def reset_faults(self) -> None:
        """Put the model's fault-switched values back as built (shorted windings disabled)."""
        m = self.m
        m.opt.disableactuator = self._pristine[0]
        m.actuator_gainprm[:] = self._pristine[1]
        m.actuator_forcerange[:] = self._pristine[2]
        m.actuator_ctrlrange[:] = self._pristine[3]
        cst = self.constants
        self._scale = cst.kt.copy() if self.drive == "current" else None
        self._set_uniform()
        self.kt_now = cst.kt.copy()
        self._fault_log = []

    def _set_uniform(self) -> None:
        s = self._scale
        self._uniform: float | None = float(s[0]) if s is not None and bool(np.all(s == s[0])) else None

    def apply_fault(self, fault: FaultConfig, step: int) -> None:
        """Start a motor fault now, before the physics of control step ``step`` (never told to the controller).

        ``open``: the motor's actuator (and its shorted winding) disabled, no torque, no winding
        current; ``short``: the motor's actuator disabled and its passive shorted winding (terminal
        voltage 0) enabled, so it brakes by its back-EMF, starting from the winding's state (current,
        temperature) at the fault; ``weak``: Kt and Ke x value (the dcmotor's K, its torque saturation,
        the current drive's set-point range and factor; the torque drive's command and limit).
        """
        assert fault.motor is not None
        j = fault.motor - 1
        m = self.m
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
            self._fault_log.append((step, j, "open", 0.0))
        elif fault.kind == "short":
            assert short is not None
            m.opt.disableactuator |= 1 << group
            m.opt.disableactuator &= ~(1 << short[1])
            # the shorted winding is the same winding: its state (current through the inductance,
            # temperature rise) carries over, so the current decays from the drive's instead of jumping to 0
            n, src, dst = int(m.actuator_actnum[aid]), int(m.actuator_actadr[aid]), int(m.actuator_actadr[short[0]])
            if n > 0 and int(m.actuator_actnum[short[0]]) == n:
                self.d.act[dst:dst + n] = self.d.act[src:src + n]
            self._fault_log.append((step, j, "short", 0.0))
        elif fault.kind == "weak":
            v = float(fault.value) if fault.value is not None else 1.0
            self.kt_now[j] *= v
            if self.drive == "torque":
                m.actuator_ctrlrange[aid] *= v
                if self._scale is None:
                    self._scale = np.ones(self.n_motors)
                self._scale[j] *= v
            else:
                for a in (aid,) + ((short[0],) if short is not None else ()):
                    m.actuator_gainprm[a, 1] *= v      # the dcmotor's K (= Ke of the equivalent circuit)
                    m.actuator_forcerange[a] *= v      # Kt * current limit
                if self.drive == "current":
                    m.actuator_ctrlrange[aid] *= v     # set point range Kt * I_limit
                    assert self._scale is not None
                    self._scale[j] *= v
            self._set_uniform()
            self._fault_log.append((step, j, "weak", v))
        else:
            raise ValueError(f"not a motor fault: {fault.kind!r}")

    # ---------------------------------------------------------------- stepping
    def advance(self) -> tuple[float, float, float]:
        """One control period: ``substeps`` physics steps in one ``mj_step`` call (the Stribeck term is
        the native passive callback, :mod:`actuator_bench.plant.native`); returns and keeps
        (``u_applied``, ``friction_true``, ``torque_transmitted``).

        The forces recorded are those of the first substep, which MuJoCo computed from the state at
        the start of the period; the sensor callback copies them into ``userdata`` when the flag is set.
        """
        ud = self._ud
        if self._wear is not None:
            self.half_width = self._wear.half_width(passive.wear_completed(ud, self.d.time))
        ud[0] = 1.0
        mujoco.mj_step(self.m, self.d, self.substeps)
        self.friction_true = applied_friction(ud.item(1), ud.item(2))
        self.torque_transmitted = -ud.item(3)
        self.u_applied = ud.item(4)
        if self._rec_drive and self._k < self._rows:
            k = self._k
            self._frc[k] = ud[self._ud_motor]
            self._ctl[k] = self._ctrl[self._ctl_src] if self._chop is None else ud[self._chop]
            self._k = k + 1
        return self.u_applied, self.friction_true, self.torque_transmitted

    def drive_traces(self, rows: int, omega_reducer: np.ndarray) -> dict[str, np.ndarray]:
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
        ``motor_current`` [A]: the sum over motors. ``omega_reducer`` [rad/s]: the output speed at t_k.
        """
        if not self._rec_drive or rows == 0:
            return {}
        rows = min(rows, self._k)
        frc = self._frc[:rows]                         # (rows, nactuator)
        ctl = self._ctl[:rows]                         # (rows, count)
        n = self.n_motors
        cst = self.constants
        kt = np.repeat(cst.kt[None, :], rows, axis=0)
        shorted = np.zeros((rows, n), dtype=bool)
        opened = np.zeros((rows, n), dtype=bool)
        for step, j, kind, v in self._fault_log:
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
        return _warning_text(self._warn, self.d.warning.lastinfo)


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
        self.qs = int(m0.jnt_qposadr[m0.joint("slack").id])
        self.ir, self.isl = builts[0].dof_reducer, builts[0].dof_slack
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
        return ud[:, 4].copy(), applied_friction(ud[:, 1], ud[:, 2]), -ud[:, 3]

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
            self.reasons[int(j)] = _warning_text(self._warn[j, :, 1], None, quoted)
        self.alive &= ~newly
        self._clean = self._warn.tobytes()
        self._ids = np.flatnonzero(self.alive)
        return bool(self.alive.any())
