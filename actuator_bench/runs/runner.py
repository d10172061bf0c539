"""The control-step loop, written once for one run, a batch of runs and the Gymnasium environment.

Per control step k (time t_k = k * control_period), :func:`control_steps`:

1. reads the true state at t_k from the physics backend (:class:`~actuator_bench.plant.stepper.Plant` for
   one run, :class:`~actuator_bench.plant.stepper.BatchPlant` for a batch);
2. the sensors turn the true angles into a :class:`~actuator_bench.control.sensors.Measurement`;
3. the output-shaft torque command for [t_k, t_k+1) comes from the controller given the measurement
   (and the reference at t_k) (:func:`step_loop`, the loop of ``run`` and of a batch), or is sent in
   by an agent handed the measurement (:class:`actuator_bench.env.ActuatorEnv`, one period per ``step``);
4. the backend splits it over the motors (clipped at each motor's limit) and advances one control
   period in one call; the forces of its first substep (applied torque, friction, transmitted
   torque) are the ones computed from the state at t_k;
5. the row (truth, measurement, command, forces, the controller's signals) is staged for the
   :class:`~actuator_bench.runs.recorder.Recorder`, which derives the other traces and stores them a
   block at a time.

:func:`control_steps` is these steps, written once: a generator that calls the controller, or
yields the measurement of step 2 and is sent the command of step 3, so the steps are one piece of
code whoever computes the command. The same lines run
on Python floats (one run: ``Plant`` reads floats, the laws run on :data:`~actuator_bench.control.ops.FLOAT`)
and on (nsim,) arrays (a batch: the laws on :data:`~actuator_bench.control.ops.ARRAY`), bit-identically
element-wise. The float path is the single run's speed: the same run on (1,) arrays is several
times slower (measured: docs/speed.md).

A MuJoCo warning (MuJoCo resets the state on NaN/inf) stops a run with
:class:`~actuator_bench.errors.SimulationDiverged`; a stop request (:mod:`actuator_bench.runs.stop`: SIGINT,
SIGTERM) stops it after the current control step; a plug-in controller that fails inside ``update``
or ``signals`` (:class:`~actuator_bench.control.plugins.PluginError`) stops it before the step it failed in
(``RunResult.error``, status ``controller_error``). The rows recorded before any of these are kept;
every trace has the same length.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> res = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.1"]))
>>> res.traces["time"].shape, res.diverged is None, res.metrics["status"]
((100,), True, 'ok')
"""

from __future__ import annotations

import os
import time as _time
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from ..config.context import make_controller
from ..config.scenario import Scenario
from ..config.validation import MAX_CONTROL_STEPS
from ..control.base import Controller, ControllerContext
from ..control.plugins import PluginError
from ..control.reference import Reference, reference_arrays
from ..control.sensors import Measurement, SensorBank
from ..errors import ScenarioError, SimulationDiverged
from ..judge.metrics import METRIC_TRACES, run_metrics
from ..outputs.files import human_bytes
from ..plant import native as passive
from ..plant.builder import BuiltModel, build_model
from ..plant.faults import FaultSchedule
from ..plant.stepper import Physics, Plant
from .recorder import MEASURED, TRACE_COLUMNS, Block, MemoryStore, Recorder, TraceStore, derive_traces, trace_names
from .stop import StopRequest

__all__ = ["TRACE_COLUMNS", "RunResult", "RunObserver", "RunPlan", "plan_run", "run_plan", "run_scenario",
           "control_steps", "step_loop", "LoopEnd", "PreparedRun", "Timeline", "make_controllers",
           "check_signal_names", "RESERVED_TRACES", "MAX_CONTROL_STEPS"]


ProgressFn = Callable[[int, int], None]
#: a controller handed over in Python: called with the scenario's controller context (a plug-in)
ControllerFactory = Callable[[ControllerContext], Any]

#: trace names a controller's signals may not take: the bench's own traces (``motor_*`` too: the
#: per-motor traces of the dcmotor drives)
RESERVED_TRACES: frozenset[str] = frozenset(TRACE_COLUMNS + ("w_true", "fault_active", "half_width_true"))


def check_signal_names(kind: str, names: Sequence[str]) -> None:
    """Refuse a controller signal named like one of the bench's traces (:class:`PluginError` naming ``kind``)."""
    for name in names:
        if name in RESERVED_TRACES or name.startswith("motor_"):
            raise PluginError(kind, f"signal name {name!r} is one of the bench's own traces (not allowed: "
                                    f"{', '.join(sorted(RESERVED_TRACES))}, motor_*)")


