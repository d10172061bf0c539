"""The standard task suite: a fixed, versioned set of tasks, every controller kind run on each, scored
against ``pd`` and judged (``actuator-bench suite``; docs/suite.md).

A task is a built-in base scenario plus ``--set`` overrides (:data:`TASKS`, version
:data:`SUITE_VERSION`): ``actuator-bench run BASE --set ... --set controller.kind=K`` reproduces any
cell of the scorecard to the bit. No task sets a ``controller.*`` key, so every kind runs with its own
defaults, and the nominal model is the base's as written: a ``plant.*`` override is a plant the
controller does not know. Units SI: angles [rad], speeds [rad/s], times [s], torques [N*m] on the
output shaft, inertias [kg*m^2].

:func:`run_suite` runs every (kind, task): the simulations that share a model structure and time base
(:func:`actuator_bench.runs.batch.group_key`) on ``mujoco.batch`` (:func:`~actuator_bench.runs.batch.run_batch`,
bit-identical to ``run``), the tasks with scheduled faults and the plug-ins one at a time
(:func:`~actuator_bench.runs.runner.run_scenario`), locally or on a Dask cluster. ``pd`` always runs: it is
the baseline of ``rms_vs_pd`` (its own is exactly 1), at its defaults.

A kind can also run with **tuned values** (``suite --tuned DIR``, :class:`Tuned`, :func:`read_tuned`): the
``best`` values of ``actuator-bench tune`` runs (their ``tune.json``), one tune per base scenario of the
tasks, set on every task built on that base. It is labelled ``KIND@tuned`` (beside the kind at its defaults
when that runs too); suite.json's ``tuned`` says where each value came from and what it was tuned on
(``nominal``: the plant built from the nominal model; ``plant``: the plant's truth).

:func:`suite_document` is ``suite.json``: ``version``, ``tasks``, ``results[kind][task]`` (``rms_error``
[rad], ``rms_vs_pd`` [-], ``acceptable`` (physically acceptable: the judge's verdict, not a score of
precision), ``violations``, ``status``, ...), ``score[kind]`` (the geo-mean of ``rms_vs_pd`` over the
kind's physically acceptable tasks and, beside it and never merged with it, the count of its physically
unacceptable tasks) and ``ranking`` (fewest unacceptable tasks first, then the smallest geo-mean; a kind
with a task cut short by a stop is not ranked: :data:`RANKING_RULE`).

Example
-------
>>> [t.name for t in TASKS][:3], len(TASKS) >= 12, SUITE_VERSION
(['sine', 'sine_bench', 'slow_sine'], True, '1.0')
>>> geo_mean([0.5, 2.0, 1.0])
1.0
"""

from __future__ import annotations

import json
import math
import os
import resource
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config.scenario import Scenario, load_scenario, with_kind
from ..control.plugins import canonical_kind, is_import_path
from ..control.registry import DEFAULT_KIND, REGISTRY, compared_kinds
from ..errors import ScenarioError, did_you_mean
from .batch import group_key, run_batch
from .runner import ProgressFn, plan_run, run_scenario
from .stop import StopRequest

#: the suite's version: bumped whenever a task is added, removed or changed (scores of two versions are
#: not comparable)
SUITE_VERSION = "1.0"

#: the kind every other is scored against (``rms_vs_pd``): the plain PD law, the registry's first kind
BASELINE: str = DEFAULT_KIND

#: how the ranking sorts (written into suite.json)
RANKING_RULE = ("kinds sorted by their count of physically unacceptable tasks (fewest first), then by the geo-mean "
                "of rms_error / pd's rms_error over their physically acceptable tasks (smallest first); the two are "
                "shown side by side and never merged into one number; a kind with a task cut short (interrupted) "
                "or without pd's finished run to compare with is not ranked")


@dataclass(frozen=True)
class Task:
    """One task of the suite.

    Attributes
    ----------
    name : str
        Its name (a key of ``results[kind]`` in suite.json).
    category : str
        What kind of difficulty it is (:data:`CATEGORIES`).
    scenario : str
        The built-in base scenario.
    overrides : tuple of str
        ``KEY=VALUE`` overrides of the base (``--set``), never a ``controller.*`` key.
    description : str
        What it tests, in one line.
    """

    name: str
    category: str
    scenario: str
    overrides: tuple[str, ...]
    description: str

    def load(self) -> Scenario:
        """The task's scenario (the base's controller kind, ``pd``; :func:`with_kind` sets another)."""
        return load_scenario(self.scenario, list(self.overrides))

    def command(self, kind: str = "K", extra: Sequence[str] = ()) -> str:
        """The ``actuator-bench run`` command line that reproduces the task for ``kind`` (with ``extra``
        ``controller.*`` overrides: a tuned kind's values)."""
        sets = " ".join(f"--set '{o}'" if any(c in o for c in " {}[]:,") else f"--set {o}"
                        for o in (*self.overrides, f"controller.kind={kind}", *extra))
        return f"actuator-bench run {self.scenario} {sets}".replace("  ", " ")

    def scenario_for(self, kind: str, extra: Sequence[str] = ()) -> Scenario:
        """The task's scenario run by ``kind`` (validated for it), with ``extra`` ``controller.*`` overrides."""
        if not extra:
            return with_kind(self.load(), kind)
        return load_scenario(self.scenario, [*self.overrides, f"controller.kind={kind}", *extra])


