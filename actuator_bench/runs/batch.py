"""Many runs at once on ``mujoco.batch``: the single run's control-step loop on (nsim,) arrays.

Scenarios that share a model structure and a time base run together as one
``mujoco.batch.Batch`` (:class:`~actuator_bench.plant.batch.BatchPlant`: one compiled, K-calibrated
MjModel per simulation via ``set_models``). Each batch runs :func:`actuator_bench.runs.runner.step_loop`,
the loop of a single run, with every scalar an ``(nsim,)`` array: the encoders (one
:class:`~actuator_bench.control.sensors.SensorBank` for all), the controllers (the simulations of each
controller kind stacked into one vectorised controller, :func:`actuator_bench.control.base.stack`),
the torque split and the forces of the first substep. MuJoCo's batch is bit-identical to a loop
over ``MjData``; the laws are one implementation for floats and arrays with the same operations
in the same order; so each variant's traces, and hence its metrics, are the same bits as ``run``
of that variant alone (tested).

Only the traces the metrics need are kept (:data:`METRIC_TRACES`), as (n_samples, nsim) arrays.
A simulation that raises a MuJoCo warning stops there (status ``diverged``); the others go on. A
stop request ends every simulation after the current control step (status ``interrupted``).

A plug-in controller (:mod:`actuator_bench.control.plugins`) has no array form: its scenarios run one at a
time through :func:`actuator_bench.runs.runner.run_scenario`, so their metrics are those of ``run``.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> scs = [load_scenario("paper_simulation", ["sim.duration=0.2", f"controller.kp={kp}"]) for kp in (5, 10)]
>>> [r.metrics["status"] for r in run_batch(scs)]
['ok', 'ok']
"""

from __future__ import annotations

import os
import time as _time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config.scenario import Scenario
from ..control.base import Controller, stack
from ..control.registry import REGISTRY, kind_of
from ..control.sensors import Measurement, SensorBank
from ..errors import ScenarioError
from ..judge.metrics import DETERMINISTIC_METRICS, METRIC_TRACES, run_metrics
from ..plant.batch import BatchPlant
from ..plant.builder import build_model
from .recorder import Block, MemoryStore, Recorder, derive_traces
from .runner import Timeline, make_controllers, recorded_columns, run_scenario, step_loop
from .stop import StopRequest

__all__ = ["run_batch", "BatchRunResult", "group_key", "KindSplit", "batch_controller", "METRIC_TRACES",
           "DETERMINISTIC_METRICS"]

#: control steps per block of a batch: (rows, columns, nsim) staged values stay a few MB
BATCH_BLOCK_ROWS = 512


@dataclass
class BatchRunResult:
    """One simulation of a batch: its scenario, metrics (status ``ok``/``diverged``/``interrupted``), traces kept."""

    scenario: Scenario
    metrics: dict[str, Any]
    traces: dict[str, np.ndarray]


def group_key(sc: Scenario) -> tuple:
    """Scenarios with equal keys can share one Batch (same model sizes and time base). Within a
    Batch, the simulations of each controller kind form one vectorised controller."""
    s = sc.sim
    mo = sc.plant.motors
    # the drive and the dcmotor features that add activation states or actuators change the model's sizes
    drive = (mo.drive, bool(mo.inductance), mo.thermal is not None, mo.cogging is not None) if mo.is_dcmotor else ("torque",)
    # LuGre adds the bristle-state actuator, a lossy gear its loss actuator
    return (mo.count, s.timestep, s.control_period, s.n_control, s.integrator, sc.plant.friction.model,
            sc.plant.gear_lossy) + drive


def law_key(sc: Scenario) -> str:
    """Simulations with equal keys run one stacked controller: the kind and its structural choices
    (:attr:`actuator_bench.control.base.Kind.structure`, as the scenario sets them)."""
    c = sc.controller
    kind = kind_of(c.kind)
    return ":".join([c.kind, *(str(kind.effective(c, key)) for key in kind.structure)])