def make_controllers(scenarios: Sequence[Scenario], factory: ControllerFactory | None = None) -> list[Controller]:
    """The controllers of ``scenarios``, their signal names checked (:func:`check_signal_names`): the
    one place the loop builds controllers (one run or a batch). ``factory``: a controller handed over
    in Python, built instead of ``controller.kind``'s (:func:`actuator_bench.config.context.make_controller`)."""
    out = []
    for sc in scenarios:
        law = make_controller(sc, factory)
        check_signal_names(sc.controller.kind, law.SIGNAL_NAMES)
        out.append(law)
    return out


class Timeline:
    """The control instants t_k = k*T [s] and the reference at them, one block of steps at a time.

    One reference (one run: the per-step values are Python floats) or one per simulation (a batch:
    (nb, nsim) arrays). Evaluated per block, so memory does not grow with the duration; the values
    are those of evaluating the whole run at once (elementwise numpy functions).
    """

    def __init__(self, refs: Sequence[Reference], control_period: float, n: int, batch: bool) -> None:
        self.refs = list(refs)
        self.T = control_period
        self.n = n
        self.batch = batch

    def block(self, first: int, nb: int) -> tuple[Block, tuple[Any, Any, Any, Any]]:
        """The :class:`~actuator_bench.runs.recorder.Block` of steps ``first .. first+nb-1`` and the per-step
        sequences (t, theta_d, omega_d, alpha_d) the loop indexes."""
        t = np.arange(first, first + nb) * self.T
        if not self.batch:
            th, om, al = reference_arrays(self.refs[0], t)
            return Block(first, nb, t, th, om, al), (t.tolist(), th.tolist(), om.tolist(), al.tolist())
        per = [reference_arrays(r, t) for r in self.refs]
        th, om, al = (np.stack([p[i] for p in per], axis=1) for i in range(3))
        return Block(first, nb, t[:, None], th, om, al), (t.tolist(), th, om, al)


class LoopEnd(NamedTuple):
    """How the control steps ended: control steps recorded; why they ended early (None, ``"diverged"``,
    ``"interrupted"`` or ``"controller_error"``); the controller's :class:`PluginError` (else None)."""

    steps: int
    ending: str | None
    error: PluginError | None = None


def control_steps(plant: Physics, sensors: SensorBank, gear: Any, timeline: Timeline, rec: Recorder,
                  stop: StopRequest, signals: Callable[[], tuple[Any, ...]], update: Callable[[Measurement], Any] | None,
                  progress: ProgressFn | None = None, final_sample: bool = False) -> Generator[Measurement, Any, LoopEnd]:
    """The control steps of ``timeline`` (module docstring) as a generator; it returns a :class:`LoopEnd`.

    The command [N*m, output shaft] for [t_k, t_k+1) is ``update(measurement at t_k)`` (a controller:
    the generator then never yields, :func:`step_loop` runs it to its end in one ``next``), or, with
    ``update`` None, sent in: the generator yields the measurement at t_k and is sent the command
    (the Gymnasium environment, one control period per ``send``).

    ``gear`` [-]: motor angle = gear * reducer angle (a float, or (nsim,) array). ``signals()``: the
    controller's signals after its command (``()`` for none). Rows staged for ``rec`` are
    ``plant.STATE + MEASURED + ("u_command",) + plant.FORCES + signals()``. A :class:`PluginError`
    raised by ``update`` or ``signals`` (a plug-in failed on that measurement) ends the steps there,
    keeping the rows before. ``final_sample`` (commands sent in): after the last step the sensors
    measure once more, at t_n, and that measurement is yielded too (what is sent back is ignored):
    it is never recorded, and the first n samples are those of the run without it (the noise is one
    stream, drawn a block at a time).

    The yielded :class:`~actuator_bench.control.sensors.Measurement` is the sensors' own record, updated in
    place at every step.
    """
    if final_sample and update is not None:
        raise ValueError("control_steps: final_sample is for commands sent in (update=None)")
    read, step, warned = plant.read, plant.step, plant.warned
    sample = sensors.sample
    push = rec.stage.append
    n = timeline.n
    n_sense = n + 1 if final_sample else n
    first = j = 0
    blk = Block(0, 0)
    end = LoopEnd(n, None)
    try:
        for first in range(0, n_sense, rec.block):
            nb = min(rec.block, n_sense - first)
            blk, (t, th_ref, om_ref, al_ref) = timeline.block(first, nb)
            sensors.draw(nb)
            last = n - first        # the block index of the final sample (>= nb: not in this block)
            for j in range(nb):
                th_r, om_r, dth, dom = read()
                meas = sample(j, t[j], th_r + dth, gear * th_r)
                meas.theta_ref = th_ref[j]
                meas.omega_ref = om_ref[j]
                meas.alpha_ref = al_ref[j]
                u = update(meas) if update is not None else (yield meas)
                if j == last:
                    break
                forces = step(u)
                if warned() and not plant.on_warning(first + j):
                    end = LoopEnd(first + j, "diverged")
                    break
                push((th_r, om_r, dth, dom, meas.theta_load, meas.theta_motor, meas.omega_load, u) + forces + signals())
                if stop.requested:
                    end = LoopEnd(first + j + 1, "interrupted")
                    break
            rec.flush(blk)
            if end.ending is not None:
                break
            if progress is not None:
                progress(min(first + nb, n), n)
    except PluginError as exc:      # the controller failed at control step first + j: nothing of it is kept
        rec.flush(blk)
        end = LoopEnd(first + j, "controller_error", exc)
    passive.verify()   # the callbacks were the plant's throughout (nothing replaced them meanwhile)
    return end