SIM, EXP = "paper_simulation", "paper_experiment"
_STEP = ("reference.kind=step", "reference.amplitude=0.5", "reference.time=0.5")
#: a 12-bit load encoder with 0.1 mrad noise, a 250-line (1000-count) motor encoder, a 50 Hz velocity filter
_COARSE = ("sensors.load_encoder.counts_per_rev=4096", "sensors.load_encoder.noise_std=1.0e-4",
           "sensors.motor_encoder.counts_per_rev=1000", "sensors.velocity_filter_hz=50")

#: the tasks of suite version :data:`SUITE_VERSION` (the base scenarios: ``paper_simulation``, the paper's
#: section IV.A plant with the weak PD Kp = 10 N*m/rad, Kd = 5 N*m*s/rad and ideal encoders;
#: ``paper_experiment``, the same plant with the section V bench gains Kp = 2500 N*m/rad, Kd = 250 N*m*s/rad
#: on the output and quantised noisy encoders, scored from 1 s)
TASKS: tuple[Task, ...] = (
    # --- tracking
    Task("sine", "tracking", SIM, ("sim.duration=20",),
         "the paper's 3 rad, 0.05 Hz sine (one period, two reversals with sticking), ideal encoders"),
    Task("sine_bench", "tracking", EXP, (),
         "the bench: 0.5 rad, 0.5 Hz sine, stiff gains, quantised noisy encoders, 10 s scored from 1 s"),
    Task("slow_sine", "tracking", SIM, ("sim.duration=20", "reference.amplitude=0.3"),
         "0.3 rad, 0.05 Hz: peak speed 0.094 rad/s, below the Stribeck velocity 0.1 rad/s; long passages through zero speed"),
    Task("chirp", "tracking", EXP, ("sim.duration=10", "reference.kind=chirp", "reference.amplitude=0.05",
                                    "reference.f0=0.2", "reference.f1=2.0", "reference.sweep_time=9"),
         "a 0.05 rad chirp 0.2 -> 2 Hz over 9 s on the bench: the loop's lag and resonance"),
    # --- set-point steps
    Task("step", "step", SIM, ("sim.duration=10",) + _STEP,
         "a 0.5 rad step at 0.5 s on the weak-gain base: break-away against stiction (Kp x 0.5 rad = 5 N*m, "
         "below the 9.5 N*m break-away) and settling"),
    Task("step_small_bench", "step", EXP, ("sim.duration=6", "reference.kind=step", "reference.amplitude=0.02",
                                           "reference.time=0.5", "metrics.settle=0"),
         "a 0.02 rad (2 j0) step with the bench gains and encoders: positioning within a few play widths at rest"),
    # --- slow ramp: stick-slip
    Task("ramp_slow", "stick_slip", SIM, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.02",
                                          "reference.start=0.5"),
         "a 0.02 rad/s ramp from 0.5 s, a fifth of the Stribeck velocity: stick-slip"),
    Task("ramp_slow_bench", "stick_slip", EXP, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.005",
                                                "reference.start=0.5", "metrics.settle=0"),
         "a 0.005 rad/s ramp with the bench gains and quantised encoders: stick-slip at a few counts per period"),
    # --- an input-torque disturbance step (no external load-torque key: emulated)
    Task("torque_loss_ramp", "disturbance", SIM, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.3",
                                                  "reference.start=0.5",
                                                  "plant.faults=[{time: 5, kind: open, motor: 1}, "
                                                  "{time: 5, kind: open, motor: 2}, {time: 5, kind: open, motor: 3}]"),
         "a 0.3 rad/s ramp, 3 of 6 motors open at 5 s: a torque step of -u/2 (as a load torque of u/2 would), "
         "the drive's limit halved"),
    # --- a kick after settling: latent limit cycles
    Task("kick_offset", "kick", SIM, ("sim.duration=10",) + _STEP
         + ("plant.faults=[{time: 5, kind: offset, sensor: load, value: 0.003}]",),
         "settled after the 0.5 rad step, a 3 mrad load-encoder offset at 5 s: does a latent limit cycle start?"),
    # --- model mismatch (plant != nominal)
    Task("friction_mismatch", "mismatch", SIM, ("sim.duration=20", "plant.friction.coulomb=10.4",
                                                "plant.friction.stiction=2.5", "plant.friction.viscous=12"),
         "the sine on a plant with Coulomb +30 %, stiction +67 %, viscous -25 % of the nominal"),
    Task("inertia_mismatch", "mismatch", SIM, ("sim.duration=20", "plant.load_inertia=14"),
         "the sine on a load 30 % heavier than the nominal 10.77 kg*m^2"),
    # --- other plant structures
    Task("lugre_plant", "lugre", SIM, ("sim.duration=20", "plant.friction.model=lugre", "reference.amplitude=0.3"),
         "the slow sine on a LuGre plant (bristle pre-sliding), which every nominal model calls Tustin"),
    Task("voltage_drive", "voltage_drive", SIM, ("sim.duration=20", "plant.motors.drive=voltage"),
         "the sine with a voltage drive: its back-EMF (~49 N*m*s/rad on the output) is in no nominal model"),
    Task("motor_spread", "motors", EXP, ("plant.motors.drive=current",
                                         "plant.motors.spread={torque_constant: 0.1, resistance: 0.1, seed: 3}"),
         "the bench sine on a current drive whose six motors' torque constants and resistances spread by 10 %"),
    Task("motor_short", "motors", SIM, ("sim.duration=20", "plant.motors.drive=current",
                                        "plant.faults=[{time: 10, kind: short, motor: 2}]"),
         "the sine on a current drive, motor 2 shorted at 10 s: from then on it brakes by its back-EMF"),
    Task("coarse_encoders", "encoders", SIM, ("sim.duration=20",) + _COARSE,
         "the sine with a 12-bit load encoder (1.5 mrad counts, 0.1 mrad noise), a 250-line motor encoder, 50 Hz filter"),
)