class KindSplit:
    """The stacked controllers of several kinds in one batch, as one controller.

    ``update`` hands each kind its simulations' part of the measurement and gathers the commands;
    ``SIGNAL_NAMES`` is the union of the kinds' signals (in order of appearance) and a kind that
    lacks a signal reports NaN for it (so its estimation metrics are NaN, as for a run alone).
    """

    _FIELDS = ("theta_load", "theta_motor", "omega_load", "omega_motor", "theta_ref", "omega_ref", "alpha_ref")

    def __init__(self, parts: Sequence[tuple[np.ndarray, Controller]], nsim: int) -> None:
        self.parts = [(idx, law, Measurement()) for idx, law in parts]
        names: list[str] = []
        for _, law in parts:
            names += [s for s in law.SIGNAL_NAMES if s not in names]
        self.SIGNAL_NAMES = tuple(names)
        self.nsim = nsim
        self._where = [[names.index(s) for s in law.SIGNAL_NAMES] for _, law in parts]

    def update(self, meas: Measurement) -> np.ndarray:
        u = np.zeros(self.nsim)
        for idx, law, sm in self.parts:
            sm.time = meas.time
            for name in self._FIELDS:
                setattr(sm, name, getattr(meas, name)[idx])
            u[idx] = law.update(sm)
        return u

    def signal_values(self) -> tuple[np.ndarray, ...]:
        out = [np.full(self.nsim, np.nan) for _ in self.SIGNAL_NAMES]
        for (idx, law, _), where in zip(self.parts, self._where):
            for i, v in zip(where, law.signal_values()):
                out[i][idx] = v
        return tuple(out)

    def signals(self) -> dict[str, np.ndarray]:
        return dict(zip(self.SIGNAL_NAMES, self.signal_values()))


def batch_controller(scs: Sequence[Scenario]) -> Controller:
    """The controllers of ``scs`` as one: each law structure (:func:`law_key`) stacked, several
    through :class:`KindSplit`."""
    ctrls = make_controllers(scs)
    kinds: dict[str, list[int]] = {}
    for j, sc in enumerate(scs):
        kinds.setdefault(law_key(sc), []).append(j)
    parts = [(np.array(ix), stack([ctrls[j] for j in ix])) for ix in kinds.values()]
    if len(parts) == 1:
        return parts[0][1]
    return KindSplit(parts, len(scs))


def run_batch(scenarios: Sequence[Scenario], nthread: int | None = None,
              progress: Callable[[int, int], None] | None = None, max_batch: int = 256,
              timing: dict[str, float] | None = None, stop: StopRequest | None = None) -> list[BatchRunResult]:
    """Run every scenario; results in input order. Groups by :func:`group_key`, ``max_batch`` sims per Batch.

    ``timing``, if given, receives ``build_s`` (model builds) and ``loop_s`` (the stepping loops) [s].
    ``stop``, once requested, ends the batch running then after its current control step (its
    simulations: status ``interrupted``); groups not started are returned ``interrupted`` after 0 steps.
    """
    for sc in scenarios:
        if sc.plant.faults:
            raise ScenarioError("plant.faults", f"{len(sc.plant.faults)} entries",
                                "[] in a sweep or batch: scheduled faults are simulated by `run` only")
    timing = timing if timing is not None else {}
    timing.setdefault("build_s", 0.0)
    timing.setdefault("loop_s", 0.0)
    stop = stop if stop is not None else StopRequest()
    out: list[BatchRunResult | None] = [None] * len(scenarios)
    groups: dict[tuple, list[int]] = {}
    single: list[int] = []   # plug-ins: no array form, one run at a time
    for i, sc in enumerate(scenarios):
        if sc.controller.kind in REGISTRY:
            groups.setdefault(group_key(sc), []).append(i)
        else:
            single.append(i)
    chunks = [idx[j:j + max_batch] for idx in groups.values() for j in range(0, len(idx), max_batch)]
    total = sum(scenarios[c[0]].sim.n_control for c in chunks) + sum(scenarios[i].sim.n_control for i in single)
    done = 0
    for i in single:
        def prog_one(k: int, n: int, _base: int = done) -> None:
            if progress is not None:
                progress(_base + k, total)
        if stop.requested:
            out[i] = _not_run(scenarios[i])
        else:
            t0 = _time.perf_counter()
            one = run_scenario(scenarios[i], progress=prog_one, stop=stop)
            timing["loop_s"] += _time.perf_counter() - t0
            out[i] = BatchRunResult(one.scenario, one.metrics,
                                    {c: np.asarray(one.traces[c]) for c in METRIC_TRACES if c in one.traces})
        done += scenarios[i].sim.n_control
    lanes = max(1, nthread if nthread is not None else (os.cpu_count() or 1))
    for chunk in chunks:
        def prog(k: int, n: int, _base: int = done) -> None:
            if progress is not None:
                progress(_base + k, total)
        scs = [scenarios[i] for i in chunk]
        if stop.requested:
            res = [_not_run(sc) for sc in scs]
        elif lanes == 1 or len(chunk) < 2:
            res = _run_group(scs, nthread, prog, timing, stop)
        else:
            res = _run_lanes(scs, min(lanes, len(chunk)), prog, timing, stop)
        for i, r in zip(chunk, res, strict=True):
            out[i] = r
        done += scenarios[chunk[0]].sim.n_control
    if progress is not None:
        progress(total, total)
    return _complete(out)


