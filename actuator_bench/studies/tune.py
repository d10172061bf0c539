"""Tuning a controller kind's declared keys with Optuna's TPE: the study behind ``actuator-bench tune``.

What is tuned: the keys the kind declares tunable (:attr:`actuator_bench.control.base.Kind.tunable`, read
from the registry), in their declared ranges (log scale where the :class:`~actuator_bench.control.base.Tunable`
says so), or a subset of them (``keys``). The first trial runs the scenario's own values (its defaults;
a null key keeps the kind's own rule). Each later trial is asked of ``optuna.samplers.TPESampler(seed=seed)``.

What a trial is scored on (``on``):

* ``nominal`` (the default): the plant **built from the nominal model** (:func:`nominal_plant`): the inertias,
  eq (2) friction and the backlash of ``nominal.*``, the nameplate (gear ratio, motor count, the drive and its
  torque, voltage and current limits; a DC-motor drive's peak torque then Kt*current_limit with the nominal Kt)
  and the ratings of the scenario; what the nominal model does not
  describe is absent (no contact damping, no wear, no LuGre bristles, no cogging, thermal model, spread,
  faults; the drive's inductance and back-EMF constant at their defaults). The tuner then never sees a
  plant value the designer does not claim to know.
* ``plant``: the scenario as given, its plant as simulated: that is tuning on the plant's truth, and the
  outputs say so.

The objective is the rms tracking error [rad] of the judged window (``metrics.rms_error``) subject to the
judge's physical acceptability: a trial is ranked by (acceptable first, then rms error, then trial number),
so an unacceptable or diverged trial never wins while any trial is acceptable; ``best`` is null when none is.
Optuna is told the same: the rms error as the value, ``acceptable`` as a constraint (0 feasible, 1 not).

Robust mode (``random`` with ``n`` draws, ``plant.*`` keys only): every trial runs the same ``n`` plant draws
(seeded by ``seed``, drawn once, on :func:`actuator_bench.runs.batch.run_batch`); its value is the largest
rms error of the draws (``worst``) or their 90th percentile (``q90``, numpy's linear interpolation), and it
is acceptable only when every draw is. The nominal model is never drawn: the controller believes the same.

Multi-task mode (``tasks``: ``all`` or names of the suite's tasks, :data:`actuator_bench.runs.suite.TASKS`, built on
the scenario tuned): every trial runs the scenario under each task's overrides, its references, durations,
sensors and scoring windows; its value is the **geo-mean** of the tasks' rms errors (``geomean``: the ranking
the suite's geo-mean of rms/pd gives, pd's rms being the same in every trial), and it is acceptable only when
every task is. On ``nominal`` a task's ``plant.*`` overrides that the nominal model does not describe (its
faults, its mismatched friction or inertia, a LuGre plant, a motor spread) are dropped, the nameplate ones
(``plant.motors.drive``, ...) kept, and tasks that become the same simulation are run once
(``tune.json``'s ``tasks`` says what each became). The scenario's own ``--set`` overrides apply after a task's
and replace a task's value of the same key.

Outputs (:func:`write_tune`): ``tune.json``, ``trials.csv``, ``history.png``, ``tuned.yaml``. ``tuned.yaml``
is the scenario **as given** (its plant, its nominal) with the best trial's values: what would be deployed;
``tune.json``'s ``tuned_yaml`` holds its rms error and verdict from a final run of exactly that file, which
``actuator-bench run tuned.yaml`` reproduces to the bit, beside the defaults on the same scenario.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config.scenario import Scenario, load_scenario, scenario_from_dict
from ..config.yamlio import parse_yaml
from ..control.base import Tunable
from ..control.registry import REGISTRY, compared_kinds
from ..errors import ScenarioError, did_you_mean
from ..outputs.files import atomic_path, atomic_write_text
from ..runs.batch import run_batch
from ..runs.runner import run_scenario
from ..runs.stop import StopRequest
from ..runs.suite import TASKS, geo_mean, select_tasks
from ..runs.sweep import parse_sweep

__all__ = ["ON", "OBJECTIVES", "GEOMEAN", "TUNE_OUTPUTS", "NAMEPLATE_KEYS", "Q90", "TunePlan", "TuneResult", "Trial",
           "tunable_keys", "tunables_table", "nominal_plant", "plan_tune", "run_tune", "tuned_scenario", "rank_key",
           "tune_document", "write_tune", "write_history"]

#: what a trial is simulated on: the plant built from the nominal model, or the scenario's plant as given
ON = ("nominal", "plant")
#: the robust objectives over the plant draws of one trial
OBJECTIVES = ("worst", "q90")
#: the quantile of ``q90`` [-]
Q90 = 0.9
#: the objective of multi-task mode: the geo-mean of the tasks' rms errors
GEOMEAN = "geomean"
#: what ``tune`` writes into ``--out`` (and replaces there)
TUNE_OUTPUTS = ("tune.json", "trials.csv", "history.png", "tuned.yaml")
#: the plant keys (dotted under ``plant.``) the nominal plant keeps from the scenario: the nameplate and the
#: ratings the judge checks; every other plant value comes from ``nominal.*`` or is absent
NAMEPLATE_KEYS = ("gear_ratio", "motors.count", "motors.torque_limit", "motors.drive", "motors.supply_voltage",
                  "motors.current_limit", "ratings")


def tunable_keys(kind: str) -> tuple[Tunable, ...]:
    """The keys registered kind ``kind`` declares tunable (refused: an unknown kind, an experiment, a plug-in,
    a kind without tunable keys; :class:`ScenarioError` for ``--kind``)."""
    tunable_kinds = [k for k in compared_kinds() if REGISTRY[k].tunable]
    if kind not in REGISTRY:
        raise ScenarioError("--kind", kind, f"a built-in kind with tunable keys ({', '.join(tunable_kinds)}; a plug-in "
                            "declares none)", did_you_mean(kind, tunable_kinds))
    k = REGISTRY[kind]
    if k.experiment or not k.tunable:
        why = "an experiment tracks no reference" if k.experiment else "it declares no tunable keys"
        raise ScenarioError("--kind", kind, f"a kind with tunable keys ({', '.join(tunable_kinds)}): {why}")
    return k.tunable


def tunables_table() -> str:
    """The Markdown table of every tracking kind's tunable keys and ranges (docs/tune.md holds it; a test keeps the
    two equal)."""
    lines = ["| kind | tunable keys (under `controller.`), range [their units], scale |", "|---|---|"]
    for name in compared_kinds():
        ts = REGISTRY[name].tunable
        if ts:
            keys = ", ".join(f"`{t.key}` {t.low:g}–{t.high:g}{' (log)' if t.log else ''}" for t in ts)
            lines.append(f"| `{name}` | {keys} |")
    return "\n".join(lines) + "\n"


def _select(tunables: tuple[Tunable, ...], keys: Sequence[str] | None) -> tuple[Tunable, ...]:
    if not keys:
        return tunables
    by_key = {t.key: t for t in tunables}
    out: list[Tunable] = []
    for given in keys:
        key = given.strip().removeprefix("controller.")
        if key not in by_key:
            raise ScenarioError("--keys", given, f"tunable keys of the kind ({', '.join(by_key)})",
                                did_you_mean(key, list(by_key)))
        if by_key[key] in out:
            raise ScenarioError("--keys", given, "each key once")
        out.append(by_key[key])
    return tuple(out)


def _get(mapping: Mapping[str, Any], dotted: str) -> Any:
    node: Any = mapping
    for part in dotted.split("."):
        node = node[part]
    return node


def nominal_plant(raw: Mapping[str, Any]) -> dict[str, Any]:
    """The ``plant`` section built from the nominal model of the resolved scenario mapping ``raw`` (its
    ``nominal`` section explicit, its ``plant`` section complete): the module docstring's ``on = nominal``.

    >>> from actuator_bench.config.scenario import load_scenario
    >>> from actuator_bench.config.yamlio import parse_yaml
    >>> raw = parse_yaml(load_scenario("paper_simulation", ["nominal.load_inertia=12.0",
    ...                                                     "plant.backlash.damping=3.0"]).to_yaml())
    >>> p = nominal_plant(raw)
    >>> p["load_inertia"], p["backlash"], p["friction"]["model"]
    (12.0, {'half_width': 0.01, 'stiffness': 10000.0}, 'tustin')
    """
    p, n = raw["plant"], raw["nominal"]
    motors: dict[str, Any] = {"rotor_inertia": n["motors"]["rotor_inertia"]}
    out: dict[str, Any] = {"load_inertia": n["load_inertia"], "reducer_inertia": n["reducer_inertia"], "motors": motors}
    for key in NAMEPLATE_KEYS:
        parts = key.split(".")
        (motors if parts[0] == "motors" else out)[parts[-1]] = copy.deepcopy(_get(p, key))
    if p["motors"]["drive"] != "torque":   # the drive conversion's constants, as the designer believes them
        motors["resistance"] = n["motors"]["resistance"]
        motors["torque_constant"] = n["motors"]["torque_constant"]
        # a dcmotor's peak torque is Kt*current_limit: with the nominal Kt, from the current limit
        motors["torque_limit"] = None
    f = n["friction"]
    out["friction"] = {"model": "tustin", **{k: f[k] for k in ("coulomb", "stiction", "viscous", "stribeck")}}
    out["backlash"] = {k: n["backlash"][k] for k in ("half_width", "stiffness")}
    return out


def _trial_mapping(given: Mapping[str, Any], on: str) -> dict[str, Any]:
    """The mapping a trial starts from: a copy of the resolved scenario mapping ``given``; on ``nominal`` its plant
    built from its nominal model (:func:`nominal_plant`) and its description saying so."""
    tuning = copy.deepcopy(dict(given))
    if on == "nominal":
        tuning["plant"] = nominal_plant(given)
        tuning["description"] = f"{given.get('description') or ''} [plant built from the nominal model]".strip()
    return tuning


def _under(key: str, prefix: str) -> bool:
    return key == prefix or key.startswith(prefix + ".")


@dataclass
class TunePlan:
    """Everything a tune needs, checked before anything runs (:func:`plan_tune`)."""

    scenario: Scenario                  # the scenario as given, with controller.kind = kind (tuned.yaml's base)
    given: dict[str, Any]               # its resolved mapping (nominal explicit)
    tuning: dict[str, Any]              # the mapping each trial starts from (on nominal: the nominal plant)
    kind: str
    keys: tuple[Tunable, ...]
    trials: int
    seed: int
    on: str
    random: tuple[str, ...] = ()
    draws: list[list[str]] = field(default_factory=lambda: [[]])
    objective: str = "rms"
    defaults: dict[str, Any] = field(default_factory=dict)
    overrides: tuple[str, ...] = ()     # the --set overrides of the scenario as given
    tasks: list[dict[str, Any]] = field(default_factory=list)   # multi-task mode: what each task became
    draw_steps: list[int] = field(default_factory=list)         # control steps of each draw (multi-task mode)
    draw_bases: list[dict[str, Any]] = field(default_factory=list)  # multi-task mode: each draw's whole mapping

    @property
    def steps_per_trial(self) -> int:
        """Control steps of one trial (every draw) [-]: the unit of the progress reports."""
        if self.draw_steps:
            return sum(self.draw_steps)
        return self.scenario.sim.n_control * len(self.draws)


def plan_tune(source: str | Path, overrides: Sequence[str], kind: str, keys: Sequence[str] | None = None,
              trials: int = 24, seed: int = 0, on: str = "nominal", random: Sequence[str] = (), n: int | None = None,
              objective: str | None = None, tasks: str | None = None) -> TunePlan:
    """Check every option and build the plan; each refusal is one :class:`ScenarioError` naming the option.

    ``source``/``overrides``: the scenario and ``--set`` (a tuned key set there is trial 0's value); ``kind`` the
    kind tuned (``controller.kind`` of every trial); ``keys`` a subset of its tunable keys (None: all);
    ``trials`` >= 1; ``seed`` the sampler's (and the draws') seed; ``on`` one of :data:`ON`;
    ``random``/``n``/``objective`` the robust mode (``plant.*`` keys, ``n`` >= 1 draws, one of
    :data:`OBJECTIVES`, default ``worst``); ``tasks`` the multi-task mode (``all`` or ``"a,b"``: suite tasks built
    on ``source``, a built-in base; not with ``random``).
    """
    tunables = _select(tunable_keys(kind), keys)
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ScenarioError("--trials", trials, "an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError("--seed", seed, "an integer >= 0")
    if on not in ON:
        raise ScenarioError("--on", on, " or ".join(ON), did_you_mean(on, ON))
    if not random:
        for flag, value in (("--n", n), ("--objective", objective)):
            if value is not None:
                raise ScenarioError(flag, value, "--random KEY=normal(mu,sd)|uniform(a,b) (it applies to the plant draws only)")
    elif objective is not None and objective not in OBJECTIVES:
        raise ScenarioError("--objective", objective, " or ".join(OBJECTIVES), did_you_mean(objective, OBJECTIVES))
    if tasks is not None and random:
        raise ScenarioError("--tasks", tasks, "either --tasks (the suite's tasks) or --random (plant draws), not both")
    for a in overrides:
        key = a.split("=", 1)[0].strip()
        if key == "controller.kind" or key == "controller":
            raise ScenarioError("--set", a, "--kind KIND names the kind tuned (not --set controller.kind)")
        if on == "nominal" and _under(key, "plant") and not any(_under(key, "plant." + k) for k in NAMEPLATE_KEYS):
            raise ScenarioError("--set", a, "with --on nominal, a nominal.* key (the plant is built from the nominal "
                                "model; only the nameplate plant." + ", plant.".join(NAMEPLATE_KEYS) + " is kept), or "
                                "--on plant")
    sc = load_scenario(source, [*overrides, f"controller.kind={kind}"], (kind,))
    given = parse_yaml(sc.to_yaml())
    tuning = _trial_mapping(given, on)
    if on == "nominal":
        try:
            scenario_from_dict(tuning)
        except ScenarioError as exc:
            raise ScenarioError(exc.key, exc.value, f"{exc.expected} (in the plant built from the nominal model; "
                                "or tune with --on plant)") from None
    draws: list[list[str]] = [[]]
    if random:
        for r in random:
            key = r.split("=", 1)[0].strip()
            if not key.startswith("plant."):
                raise ScenarioError("--random", r, "a plant.* key (robust tuning draws the plant; the nominal model "
                                    "and the controller stay)")
            if key.startswith("plant.faults"):
                raise ScenarioError("--random", r, "a float-valued plant.* key other than plant.faults")
        spec = parse_sweep([], list(random), 0 if n is None else n, seed)
        draws = spec.variants
        for i, d in enumerate(draws):
            try:
                scenario_from_dict(tuning, d)
            except ScenarioError as exc:
                where = "the plant built from the nominal model" if on == "nominal" else "the scenario's plant"
                raise ScenarioError(exc.key, exc.value, f"{exc.expected} (draw {i} of --random, on {where})") from None
    if sc.plant.faults and (on == "plant" or random):
        raise ScenarioError("plant.faults", f"{len(sc.plant.faults)} entries", "[] to tune on the plant (the trials run "
                            "on mujoco.batch, which simulates no scheduled faults); or --on nominal")
    defaults = {t.key: _lookup(sc.controller, t.key) for t in tunables}
    plan = TunePlan(sc, given, tuning, kind, tunables, trials, seed, on, tuple(random), draws,
                    (objective or "worst") if random else "rms", defaults, tuple(overrides))
    if tasks is not None:
        _plan_tasks(plan, str(source), tasks)
    return plan


def _plan_tasks(plan: TunePlan, source: str, names: str) -> None:
    """Multi-task mode: one draw per distinct simulation the tasks give (the module docstring)."""
    if not names.strip():
        raise ScenarioError("--tasks", names, "all, or comma-separated task names of the suite")
    chosen = tuple(t for t in TASKS if t.scenario == source) if names.strip() == "all" else select_tasks(names)
    if not chosen:
        bases = ", ".join(dict.fromkeys(t.scenario for t in TASKS))
        raise ScenarioError("--tasks", names, f"tasks built on the scenario tuned; {source!r} is no task's base "
                            f"(the bases: {bases})")
    draws: list[list[str]] = []
    records: list[dict[str, Any]] = []
    mine = {o.split("=", 1)[0].strip() for o in plan.overrides}    # the scenario's own --set wins over a task's
    for task in chosen:
        if task.scenario != source:
            raise ScenarioError("--tasks", task.name, f"a task built on the scenario tuned, {source} (task {task.name} "
                                f"is built on {task.scenario}: tune that base with its own tasks)")
        kept: list[str] = []
        dropped: list[str] = []
        for o in task.overrides:
            key = o.split("=", 1)[0].strip()
            plant_only = _under(key, "plant") and not any(_under(key, "plant." + k) for k in NAMEPLATE_KEYS)
            (dropped if plan.on == "nominal" and plant_only else kept).append(o)
            if plan.on == "plant" and _under(key, "plant.faults"):
                raise ScenarioError("--tasks", task.name, "tasks without plant.faults to tune --on plant (the trials "
                                    "run on mujoco.batch, which simulates no scheduled faults); or --on nominal")
        replaced = [o for o in kept if o.split("=", 1)[0].strip() in mine]
        kept = [o for o in kept if o not in replaced]
        draw = [*kept, *plan.overrides]
        record: dict[str, Any] = {"name": task.name, "overrides": kept, "dropped": dropped}
        if replaced:
            record["replaced_by_set"] = replaced
        where = "the plant built from the nominal model" if plan.on == "nominal" else "the scenario's plant"
        try:
            # the task as given (its nameplate may differ from the scenario's: a drive), then its nominal plant
            raw = _trial_mapping(parse_yaml(load_scenario(source, [*draw, f"controller.kind={plan.kind}"],
                                                          (plan.kind,)).to_yaml()), plan.on)
            sc = scenario_from_dict(raw)
        except ScenarioError as exc:
            raise ScenarioError(exc.key, exc.value, f"{exc.expected} (task {task.name} of --tasks, on {where})") from None
        same = [i for i, b in enumerate(plan.draw_bases) if b == raw]    # the same simulation: run once
        if same:
            record["same_as"] = next(r["name"] for r in records if r.get("draw") == same[0])
            records.append(record)
            continue
        record["draw"] = len(draws)
        draws.append(draw)
        records.append(record)
        plan.draw_bases.append(raw)
        plan.draw_steps.append(sc.sim.n_control)
    plan.draws, plan.tasks, plan.objective = draws, records, GEOMEAN


def _lookup(obj: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


@dataclass
class Trial:
    """One trial: its ``params`` (key under ``controller.`` -> value; null: the kind's own rule), ``rms_error``
    (the objective [rad]: the run's, or the worst/q90 over the draws), ``acceptable``, ``status`` (``ok``,
    ``diverged``, ``unacceptable``, ``interrupted``), ``violations`` (the first draw's that has any) and the
    per-draw rms errors in robust mode."""

    number: int
    params: dict[str, Any]
    rms_error: float
    acceptable: bool
    status: str
    violations: list[str]
    draws_rms: list[float] | None = None
    draws_acceptable: int | None = None
    draws_unacceptable: list[int] | None = None     # the draws (tasks' simulations) that were not acceptable

    @property
    def finished(self) -> bool:
        """Not cut short by a stop request: a trial that can be ranked."""
        return self.status != "interrupted"

    def doc(self) -> dict[str, Any]:
        out: dict[str, Any] = {"number": self.number, "params": self.params, "rms_error": _num(self.rms_error),
                               "acceptable": self.acceptable, "status": self.status, "violations": self.violations}
        if self.draws_rms is not None:
            out["draws_rms_error"] = [_num(v) for v in self.draws_rms]
            out["draws_acceptable"] = self.draws_acceptable
            out["draws_unacceptable"] = self.draws_unacceptable
        return out


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def rank_key(t: Trial) -> tuple[bool, float, int]:
    """How trials are ranked: acceptable first, then the smaller rms error, then the earlier trial."""
    return (not t.acceptable, t.rms_error if math.isfinite(t.rms_error) else math.inf, t.number)


@dataclass
class TuneResult:
    """The trials in order, the best (None: no finished acceptable trial), the final runs of tuned.yaml."""

    plan: TunePlan
    trials: list[Trial]
    best: Trial | None
    stopped: str | None = None          # the signal's name when a stop request ended the study
    wall_time_s: float = 0.0
    tuned: dict[str, Any] | None = None     # the final run of tuned.yaml and of the defaults on the same scenario

    @property
    def finished(self) -> list[Trial]:
        return [t for t in self.trials if t.finished]


def _overrides(params: Mapping[str, Any]) -> list[str]:
    return [f"controller.{k}={v!r}" for k, v in params.items() if v is not None]


def _score(plan: TunePlan, number: int, params: dict[str, Any], metrics: list[dict[str, Any]]) -> Trial:
    if any(m.get("status") == "interrupted" for m in metrics):
        return Trial(number, params, math.nan, False, "interrupted", [])
    rms = [float(m.get("rms_error", math.nan)) for m in metrics]
    rms = [v if v is not None and math.isfinite(v) else math.inf for v in rms]
    ok = [m.get("acceptable") is True for m in metrics]
    violations = next((list(m.get("violations") or []) for m in metrics if m.get("violations")), [])
    diverged = any(m.get("status") == "diverged" for m in metrics)
    if plan.objective == "q90":
        value = float(np.percentile(np.array(rms), 100 * Q90)) if all(map(math.isfinite, rms)) else math.inf
    elif plan.objective == GEOMEAN:     # the suite's geo-mean (NaN for a non-finite or zero error: never better)
        g = geo_mean(rms)
        value = g if math.isfinite(g) else math.inf
    else:
        value = max(rms)
    status = "diverged" if diverged else "ok" if all(ok) else "unacceptable"
    robust = plan.objective != "rms"
    return Trial(number, params, value, all(ok), status, violations,
                 rms if robust else None, sum(ok) if robust else None,
                 [i for i, a in enumerate(ok) if not a] if robust else None)


def run_tune(plan: TunePlan, progress: Callable[[float, float], None] | None = None,
             stop: StopRequest | None = None, nthread: int | None = None) -> TuneResult:
    """Run the study of ``plan``: trial 0 the defaults, then TPE; trials one after the other (each trial's draws
    together on one batch). A stop request ends the trial running (status ``interrupted``, never ranked) and the
    study; ``best`` is chosen from the finished trials only. Then the final runs of tuned.yaml and of the
    defaults on the scenario as given (skipped after a stop)."""
    try:
        import optuna
    except ImportError:
        raise ScenarioError("tune", "optuna", "the optional dependency: pip install 'actuator-bench[tune]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    stop = stop if stop is not None else StopRequest()
    t0 = time.perf_counter()
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=plan.seed))
    trials: list[Trial] = []
    per = plan.steps_per_trial
    total = per * plan.trials
    for number in range(plan.trials):
        if stop.requested:
            break
        if number == 0:   # the defaults: the values that lie in the ranges are told to the sampler
            fixed = {t.key: float(plan.defaults[t.key]) for t in plan.keys if plan.defaults[t.key] is not None
                     and t.low <= float(plan.defaults[t.key]) <= t.high}
            study.enqueue_trial(fixed)
        ot = study.ask()
        if number == 0:
            for t in plan.keys:
                if t.key in fixed:
                    ot.suggest_float(t.key, t.low, t.high, log=t.log)
            params = dict(plan.defaults)
        else:
            params = {t.key: ot.suggest_float(t.key, t.low, t.high, log=t.log) for t in plan.keys}
        if plan.draw_bases:     # multi-task mode: each task's whole mapping
            scs = [scenario_from_dict(base, _overrides(params)) for base in plan.draw_bases]
        else:
            scs = [scenario_from_dict(plan.tuning, _overrides(params) + d) for d in plan.draws]

        def report(k: float, n: float, _base: int = number * per) -> None:
            if progress is not None and n > 0:
                progress(_base + per * k / n, total)
        metrics = [r.metrics for r in run_batch(scs, nthread=nthread, progress=report, stop=stop)]
        trial = _score(plan, number, params, metrics)
        trials.append(trial)
        if not trial.finished:
            study.tell(ot, state=optuna.trial.TrialState.FAIL)
            break
        ot.set_constraint("acceptable", 0.0 if trial.acceptable else 1.0)
        study.tell(ot, trial.rms_error)
    done = [t for t in trials if t.finished and t.acceptable]
    best = min(done, key=rank_key) if done else None
    result = TuneResult(plan, trials, best, stop.signal_name if stop.requested else None)
    if best is not None and not stop.requested:
        result.tuned = _final_runs(plan, best, stop)
    result.wall_time_s = time.perf_counter() - t0
    return result


def tuned_scenario(plan: TunePlan, best: Trial) -> Scenario:
    """tuned.yaml's scenario: the scenario as given with ``best``'s values (and the tuned name)."""
    raw = copy.deepcopy(plan.given)
    raw["name"] = f"{plan.scenario.name}_tuned"
    return scenario_from_dict(raw, _overrides(best.params))


def _final_runs(plan: TunePlan, best: Trial, stop: StopRequest) -> dict[str, Any] | None:
    """tuned.yaml and the defaults, each run once as ``run`` does (runs.runner.run_scenario)."""
    out: dict[str, Any] = {}
    for name, sc in (("tuned", tuned_scenario(plan, best)),
                     ("defaults", scenario_from_dict(plan.given, _overrides(plan.defaults)))):
        m = run_scenario(sc, stop=stop).metrics
        if m.get("status") == "interrupted":
            return None
        out[name] = {"rms_error": _num(float(m.get("rms_error", math.nan))), "acceptable": m.get("acceptable") is True,
                     "status": m.get("status"), "violations": list(m.get("violations") or [])}
    return out


def _tunables_doc(plan: TunePlan) -> list[dict[str, Any]]:
    return [{"key": f"controller.{t.key}", "low": t.low, "high": t.high, "log": t.log,
             "default": plan.defaults[t.key]} for t in plan.keys]


def tune_document(res: TuneResult) -> dict[str, Any]:
    """``tune.json``: the set-up (kind, keys and ranges, sampler, seed, objective, what the trials ran on), the
    ``best`` trial, every trial, the final runs of tuned.yaml, how it ended."""
    import optuna

    plan = res.plan
    on = ("nominal: the plant built from the scenario's nominal model (the tuner never simulated the scenario's "
          "plant)" if plan.on == "nominal" else "plant: the scenario's plant as simulated (tuned on the plant's truth)")
    objective = {"rms": "rms_error of the run", "worst": "the largest rms_error of the plant draws",
                 "q90": f"the {int(100 * Q90)}th percentile (numpy, linear) of the plant draws' rms_error",
                 GEOMEAN: "the geo-mean of the rms_error of the tasks' distinct simulations (tasks)"}[plan.objective]
    doc: dict[str, Any] = {
        "scenario": plan.scenario.name,
        "overrides": list(plan.overrides),
        "kind": plan.kind,
        "tunable": _tunables_doc(plan),
        "sampler": f"optuna.samplers.TPESampler(seed={plan.seed}) (optuna {optuna.__version__}); trial 0: the "
                   "scenario's values (null: the kind's own rule)",
        "seed": plan.seed,
        "trials_requested": plan.trials,
        "on": plan.on,
        "on_means": on,
        "objective": plan.objective,
        "objective_means": objective + ", subject to acceptability: acceptable trials rank first (an unacceptable or "
                           "diverged trial never wins), then the smaller value, then the earlier trial"
                           + ("; a trial is acceptable only when every draw is" if plan.random else "")
                           + ("; a trial is acceptable only when every task is" if plan.tasks else ""),
        "random": list(plan.random),
        "draws": plan.draws if plan.random or plan.tasks else [],
        "tasks": plan.tasks,
        "best": None if res.best is None else res.best.doc(),
        "defaults": res.trials[0].doc() if res.trials else None,
        "trials": [t.doc() for t in res.trials],
        "tuned_yaml": res.tuned,
        "tuned_yaml_means": "tuned.yaml (the scenario as given, its own plant and nominal, with the best trial's "
                            "values) and the defaults on the same scenario, each run once: actuator-bench run "
                            "tuned.yaml reproduces 'tuned' to the bit",
        "stopped": res.stopped,
        "finished_trials": len(res.finished),
        "wall_time_s": res.wall_time_s,
    }
    if res.stopped is not None:
        doc["stopped_means"] = (f"stopped by {res.stopped} after {len(res.finished)} finished trials; the trial "
                                "running then is marked interrupted and never ranked; no final runs of tuned.yaml")
    return doc


def write_tune(out: Path, res: TuneResult) -> list[Path]:
    """Write tune.json, trials.csv, history.png and (when there is a best trial) tuned.yaml into ``out``,
    each atomically; returns what was written."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "tune.json", out / "trials.csv", out / "history.png"]
    atomic_write_text(out / "tune.json", json.dumps(tune_document(res), indent=2) + "\n")
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    keys = [t.key for t in res.plan.keys]
    w.writerow(["number", *(f"controller.{k}" for k in keys), "rms_error", "acceptable", "status", "violations"])
    for t in res.trials:
        w.writerow([t.number, *("" if t.params[k] is None else repr(t.params[k]) for k in keys), repr(t.rms_error),
                    t.acceptable, t.status, "; ".join(t.violations)])
    atomic_write_text(out / "trials.csv", fh.getvalue())
    write_history(out / "history.png", res)
    if res.best is not None:
        sc = tuned_scenario(res.plan, res.best)
        head = (f"# tuned by actuator-bench tune: kind {res.plan.kind}, {len(res.finished)} trials, seed {res.plan.seed}, "
                f"on {res.plan.on}, objective {res.plan.objective}; best trial {res.best.number}\n")
        atomic_write_text(out / "tuned.yaml", head + sc.to_yaml())
        written.append(out / "tuned.yaml")
    return written


def write_history(path: Path, res: TuneResult) -> None:
    """``history.png``: each finished trial's value (o acceptable, x not), the best acceptable so far, the defaults."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 4.2))
    fin = res.finished
    ok = [t for t in fin if t.acceptable and math.isfinite(t.rms_error)]
    bad = [t for t in fin if not t.acceptable and math.isfinite(t.rms_error)]
    what = {"rms": "rms_error [rad]", GEOMEAN: "geo-mean rms_error of the tasks [rad]"}.get(
        res.plan.objective, f"{res.plan.objective} rms_error of the draws [rad]")
    if ok:
        ax.plot([t.number for t in ok], [t.rms_error for t in ok], "o", color="C0", label="acceptable trial")
        run, xs, ys = math.inf, [], []
        for t in fin:
            if t.acceptable and t.rms_error < run:
                run = t.rms_error
            if math.isfinite(run):
                xs.append(t.number)
                ys.append(run)
        ax.step(xs, ys, where="post", color="C2", label="best acceptable so far")
    if bad:
        ax.plot([t.number for t in bad], [t.rms_error for t in bad], "x", color="C3", label="physically unacceptable")
    if fin and fin[0].number == 0 and math.isfinite(fin[0].rms_error):
        ax.axhline(fin[0].rms_error, color="0.5", ls="--", lw=0.8, label="trial 0 (the defaults)")
    if ok or bad:
        vals = [t.rms_error for t in ok + bad]
        if min(vals) > 0 and max(vals) / min(vals) > 20:
            ax.set_yscale("log")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    else:
        ax.text(0.5, 0.5, "no finished trial with a finite rms error", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("trial")
    ax.set_ylabel(what)
    ax.set_title(f"tune {res.plan.scenario.name} --kind {res.plan.kind} (on {res.plan.on}, seed {res.plan.seed})")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    with warnings.catch_warnings(), atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