#: the categories, in the order of :data:`TASKS`
CATEGORIES: tuple[str, ...] = tuple(dict.fromkeys(t.category for t in TASKS))


def builtin_kinds() -> tuple[str, ...]:
    """The built-in controller kinds (every registered kind but the experiment kinds, which do not track
    the reference): the suite's default. The one place the suite looks them up."""
    return tuple(compared_kinds())


def select_tasks(names: str | None, tasks: Sequence[Task] = TASKS) -> tuple[Task, ...]:
    """The tasks named in ``"a,b"`` (None: all of ``tasks``), in the suite's order; a name not in the
    suite is refused (ScenarioError naming it, with the closest one)."""
    if names is None:
        return tuple(tasks)
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    known = [t.name for t in tasks]
    if not wanted:
        raise ScenarioError("--tasks", names, "a comma-separated list of task names: " + ", ".join(known))
    for n in wanted:
        if n not in known:
            raise ScenarioError("--tasks", n, "a task of suite " + SUITE_VERSION + ": " + ", ".join(known),
                                did_you_mean(n, known))
    if len(set(wanted)) != len(wanted):
        raise ScenarioError("--tasks", names, "each task once")
    return tuple(t for t in tasks if t.name in wanted)


def parse_kinds(text: str | None, plugins: Sequence[str] = ()) -> list[str]:
    """The kinds to run: ``"a,b"`` built-in kinds (None: :func:`builtin_kinds`) then the plug-ins
    (``package.module:Name``, ``path/to/file.py:Name`` or an installed entry point), ``pd`` first
    whether named or not (the baseline). A name that is neither is refused (one line, did-you-mean)."""
    builtins = builtin_kinds()
    if text is None:
        names = list(builtins)
    else:
        names = [t.strip() for t in text.split(",") if t.strip()]
        if not names:
            raise ScenarioError("--kinds", text, "a comma-separated list of built-in kinds: " + ", ".join(builtins))
        for n in names:
            if n not in builtins:
                hint = " (a plug-in goes in --controller)" if is_import_path(n) else ""
                raise ScenarioError("--kinds", n, "one of the built-in kinds " + ", ".join(builtins) + hint,
                                    did_you_mean(n, builtins))
    for p in plugins:
        if p in builtins:
            raise ScenarioError("--controller", p, "a plug-in (package.module:Name, path/to/file.py:Name or an installed "
                                "entry point); a built-in kind goes in --kinds")
    names += list(plugins)
    if len(set(names)) != len(names):
        raise ScenarioError("--kinds/--controller", ",".join(names), "each kind once")
    return [BASELINE] + [n for n in names if n != BASELINE]


#: the label of a kind run with tuned values in suite.json: ``KIND`` + this suffix
TUNED_SUFFIX = "@tuned"