def step_loop(plant: Physics, sensors: SensorBank, law: Controller, gear: Any, timeline: Timeline,
              rec: Recorder, stop: StopRequest, progress: ProgressFn | None = None) -> LoopEnd:
    """Run the control steps of ``timeline`` with the controller ``law`` computing each command
    (:func:`control_steps`; the loop of ``run`` and of a batch)."""
    steps = control_steps(plant, sensors, gear, timeline, rec, stop, law.signal_values, law.update, progress)
    try:
        next(steps)          # with a controller the steps never yield: they run to their end here
    except StopIteration as end:
        return end.value
    raise RuntimeError("control_steps yielded although a controller computes the commands")  # pragma: no cover


def recorded_columns(plant_cls: Any, law: Controller | None, sc: Scenario | None = None) -> tuple[str, ...]:
    """The columns of a row staged by :func:`control_steps` for this backend class (and scenario: a
    backend may report more for some plants, ``forces_for``) and controller (None: commands from
    outside, no signals)."""
    forces = plant_cls.forces_for(sc) if sc is not None and hasattr(plant_cls, "forces_for") else plant_cls.FORCES
    signals = tuple(law.SIGNAL_NAMES) if law is not None else ()
    return tuple(plant_cls.STATE) + MEASURED + ("u_command",) + tuple(forces) + signals


@dataclass
class RunResult:
    """What a run produced: traces (one row per recorded control period), metrics, and how it ended
    (``diverged``, ``interrupted``, or ``error``: the failure of a plug-in controller that stopped it).

    ``traces`` maps each trace name to an array, or (a run streamed to disk) to a lazy column that
    slices like one (``x[a:b]``, ``np.asarray(x)``).
    """

    scenario: Scenario
    traces: Mapping[str, Any]
    metrics: dict[str, Any]
    diverged: SimulationDiverged | None = None
    built: BuiltModel | None = field(default=None, repr=False)
    interrupted: StopRequest | None = None
    error: PluginError | None = None


class RunObserver(Protocol):
    """Something that watches a run as it goes (a live sink such as rerun).

    ``start`` is called once before the first step, ``chunk`` with every ``chunk_steps`` recorded
    rows exactly (the last chunk may be shorter): a read-only (rows, columns) array (columns in
    ``columns`` order) and the index of its first row; ``finish`` once at the end with the final
    traces (also after a divergence or an interruption).
    """

    def start(self, scenario: Scenario, built: BuiltModel, columns: tuple[str, ...], n_samples: int) -> None: ...

    def chunk(self, rows: np.ndarray, first_row: int) -> None: ...

    def finish(self, traces: Mapping[str, Any], metrics: dict[str, Any]) -> None: ...


@dataclass
class RunPlan:
    """A run about to happen: its scenario, its (fresh) controller and the shape of its record.

    Built by :func:`plan_run` before anything is simulated, so that the size of the record can be
    checked (and the output directory prepared) first. ``controller`` None: the commands come from
    outside (the Gymnasium environment), there are no controller signals.
    """

    scenario: Scenario
    controller: Controller | None
    columns: tuple[str, ...]      # the recorded columns of a row
    traces: tuple[str, ...]       # the trace columns stored
    steps: int                    # control steps
    rows: int                     # stored rows (every record.every-th control step)

    @property
    def every(self) -> int:
        return self.scenario.record.every

    @property
    def record_bytes(self) -> int:
        """Bytes of the stored traces (float64), plus the full-rate metric columns when decimated."""
        size = self.rows * len(self.traces) * 8
        if self.every > 1:
            size += self.steps * len(self.metric_columns) * 8
        return size

    @property
    def metric_columns(self) -> tuple[str, ...]:
        return tuple(c for c in self.traces if c in METRIC_TRACES)