def _complete(out: list[BatchRunResult | None]) -> list[BatchRunResult]:
    missing = [i for i, r in enumerate(out) if r is None]
    if missing:
        raise RuntimeError(f"run_batch: no result for scenarios {missing}")
    return out  # type: ignore[return-value]


def _not_run(sc: Scenario) -> BatchRunResult:
    m = run_metrics({"time": np.empty(0)}, sc, 0, None, interrupted=(0.0, 0, "stop"))
    return BatchRunResult(sc, m, {})


def _run_lanes(scs: list[Scenario], lanes: int, progress: Callable[[int, int], None],
               timing: dict[str, float], stop: StopRequest) -> list[BatchRunResult]:
    """Split a group into ``lanes`` single-threaded Batches run by as many Python threads.

    ``Batch.step`` releases the GIL, so one lane's physics runs while another lane's Python (sensors,
    laws, bookkeeping) runs: the per-step Python is hidden behind the physics instead of adding to
    it. With one multi-threaded Batch the pool's threads idle during the Python part. Each
    simulation's computation is unchanged, so the results are the same bits.
    """
    parts = [list(range(i, len(scs), lanes)) for i in range(lanes)]
    timings = [{"build_s": 0.0, "loop_s": 0.0} for _ in parts]
    t0 = _time.perf_counter()
    with ThreadPoolExecutor(max_workers=lanes) as pool:
        futs = [pool.submit(_run_group, [scs[i] for i in part], 1, progress if li == 0 else (lambda k, n: None),
                            timings[li], stop) for li, part in enumerate(parts)]
        results = [f.result() for f in futs]
    wall = _time.perf_counter() - t0
    build = sum(t["build_s"] for t in timings)
    timing["build_s"] += build
    timing["loop_s"] += wall - build   # builds are Python (serialised by the GIL) and overlap little
    out: list[BatchRunResult | None] = [None] * len(scs)
    for part, res in zip(parts, results, strict=True):
        for i, r in zip(part, res, strict=True):
            out[i] = r
    return _complete(out)


def _run_group(scs: list[Scenario], nthread: int | None, progress: Callable[[int, int], None],
               timing: dict[str, float], stop: StopRequest) -> list[BatchRunResult]:
    nsim = len(scs)
    t_build = _time.perf_counter()
    sc0 = scs[0]
    n = sc0.sim.n_control
    T = sc0.sim.control_period
    builts = []
    for sc in scs:
        if stop.requested:
            return [_not_run(sc) for sc in scs]
        builts.append(build_model(sc))
    timing["build_s"] += _time.perf_counter() - t_build
    plant = BatchPlant(builts, scs, nthread)
    law = batch_controller(scs)
    gear = np.array([sc.plant.gear_ratio for sc in scs])
    K = np.array([sc.plant.backlash.stiffness for sc in scs])
    cols = recorded_columns(BatchPlant, law)
    store = MemoryStore(n, METRIC_TRACES)

    def derive(rec: dict[str, np.ndarray], blk: Block) -> dict[str, np.ndarray]:
        return derive_traces(rec, blk, gear, K)

    rec = Recorder(cols, store, derive=derive, block=BATCH_BLOCK_ROWS)
    store.open(rec.names, n, (nsim,))
    sensors = SensorBank([sc.sensors for sc in scs], T, [sc.sim.seed for sc in scs])
    timeline = Timeline([sc.reference for sc in scs], T, n, batch=True)
    wall0 = _time.perf_counter()
    # one lane's overflow to inf/NaN (a controller at the top of the double range) stops that lane at
    # MuJoCo's warning, as a single run's Python floats do, without a numpy warning line on stderr
    with np.errstate(over="ignore", invalid="ignore"):
        steps, ending, _ = step_loop(plant, sensors, law, gear, timeline, rec, stop, progress)
    wall = _time.perf_counter() - wall0
    timing["loop_s"] += wall
    kept = store.traces()
    results = []
    for j, sc in enumerate(scs):
        kk = min(int(plant.stop_step[j]), steps)
        tr = {c: np.ascontiguousarray(v[:kk, j]) for c, v in kept.items()}
        diverged = j in plant.reasons
        for c in ("friction_hat", "w_hat"):
            if c in tr and kk and np.isnan(tr[c]).all():
                del tr[c]   # the kind has no such estimate (NaN estimation metrics, as a single run)
        metrics: dict[str, Any] = run_metrics(
            tr, sc, kk, (kk * T, kk, plant.reasons[j]) if diverged else None,
            interrupted=(kk * T, kk, stop.signal_name) if ending == "interrupted" and not diverged else None)
        metrics["wall_time_s"] = wall / nsim
        results.append(BatchRunResult(sc, metrics, tr))
    return results