@dataclass(frozen=True)
class Tune:
    """The tuned values one ``actuator-bench tune`` run found (its ``tune.json``), as the suite uses them.

    Attributes
    ----------
    source : str
        The tune.json read.
    scenario : str
        The scenario the tune ran (tune.json ``scenario``): the values are set on the tasks built on it.
    on : str
        What its trials were simulated on: ``nominal`` (the plant built from the nominal model) or
        ``plant`` (the scenario's plant: the plant's truth).
    params : tuple of (str, float or None)
        The best trial's values (key under ``controller.``; None keeps the kind's own rule).
    doc : dict
        The rest of the record kept in suite.json (seed, trials, objective, the tune's own ``--set``, the
        best trial's number and rms error [rad] on the tuned scenario).
    """

    source: str
    scenario: str
    on: str
    params: tuple[tuple[str, float | None], ...]
    doc: Mapping[str, Any]

    def overrides(self) -> tuple[str, ...]:
        """The ``controller.*`` overrides that set the values (as tune's tuned.yaml does)."""
        return tuple(f"controller.{k}={v!r}" for k, v in self.params if v is not None)


@dataclass(frozen=True)
class Tuned:
    """A kind run with tuned values: one :class:`Tune` per base scenario of the tasks (``suite --tuned``)."""

    kind: str
    tunes: tuple[Tune, ...]

    @property
    def label(self) -> str:
        """Its label in suite.json (``KIND@tuned``)."""
        return self.kind + TUNED_SUFFIX

    def overrides(self, task: Task) -> tuple[str, ...]:
        """The overrides of ``task``: those of the tune of the task's base scenario."""
        for t in self.tunes:
            if t.scenario == task.scenario:
                return t.overrides()
        raise ScenarioError("--tuned", self.kind, f"a tune of {self.kind} on {task.scenario} (task {task.name} is built on it)")

    def document(self, tasks: Sequence[Task]) -> dict[str, Any]:
        """suite.json's ``tuned[label]``: the kind, each tune's record, and the ``run`` command of every task."""
        return {"kind": self.kind,
                "tunes": [{"source": t.source, "scenario": t.scenario, "on": t.on, "params": dict(t.params), **t.doc}
                          for t in self.tunes],
                "commands": {task.name: task.command(self.kind, self.overrides(task)) for task in tasks}}


def _tune_file(path: str) -> Path:
    p = Path(path)
    return p / "tune.json" if p.is_dir() else p