def plan_run(sc: Scenario, plant_cls: Any = Plant, controller: ControllerFactory | None = None, *,
             external: bool = False) -> RunPlan:
    """Build the controller of ``sc`` and lay out its record; refuses an absurd duration (ScenarioError).

    ``controller``: a factory built instead of ``controller.kind``'s (a controller handed over in
    Python); ``external=True``: no controller, the commands come from outside (the environment).
    A plug-in that cannot be built raises :class:`PluginError`.
    """
    steps = sc.sim.n_control
    if steps > MAX_CONTROL_STEPS:
        raise ScenarioError("sim.duration", sc.sim.duration,
                            f"at most {MAX_CONTROL_STEPS * sc.sim.control_period:g} s ({MAX_CONTROL_STEPS:.0e} control steps "
                            f"of {sc.sim.control_period:g} s)")
    law = None if external else make_controllers([sc], controller)[0]
    cols = recorded_columns(plant_cls, law, sc)
    every = sc.record.every
    return RunPlan(sc, law, cols, trace_names(cols), steps, -(-steps // every))


def available_memory() -> int:
    """Bytes of memory available to a new allocation (``MemAvailable`` of /proc/meminfo, else free pages)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 1 << 62


def check_memory(plan: RunPlan) -> None:
    """Refuse (ScenarioError naming sim.duration) a record kept in memory that would not fit."""
    need, avail = plan.record_bytes, available_memory()
    if need > 0.8 * avail:
        sc = plan.scenario
        raise ScenarioError("sim.duration", sc.sim.duration,
                            f"a record that fits in memory: {plan.rows} rows x {len(plan.traces)} traces = {human_bytes(need)}, "
                            f"{human_bytes(avail)} available; shorten it, set record.every, or write to disk "
                            "(actuator-bench run streams the traces to DIR)")


class PreparedRun:
    """One planned run built and ready to step: model, plant, sensors (with the scheduled encoder
    faults), reference, recorder and stores; :meth:`steps` gives its control steps
    (:func:`control_steps`), :meth:`result` judges what they recorded.

    :func:`run_plan` drives the steps with the plan's controller (:func:`step_loop`); the Gymnasium
    environment (:mod:`actuator_bench.env`) sends an agent's commands, one control period per
    ``step``. Arguments as :func:`run_plan`.
    """

    def __init__(self, plan: RunPlan, *, store: TraceStore | None = None, metric_store: TraceStore | None = None,
                 plant_factory: Callable[[BuiltModel, Scenario], Plant] = Plant, observers: Sequence[RunObserver] = (),
                 chunk_steps: int = 1000, stop: StopRequest | None = None) -> None:
        sc = plan.scenario
        self.plan = plan
        if store is None:
            check_memory(plan)
            store = MemoryStore(plan.rows)
        every = plan.every
        if every > 1 and metric_store is None:
            metric_store = MemoryStore(plan.steps, plan.metric_columns)
        self.store, self.metric_store = store, metric_store
        self.stop = stop if stop is not None else StopRequest()
        self.built = built = build_model(sc)
        self.plant = plant_factory(built, sc)
        T = sc.sim.control_period
        self.gear = gear = sc.plant.gear_ratio
        K = sc.plant.backlash.stiffness
        store.open(plan.traces, plan.rows)
        if metric_store is not None:
            metric_store.open(plan.metric_columns, plan.steps)
        self.rec = Recorder(plan.columns, store, derive=lambda cols, blk: derive_traces(cols, blk, gear, K), every=every,
                            metric_store=metric_store, observers=observers, chunk_rows=chunk_steps)
        self.observers = list(observers)
        for obs in observers:
            obs.start(sc, built, plan.traces, plan.rows)
        self.faults = faults = FaultSchedule(sc.plant.faults, T, plan.steps)
        self.sensors = SensorBank(sc.sensors, T, sc.sim.seed,
                                  {s: faults.sensor_events(s) for s in ("load", "motor")} if sc.plant.faults else None)
        self.timeline = Timeline([sc.reference], T, plan.steps, batch=False)

    def steps(self, signals: Callable[[], tuple[Any, ...]], update: Callable[[Measurement], Any] | None = None,
              progress: ProgressFn | None = None, final_sample: bool = False) -> Generator[Measurement, Any, LoopEnd]:
        """The run's control steps (:func:`control_steps`; ``update`` None: the commands are sent in)."""
        return control_steps(self.plant, self.sensors, self.gear, self.timeline, self.rec, self.stop, signals,
                             update, progress, final_sample)

    def result(self, end: LoopEnd, wall: float, progress: ProgressFn | None = None) -> RunResult:
        """The traces the steps recorded (with those known only at the end), their metrics and
        verdict; ``wall``: the steps' wall time [s]."""
        plan, sc, plant, store, metric_store = self.plan, self.plan.scenario, self.plant, self.store, self.metric_store
        T, every = sc.sim.control_period, plan.every
        steps, ending = end.steps, end.ending
        self.rec.finish()
        if progress is not None:
            progress(steps, plan.steps)
        # traces known only once the run is over (full rate, then kept like the others)
        late: dict[str, np.ndarray] = {}
        if getattr(plant, "_rec_drive", False):
            omega = np.asarray((metric_store or store).traces()["omega_reducer"])
            late.update(plant.drive_traces(steps, omega))       # per-motor traces (dcmotor drives)
        if sc.plant.faults:
            late["fault_active"] = self.faults.active_mask(steps)    # bit i: plant.faults[i] active
        if late:
            store.add_columns({c: v[::every] for c, v in late.items()})
        diverged = SimulationDiverged(steps * T, steps, plant.reason) if ending == "diverged" else None
        error = end.error if ending == "controller_error" else None
        scored = (metric_store or store).traces()
        metrics: dict[str, Any] = run_metrics(
            scored, sc, steps, None if diverged is None else (diverged.time, diverged.step, diverged.reason),
            interrupted=(steps * T, steps, self.stop.signal_name) if ending == "interrupted" else None,
            controller_error=None if error is None else (steps * T, steps, error.expected))
        metrics.update({
            "wall_time_s": wall,
            "realtime_factor": (steps * T) / wall if wall > 0 else float("inf"),
            "backlash_stiffness_measured": self.built.backlash_stiffness_measured if self.built.dof_slack >= 0 else None,
        })
        if every > 1:
            metrics["record_every"] = every
        traces = store.traces()
        for obs in self.observers:
            obs.finish(traces, metrics)
        return RunResult(sc, traces, metrics, diverged, self.built, self.stop if ending == "interrupted" else None, error)


def run_plan(plan: RunPlan, *, store: TraceStore | None = None, metric_store: TraceStore | None = None,
             progress: ProgressFn | None = None, plant_factory: Callable[[BuiltModel, Scenario], Plant] = Plant,
             observers: Sequence[RunObserver] = (), chunk_steps: int = 1000,
             stop: StopRequest | None = None) -> RunResult:
    """Simulate a planned run. ``store`` (default: in memory, refused if it would not fit) gets the
    traces, ``metric_store`` the full-rate metric columns when ``record.every`` > 1 (default: in memory);
    ``progress(done, total)`` is called every block of control steps; each of ``observers`` gets the
    new rows in chunks of exactly ``chunk_steps`` recorded rows (see :class:`RunObserver`); ``stop``,
    once requested, ends the run after the current control step (status ``interrupted``)."""
    if plan.controller is None:
        raise ValueError("run_plan: the plan has no controller (plan_run(..., external=True) is for the environment)")
    run = PreparedRun(plan, store=store, metric_store=metric_store, plant_factory=plant_factory, observers=observers,
                      chunk_steps=chunk_steps, stop=stop)
    wall0 = _time.perf_counter()
    end = step_loop(run.plant, run.sensors, plan.controller, run.gear, run.timeline, run.rec, run.stop, progress)
    wall = _time.perf_counter() - wall0
    return run.result(end, wall, progress)


def run_scenario(sc: Scenario, progress: ProgressFn | None = None,
                 plant_factory: Callable[[BuiltModel, Scenario], Plant] = Plant,
                 observers: Sequence[RunObserver] = (), chunk_steps: int = 1000,
                 stop: StopRequest | None = None, store: TraceStore | None = None,
                 controller: ControllerFactory | None = None) -> RunResult:
    """Simulate scenario ``sc`` (:func:`plan_run` then :func:`run_plan`; traces in memory unless ``store``).

    ``controller``, if given, is a factory called with the scenario's controller context instead of
    ``controller.kind``'s (a plug-in handed over in Python; see
    :func:`actuator_bench.config.context.make_controller`).
    """
    return run_plan(plan_run(sc, controller=controller), store=store, progress=progress, plant_factory=plant_factory,
                    observers=observers, chunk_steps=chunk_steps, stop=stop)