def read_tune(path: str) -> tuple[str, Tune]:
    """The kind and the :class:`Tune` of one tune output (its directory or its tune.json); each refusal is one
    :class:`ScenarioError` for ``--tuned`` naming the file and what is allowed."""
    f = _tune_file(path)
    try:
        doc = json.loads(f.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError("--tuned", path, "a directory written by actuator-bench tune (with its tune.json) or that "
                            "tune.json") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ScenarioError("--tuned", str(f), f"a readable tune.json (JSON: {exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("kind"), str) or not isinstance(doc.get("scenario"), str):
        raise ScenarioError("--tuned", str(f), "a tune.json of actuator-bench tune (with 'kind', 'scenario', 'best')")
    kind = doc["kind"]
    if kind not in REGISTRY or REGISTRY[kind].experiment:
        raise ScenarioError("--tuned", str(f), f"a tune of a built-in tracking kind ({', '.join(builtin_kinds())}), "
                            f"not kind {kind!r}")
    if doc.get("stopped") is not None:
        raise ScenarioError("--tuned", str(f), f"a finished tune (this one was stopped by {doc['stopped']} after "
                            f"{doc.get('finished_trials')} trials: its best is not the study's)")
    best = doc.get("best")
    if not isinstance(best, dict) or not isinstance(best.get("params"), dict):
        raise ScenarioError("--tuned", str(f), f"a tune with a best trial (none of its {len(doc.get('trials') or [])} "
                            f"trials of {kind} was physically acceptable: no tuned values to score)")
    declared = [t.key for t in REGISTRY[kind].tunable]
    params: list[tuple[str, float | None]] = []
    for key, value in best["params"].items():
        if key not in declared:
            raise ScenarioError("--tuned", f"{f}: best.params.{key}", f"a tunable key of {kind} ({', '.join(declared)})")
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not math.isfinite(value)):
            raise ScenarioError("--tuned", f"{f}: best.params.{key}={value!r}", "a finite number or null")
        params.append((key, None if value is None else float(value)))
    on = doc.get("on")
    if on not in ("nominal", "plant"):
        raise ScenarioError("--tuned", f"{f}: on={on!r}", "nominal or plant")
    record = {"seed": doc.get("seed"), "trials": len(doc.get("trials") or []), "objective": doc.get("objective"),
              "random": doc.get("random") or [], "tune_overrides": doc.get("overrides"),
              "tune_tasks": [t.get("name") for t in doc.get("tasks") or [] if isinstance(t, dict)],
              "best_trial": best.get("number"), "best_rms_error": best.get("rms_error")}
    return kind, Tune(str(f), doc["scenario"], on, tuple(params), record)


def read_tuned(paths: Sequence[str], tasks: Sequence[Task]) -> list[Tuned]:
    """The tuned kinds of ``--tuned`` paths (:func:`read_tune`), in the order first named: each kind needs one
    tune per base scenario of ``tasks`` (two tunes of a kind on one base, a tune on a scenario no task is built
    on, or a base without a tune are refused, one line each)."""
    bases = list(dict.fromkeys(t.scenario for t in tasks))
    by_kind: dict[str, list[Tune]] = {}
    for path in paths:
        kind, tune = read_tune(path)
        if tune.scenario not in bases:
            raise ScenarioError("--tuned", tune.source, f"a tune on a base scenario of the tasks ({', '.join(bases)}); "
                                f"this one tuned {tune.scenario}")
        same = [t for t in by_kind.get(kind, []) if t.scenario == tune.scenario]
        if same:
            raise ScenarioError("--tuned", tune.source, f"one tune of {kind} per base scenario ({same[0].source} is "
                                f"already a tune of {kind} on {tune.scenario})")
        by_kind.setdefault(kind, []).append(tune)
    out = []
    for kind, tunes in by_kind.items():
        have = {t.scenario for t in tunes}
        for base in bases:
            if base not in have:
                names = [t.name for t in tasks if t.scenario == base]
                raise ScenarioError("--tuned", kind, f"a tune of {kind} on {base} too (the tasks {', '.join(names)} are "
                                    f"built on it): actuator-bench tune {base} --kind {kind} ...; or --tasks without them")
        order = {b: i for i, b in enumerate(bases)}
        out.append(Tuned(kind, tuple(sorted(tunes, key=lambda t: order[t.scenario]))))
    return out


def geo_mean(values: Sequence[float]) -> float:
    """exp(mean(log x)) of positive finite ``values`` (NaN when there are none)."""
    xs = [float(x) for x in values]
    if not xs or any(not (math.isfinite(x) and x > 0) for x in xs):
        return float("nan")
    return math.exp(sum(math.log(x) for x in xs) / len(xs))


# ------------------------------------------------------------------------------------------------ running

#: what a cell keeps of its metrics in suite.json (with ``rms_vs_pd``, added by :func:`suite_document`)
RESULT_KEYS = ("rms_error", "max_error", "u_rms", "acceptable", "violations", "status", "error_growth",
               "error_growth_judged", "error_growth_reason", "excess_reversal_rate", "chatter_torque_rms",
               "saturation_fraction", "peak_transmitted_torque", "control_steps", "sim_time_s", "interrupted_at_time",
               "diverged_at_time", "controller_error")
#: traces kept per cell for the report (as a min/max envelope over :data:`ENVELOPE_BINS` bins)
REPORT_TRACES = ("error", "u", "torque_transmitted")
ENVELOPE_BINS = 800


def envelope(time: Any, traces: Mapping[str, Any], bins: int = ENVELOPE_BINS) -> dict[str, np.ndarray]:
    """The traces of one run reduced for a figure: ``time`` [s] at each bin's start and each trace's
    minimum and maximum over the bin (``NAME_min``, ``NAME_max``), so chatter and spikes stay visible."""
    t = np.asarray(time, dtype=float)
    n = t.size
    if n == 0:
        return {"time": t}
    edges = np.linspace(0, n, min(bins, n) + 1).astype(int)
    out = {"time": t[edges[:-1]]}
    for name in REPORT_TRACES:
        if name in traces:
            x = np.asarray(traces[name], dtype=float)[:n]
            out[name + "_min"] = np.minimum.reduceat(x, edges[:-1])
            out[name + "_max"] = np.maximum.reduceat(x, edges[:-1])
    return out


@dataclass
class Cell:
    """One (kind, task): its metrics (``status`` ``ok``, ``diverged``, ``controller_error`` or
    ``interrupted``) and its traces' envelope (:func:`envelope`; empty when it never started)."""

    metrics: dict[str, Any]
    trace: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class SuiteRun:
    """What :func:`run_suite` produced: the kinds (label -> kind), the tasks, the cells
    (``cells[label][task]``), whether a stop cut it, its wall and CPU time [s], and the tuned kinds (label ->
    :class:`Tuned`)."""

    kinds: dict[str, str]
    tasks: tuple[Task, ...]
    cells: dict[str, dict[str, Cell]]
    interrupted: bool = False
    wall_s: float = 0.0
    cpu_s: float = 0.0
    executor: str = "local"
    tuned: dict[str, Tuned] = field(default_factory=dict)


def _not_started() -> Cell:
    """A cell that never started (a stop came first): how far it got, nowhere; no scores, no verdict."""
    return Cell({"status": "interrupted", "control_steps": 0, "sim_time_s": 0.0, "acceptable": None, "violations": [],
                 "rms_error": float("nan")})


def _cell(metrics: Mapping[str, Any], traces: Mapping[str, Any]) -> Cell:
    m = {k: metrics[k] for k in RESULT_KEYS if k in metrics}
    if "time" in traces and len(traces["time"]):
        return Cell(m, envelope(traces["time"], traces))
    return Cell(m)


def _labels(kinds: Sequence[str]) -> list[str]:
    """The label of each kind in suite.json: a built-in's name, a plug-in's as ``compare`` names its
    sub-directory (``file.Name``, ``package.module.Name``)."""
    plugins = [k for k in kinds if k not in REGISTRY]
    if not plugins:
        return list(kinds)
    from .compare import variant_labels

    return variant_labels(kinds)


Job = tuple[Task, str, tuple[str, ...]]   # (task, kind, controller.* overrides: a tuned kind's values)


def run_jobs(jobs: Sequence[Job], nthread: int | None = None, progress: ProgressFn | None = None,
             stop: StopRequest | None = None) -> list[Cell]:
    """Run (task, kind, overrides) jobs: those of built-in kinds on tasks without scheduled faults on ``mujoco.batch``,
    a batch per model structure (:func:`~actuator_bench.runs.batch.group_key`), the others one at a time;
    results in job order. ``progress(done, total)`` in simulated control steps of all the jobs."""
    stop = stop if stop is not None else StopRequest()
    scs = [task.scenario_for(kind, extra) for task, kind, extra in jobs]
    groups: dict[tuple, list[int]] = {}
    single: list[int] = []
    for i, sc in enumerate(scs):
        if sc.controller.kind in REGISTRY and not sc.plant.faults:
            groups.setdefault(group_key(sc), []).append(i)
        else:
            single.append(i)
    weight = [sc.sim.n_control for sc in scs]
    total = float(sum(weight)) or 1.0
    out: list[Cell | None] = [None] * len(scs)
    done = 0.0

    def part(base: float, w: float) -> ProgressFn:
        def report(k: int, n: int) -> None:
            if progress is not None and n > 0:
                progress(int(base + w * min(k, n) / n), int(total))
        return report

    for idx in groups.values():
        w = float(sum(weight[i] for i in idx))
        if stop.requested:
            for i in idx:
                out[i] = _not_started()
        else:
            for i, res in zip(idx, run_batch([scs[i] for i in idx], nthread=nthread, progress=part(done, w), stop=stop)):
                out[i] = _cell(res.metrics, res.traces)
        done += w
    for i in single:
        if stop.requested:
            out[i] = _not_started()
        else:
            res1 = run_scenario(scs[i], progress=part(done, weight[i]), stop=stop)
            out[i] = _cell(res1.metrics, res1.traces)
        done += weight[i]
    if progress is not None:
        progress(int(total), int(total))
    return [c if c is not None else _not_started() for i, c in enumerate(out)]


def _dask_units(jobs: Sequence[Job], chunk: int) -> list[list[int]]:
    """The jobs (indices) of each Dask task: batchable jobs of one model structure in chunks of at most
    ``chunk``, each other job alone."""
    groups: dict[tuple, list[int]] = {}
    units: list[list[int]] = []
    for i, (task, kind, extra) in enumerate(jobs):
        sc = task.scenario_for(kind, extra)
        if kind in REGISTRY and not sc.plant.faults:
            groups.setdefault(group_key(sc), []).append(i)
        else:
            units.append([i])
    for idx in groups.values():
        units += [idx[j:j + chunk] for j in range(0, len(idx), chunk)]
    return units


def _cpu_seconds() -> float:
    """User + system CPU time [s] of this process and its finished children."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def validate(kinds: Sequence[str], tasks: Sequence[Task], tuned: Sequence[Tuned] = ()) -> None:
    """Every task valid for every kind and every tuned kind, and every plug-in built once (a bad one raises
    here, before anything runs or anything is written)."""
    if not tasks:
        raise ScenarioError("--tasks", "", "at least one task")
    for task in tasks:
        sc = task.load()
        for kind in kinds:
            with_kind(sc, kind)
        for tk in tuned:
            try:
                task.scenario_for(tk.kind, tk.overrides(task))
            except ScenarioError as exc:
                src = next((t.source for t in tk.tunes if t.scenario == task.scenario), tk.kind)
                raise ScenarioError(f"--tuned {src} (task {task.name}): {exc.key}", exc.value, exc.expected) from None
    for kind in kinds:
        if kind not in REGISTRY:
            plan_run(with_kind(tasks[0].load(), kind))


def run_suite(kinds: Sequence[str], tasks: Sequence[Task] = TASKS, *, executor: str = "local",
              scheduler: str | None = None, chunk: int = 64, nthread: int | None = None,
              progress: ProgressFn | None = None, stop: StopRequest | None = None,
              tuned: Sequence[Tuned] = ()) -> SuiteRun:
    """Run every kind (``pd`` first, added if missing) and every tuned kind (after them, labelled
    ``KIND@tuned``) on every task; see the module docstring.

    Every scenario is validated and every plug-in built once before anything runs (a bad one fails
    first). ``executor="dask"`` sends the jobs to the Dask scheduler at ``scheduler`` (batchable jobs in
    chunks of ``chunk``); once ``stop`` is requested, what was not finished is ``interrupted`` (never
    ranked: :func:`suite_document`)."""
    stop = stop if stop is not None else StopRequest()
    kinds = [BASELINE] + [k for k in kinds if k != BASELINE]
    if executor == "dask":   # plug-in file paths are the caller's: absolute before they travel
        kinds = [canonical_kind(k) if is_import_path(k) else k for k in kinds]
    labels = _labels(kinds) + [tk.label for tk in tuned]
    tasks = tuple(tasks)
    validate(kinds, tasks, tuned)
    jobs: list[Job] = [(task, kind, ()) for kind in kinds for task in tasks]
    jobs += [(task, tk.kind, tk.overrides(task)) for tk in tuned for task in tasks]
    job_labels = [labels[i] for i in range(len(kinds)) for _ in tasks] + [tk.label for tk in tuned for _ in tasks]
    t0, c0 = _time.perf_counter(), _cpu_seconds()
    if executor == "local":
        cells = run_jobs(jobs, nthread=nthread, progress=progress, stop=stop)
    elif executor == "dask":
        if not scheduler:
            raise ScenarioError("--scheduler", scheduler, "the address of a Dask scheduler, e.g. tcp://127.0.0.1:8786")
        from .sweep import dask_map

        units = _dask_units(jobs, chunk)
        parts = dask_map(run_jobs, [([jobs[i] for i in u],) for u in units], scheduler, progress, stop)
        found: list[Cell | None] = [None] * len(jobs)
        for unit, part in zip(units, parts):
            for i, cell in zip(unit, part if part is not None else [None] * len(unit)):
                found[i] = cell
        cells = [c if c is not None else _not_started() for i, c in enumerate(found)]
    else:
        raise ScenarioError("--executor", executor, "local or dask")
    wall, cpu = _time.perf_counter() - t0, _cpu_seconds() - c0
    if executor == "dask":   # the workers' CPU time is not this process's: not measured here
        cpu = math.nan
    table: dict[str, dict[str, Cell]] = {label: {} for label in labels}
    for (task, _, _), label, cell in zip(jobs, job_labels, cells):
        table[label][task.name] = cell
    return SuiteRun(dict(zip(labels, [*kinds, *(tk.kind for tk in tuned)])), tasks, table, stop.requested, wall, cpu,
                    executor, {tk.label: tk for tk in tuned})


# ------------------------------------------------------------------------------------------------ scoring


def finished(m: Mapping[str, Any]) -> bool:
    """A cell whose run has a verdict: it reached its end (``ok``), diverged or its controller failed
    (both physically unacceptable); one cut short (``interrupted``) has none."""
    return m.get("status") in ("ok", "diverged", "controller_error")


def _clean(x: Any) -> Any:
    if isinstance(x, (np.floating, np.integer)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def results_table(run: SuiteRun) -> dict[str, dict[str, dict[str, Any]]]:
    """``results[label][task]``: the cell's metrics (:data:`RESULT_KEYS`) and ``rms_vs_pd`` = its
    rms_error / pd's on the same task (null unless both finished; pd's own is exactly 1);
    ``acceptable`` null for a cell cut short (no verdict: the part that ran is no run)."""
    pd = run.cells[BASELINE]
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for label, per in run.cells.items():
        out[label] = {}
        for task in run.tasks:
            m = dict(per[task.name].metrics)
            base = pd[task.name].metrics
            ratio = None
            if finished(m) and finished(base):
                e, b = float(m.get("rms_error", math.nan)), float(base.get("rms_error", math.nan))
                if math.isfinite(e) and math.isfinite(b) and b > 0:
                    ratio = e / b
            m["rms_vs_pd"] = ratio
            if not finished(m):
                m["acceptable"] = None
            out[label][task.name] = m
    return out


def score(results: Mapping[str, Mapping[str, Mapping[str, Any]]], task_names: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``score[label]``: ``geo_mean_rms_vs_pd`` over the physically acceptable tasks (null if none) and,
    beside it, ``unacceptable`` (the count of physically unacceptable tasks, a diverged or failed run
    among them) with their names, ``acceptable``, ``interrupted`` (cut short: no verdict, counted apart),
    ``unscored`` (acceptable but without pd's finished run to compare with) and ``tasks``."""
    out: dict[str, dict[str, Any]] = {}
    for label, per in results.items():
        ok = [t for t in task_names if per[t].get("acceptable") is True and per[t].get("rms_vs_pd") is not None]
        bad = [t for t in task_names if finished(per[t]) and per[t].get("acceptable") is not True]
        cut = [t for t in task_names if not finished(per[t])]
        unscored = [t for t in task_names if per[t].get("acceptable") is True and per[t].get("rms_vs_pd") is None]
        g = geo_mean([per[t]["rms_vs_pd"] for t in ok])
        out[label] = {"geo_mean_rms_vs_pd": g if math.isfinite(g) else None, "acceptable": len(ok),
                      "unacceptable": len(bad), "unacceptable_tasks": bad, "interrupted": len(cut),
                      "interrupted_tasks": cut, "unscored": len(unscored), "tasks": len(task_names)}
    return out


def ranking(scores: Mapping[str, Mapping[str, Any]]) -> tuple[list[str], dict[str, str]]:
    """The ranked labels (:data:`RANKING_RULE`) and, for each kind not ranked, why."""
    ranked, why = [], {}
    for label, s in scores.items():
        if s["interrupted"]:
            why[label] = f"{s['interrupted']} of {s['tasks']} tasks interrupted (cut short by a stop): no verdict on them"
        elif s["unscored"]:
            why[label] = f"{s['unscored']} acceptable tasks without pd's finished run to compare with"
        else:
            ranked.append(label)
    g = {label: scores[label]["geo_mean_rms_vs_pd"] for label in ranked}
    ranked.sort(key=lambda k: (scores[k]["unacceptable"], math.inf if g[k] is None else g[k]))
    return ranked, why


def suite_document(run: SuiteRun, load: tuple[float, float, float] | None = None) -> dict[str, Any]:
    """The content of ``suite.json`` (module docstring); ``load``: the 1-, 5-, 15-minute load averages
    at the end (how loaded the machine was: the wall time depends on it, the results do not)."""
    results = results_table(run)
    names = [t.name for t in run.tasks]
    scores = score(results, names)
    for label, s in scores.items():
        s["worst_task"] = worst_task(results[label], names)
    order, why = ranking(scores)
    full = [t.name for t in TASKS]
    return _clean({
        "version": SUITE_VERSION,
        "status": "interrupted" if run.interrupted else "ok",
        "complete": names == full,
        "tasks": [{"name": t.name, "category": t.category, "scenario": t.scenario, "overrides": list(t.overrides),
                   "description": t.description, "command": t.command()} for t in run.tasks],
        "categories": list(dict.fromkeys(t.category for t in run.tasks)),
        "kinds": dict(run.kinds),
        "tuned": {label: tk.document(run.tasks) for label, tk in run.tuned.items()},
        "baseline": BASELINE,
        "results": results,
        "score": scores,
        "ranking": order,
        "not_ranked": why,
        "ranking_rule": RANKING_RULE,
        "timing": {"wall_s": run.wall_s, "cpu_s": run.cpu_s, "cpus": os.cpu_count(), "executor": run.executor,
                   "load_average": list(load) if load is not None else None},
    })


def worst_task(results: Mapping[str, Mapping[str, Any]], task_names: Sequence[str]) -> str | None:
    """A kind's worst task (its ``results[label]``): a physically unacceptable one if any (the largest
    rms_vs_pd among them), else the largest rms_vs_pd; cells cut short are never picked; None if none."""
    done = [t for t in task_names if finished(results[t])]
    if not done:
        return None

    def badness(t: str) -> tuple[bool, float]:
        r = results[t].get("rms_vs_pd")
        return (results[t].get("acceptable") is not True, -math.inf if r is None else float(r))

    return max(done, key=badness)


def format_scorecard(doc: Mapping[str, Any]) -> str:
    """The scorecard printed on stdout: one row per kind in ranking order (the kinds not ranked after,
    with why): its physically unacceptable tasks beside its geo-mean rms/pd over the acceptable ones."""
    n = len(doc["tasks"])
    rows = [f"suite {doc['version']}: {n} tasks in {len(doc['categories'])} categories"
            + ("" if doc.get("complete") else " (a subset of the suite)")
            + ("; INTERRUPTED" if doc.get("status") != "ok" else ""),
            f"{'rank':>4}  {'kind':<18} {'physically unacceptable':>24}  {'geo-mean rms/pd (acceptable tasks)':>34}"]
    for i, k in enumerate(doc["ranking"]):
        s = doc["score"][k]
        g = s["geo_mean_rms_vs_pd"]
        rows.append(f"{i + 1:>4}  {k:<18} {str(s['unacceptable']) + ' of ' + str(n):>24}  "
                    f"{'-' if g is None else f'{g:.3g}':>34}")
    for k, why in doc["not_ranked"].items():
        rows.append(f"{'-':>4}  {k:<18} not ranked: {why}")
    for label, t in (doc.get("tuned") or {}).items():
        for tune in t["tunes"]:
            values = ", ".join(f"{k}={'rule' if v is None else f'{v:.4g}'}" for k, v in tune["params"].items())
            on = "the nominal model" if tune["on"] == "nominal" else "the plant's truth"
            if tune.get("tune_tasks"):
                on += f" over the tasks {', '.join(tune['tune_tasks'])}"
            rows.append(f"{label}: on the tasks of {tune['scenario']}, tuned on {on} ({values}; {tune['source']})")
    return "\n".join(rows)
