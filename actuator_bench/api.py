"""The public Python API: load a scenario, run it with a built-in, plug-in or hand-written controller,
compare controllers, sweep parameters. Every run is judged (``acceptable``/``violations``).

Exported from the package (``import actuator_bench as ab``): :func:`load_scenario`, :func:`run`,
:func:`compare`, :func:`sweep` and their results :class:`Result`, :class:`CompareResult`,
:class:`SweepResult`. The user's guide, with examples the test suite runs, is ``docs/api.md``.

A controller handed over in Python (``run(sc, controller=...)``, or a value of ``compare``'s mapping)
is a **factory** - a class or function called with the one
:class:`~actuator_bench.control.base.ControllerContext` of the scenario - or an **instance** (an
object with ``update``), used as it is. Either way it is a plug-in
(:mod:`actuator_bench.control.plugins`): fed :class:`~actuator_bench.control.sensors.Measurement` records only,
its command clipped by the drive, its run judged like any other. The run's scenario records its kind
as ``module:qualname`` of the class or factory (loadable again when that is importable).

Example
-------
>>> import actuator_bench as ab
>>> sc = ab.load_scenario("paper_simulation", ["sim.duration=0.2"])
>>> res = ab.run(sc)
>>> res.acceptable, res.metrics["control_steps"], res.traces["time"].shape
(True, 200, (200,))
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from .config.scenario import Scenario, with_kind
from .config.scenario import load_scenario as _load_scenario
from .config.yamlio import yaml_load
from .control.base import ControllerContext
from .errors import ScenarioError
from .judge.metrics import verdict_line
from .outputs.files import RUN_OUTPUTS, SWEEP_OUTPUTS, clear_compare, clear_outputs, ensure_writable_dir, write_compare, write_run
from .runs.compare import Variant, compare_document, format_table, parse_variants, ranking, run_variants, safe_labels
from .runs.compare import compare as compare_kinds
from .runs.runner import ProgressFn, RunResult, run_scenario
from .runs.stop import StopRequest
from .runs.sweep import SweepSpec, parse_sweep, run_sweep, summarize, write_csv, write_plot, write_summary
from .runs.sweep import _fmt as _fmt_value

#: what may be passed as a controller: a kind (built-in name, import path, file path, entry point),
#: a factory called with the context, or an object with ``update(measurement) -> float``
ControllerLike = str | Callable[[ControllerContext], Any] | Any


def load_scenario(name_or_path: str | Path, overrides: Sequence[str] = (),
                  kinds: Sequence[str] | None = None) -> Scenario:
    """A built-in scenario by name, or a YAML file, with ``KEY=VALUE`` overrides, validated.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        A built-in scenario (``paper_simulation``, ``paper_experiment``) or the path of a UTF-8 YAML
        scenario file. Values are SI (s, rad, N*m, kg*m^2, ...), torques on the output shaft unless a key
        says ``motor``.
    overrides : sequence of str
        ``KEY=VALUE`` strings, exactly as the CLI's ``--set`` (dotted key, YAML-parsed value, validated
        like the file); order does not matter.
    kinds : sequence of str, optional
        The controller kinds the scenario will run: a ``controller.*`` override must be read by one of
        them. Default: its own ``controller.kind``.

    Returns
    -------
    Scenario
        The resolved scenario (every default filled in, the nominal model fixed to the plant as written
        before the overrides unless ``nominal.*`` is set).

    Raises
    ------
    ScenarioError
        Bad input: an unknown key, a wrong type, NaN/inf or an out-of-range value (one line naming the
        key, the value and what is allowed).
    """
    return _load_scenario(name_or_path, list(overrides), None if kinds is None else tuple(kinds))


class Result:
    """One judged run, as :func:`run` returns it.

    ``scenario``, ``traces`` (name -> array, one row per control period, SI, the names of
    ``traces.npz``), ``metrics`` (those of ``metrics.json``), the verdict ``acceptable`` and
    ``violations``, ``status`` (``ok``, ``diverged``, ``interrupted``, ``controller_error``), ``diverged``,
    ``interrupted`` (the stop request that ended it) and ``error`` (the plug-in's failure that stopped
    it), each None otherwise; :meth:`write` writes the run directory.

    Parameters
    ----------
    run : RunResult
        What the runner produced (built by :func:`run`, not by hand).
    """

    def __init__(self, run: RunResult) -> None:
        self.run = run

    @property
    def scenario(self) -> Scenario:
        """The scenario that ran, resolved (a handed-over controller's kind is its ``module:qualname``)."""
        return self.run.scenario

    @property
    def traces(self) -> Mapping[str, Any]:
        """Trace name -> 1-D float array, one sample per recorded control period: the names, units (SI:
        s, rad, rad/s, N*m on the output shaft) and meanings of ``traces.npz`` (a run streamed to disk
        gives lazy columns that slice like arrays)."""
        return self.run.traces

    @property
    def metrics(self) -> dict[str, Any]:
        """The numbers of ``metrics.json``: scores (``rms_error`` [rad], ``u_rms`` [N*m], ...), run facts
        (``control_steps``, ``sim_time_s`` [s], ``status``, ...) and the judge's verdict and its measures."""
        return self.run.metrics

    @property
    def acceptable(self) -> bool:
        """The judge's verdict (:mod:`actuator_bench.judge.metrics`)."""
        return bool(self.run.metrics.get("acceptable"))

    @property
    def violations(self) -> list[str]:
        """Why the run is unacceptable, one line each (empty when acceptable)."""
        return list(self.run.metrics.get("violations") or [])

    @property
    def status(self) -> str:
        """How the run ended: ``ok``, ``diverged``, ``interrupted`` or ``controller_error``."""
        return str(self.run.metrics.get("status"))

    @property
    def diverged(self) -> Any:
        """The :class:`~actuator_bench.errors.SimulationDiverged` that ended the run (when and why), or None."""
        return self.run.diverged

    @property
    def interrupted(self) -> Any:
        """The :class:`~actuator_bench.runs.stop.StopRequest` that ended the run, or None."""
        return self.run.interrupted

    @property
    def error(self) -> Any:
        """The :class:`~actuator_bench.control.plugins.PluginError` of a plug-in controller that failed during the
        run, or None."""
        return self.run.error

    def write(self, directory: str | Path) -> Path:
        """Write the run directory, as ``actuator-bench run`` does.

        ``scenario.yaml``, ``traces.npz`` and ``metrics.json`` are written into ``directory``, each
        atomically (:func:`actuator_bench.outputs.files.write_run`), after removing what an earlier run
        wrote there (other files are left alone).

        Parameters
        ----------
        directory : str or pathlib.Path
            The run directory (created if missing).

        Returns
        -------
        pathlib.Path
            ``directory``.

        Raises
        ------
        ScenarioError
            ``directory`` cannot be a directory (an existing file, a path under a file, not writable).
        """
        out = Path(directory)
        ensure_writable_dir(out, "directory", create=True)
        clear_outputs(out, RUN_OUTPUTS)
        write_run(self.run, out)
        return out

    def __repr__(self) -> str:
        m = self.metrics
        verdict = verdict_line(m)
        return (f"<Result {self.scenario.name} {self.scenario.controller.kind}: rms_error {m.get('rms_error', float('nan')):.6g}"
                f" rad, {verdict}>")


def _kind_of(obj: Any) -> str:
    """``module:qualname`` of a class or factory (of an instance: of its class)."""
    target = obj if (inspect.isclass(obj) or inspect.isfunction(obj) or inspect.ismethod(obj)) else type(obj)
    return f"{getattr(target, '__module__', '?')}:{getattr(target, '__qualname__', type(target).__name__)}"


def _is_factory(obj: Any) -> bool:
    return inspect.isclass(obj) or (callable(obj) and not callable(getattr(obj, "update", None)))


def _resolve(sc: Scenario, controller: ControllerLike) -> tuple[Scenario, Callable[[ControllerContext], Any] | None]:
    """The scenario to run and the factory handed over (None: the scenario's kind builds it)."""
    if controller is None:
        return sc, None
    if isinstance(controller, str):
        return with_kind(sc, controller), None
    if _is_factory(controller):
        factory = controller
    elif callable(getattr(controller, "update", None)):
        instance = controller

        def factory(ctx: ControllerContext) -> Any:
            return instance
    else:
        raise ScenarioError("controller", type(controller).__name__, "a kind (str), a factory called with the "
                            "controller context, or an object with update(measurement) -> float")
    kind = _kind_of(controller)
    return dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind=kind)), factory


#: the kind a scenario is validated for when a controller is handed over in Python (a plug-in: its
#: ``controller.params`` may be set)
_HANDED_OVER = "<python>:controller"


def _kinds_for(controllers: Sequence[ControllerLike]) -> list[str]:
    return [c if isinstance(c, str) else _HANDED_OVER for c in controllers]


def _scenario_of(scenario: Scenario | str | Path, overrides: Sequence[str],
                 kinds: Sequence[str] | None = None) -> Scenario:
    """A :class:`Scenario` as is, or a name/path loaded with ``overrides`` (whose ``controller.*`` keys
    one of ``kinds`` must read; default: the scenario's own kind)."""
    if isinstance(scenario, Scenario):
        if overrides:
            raise ScenarioError("overrides", list(overrides), "none with a Scenario object (load_scenario(name, "
                                "overrides) applies them)")
        return scenario
    return load_scenario(scenario, overrides, kinds)


def run(scenario: Scenario | str | Path, controller: ControllerLike = None, *, overrides: Sequence[str] = (),
        progress: ProgressFn | None = None, stop: StopRequest | None = None) -> Result:
    """Simulate ``scenario`` with a controller and judge the run, as ``actuator-bench run`` does.

    A plug-in that fails inside ``update`` stops the run there: the result holds what was recorded,
    ``status == "controller_error"`` and ``error`` the one-line :class:`~actuator_bench.control.plugins.PluginError`.

    Parameters
    ----------
    scenario : Scenario or str or pathlib.Path
        A :class:`~actuator_bench.config.scenario.Scenario`, or a built-in name or YAML path loaded with
        ``overrides``.
    controller : str or callable or object, optional
        None: the scenario's ``controller.kind``. A kind string (built-in, ``package.module:Name``,
        ``path/to/file.py:Name`` or an entry point). A factory (class or function) called once with the
        scenario's :class:`~actuator_bench.control.base.ControllerContext`. Or an instance with
        ``update(measurement) -> float`` (the output-shaft torque [N*m]), used as is: its state carries
        over between runs (pass a factory to start fresh).
    overrides : sequence of str
        ``KEY=VALUE`` strings as ``--set``, only with a name or path (a ``Scenario`` is already resolved).
    progress : callable, optional
        Called as ``progress(done, total)`` [control steps] every block of control steps.
    stop : StopRequest, optional
        Once requested (e.g. by :func:`actuator_bench.runs.stop.stop_on_signals` on Ctrl-C), the run ends after
        the current control step: ``status == "interrupted"``, what was recorded kept.

    Returns
    -------
    Result
        The judged run: traces, metrics, ``acceptable`` and ``violations``.

    Raises
    ------
    ScenarioError
        Bad input in ``scenario`` or ``overrides`` (one line naming the key).
    PluginError
        A plug-in controller that cannot be loaded or built (a :class:`ScenarioError` too).
    """
    kinds = None if controller is None else _kinds_for([controller])
    sc, factory = _resolve(_scenario_of(scenario, overrides, kinds), controller)
    return Result(run_scenario(sc, progress=progress, controller=factory, stop=stop))


class CompareResult(Mapping[str, Result]):
    """The judged runs of a comparison, by variant label, as :func:`compare` returns it.

    A read-only mapping label -> :class:`Result`, with :attr:`ranking` (the finished acceptable labels,
    best rms_error first; one cut short by a stop is never ranked), :meth:`table` (the text
    ``actuator-bench compare`` prints) and :meth:`write` (``compare.json`` and one run directory per label).

    Parameters
    ----------
    scenario_name : str
        The scenario's ``name`` (``compare.json``'s ``scenario``).
    runs : mapping of str to RunResult
        The runs, by variant label, in the order they ran.
    status : str
        ``ok``, or ``interrupted`` when a stop request ended the comparison (the variants not run are
        absent).
    """

    def __init__(self, scenario_name: str, runs: Mapping[str, RunResult], status: str = "ok") -> None:
        self.scenario_name = scenario_name
        self.status = status      # "interrupted": a stop request ended it (the variants not run are absent)
        self.runs = dict(runs)
        self.results = {k: Result(v) for k, v in self.runs.items()}

    def __getitem__(self, label: str) -> Result:
        return self.results[label]

    def __iter__(self) -> Iterator[str]:
        return iter(self.results)

    def __len__(self) -> int:
        return len(self.results)

    @property
    def ranking(self) -> list[str]:
        """The labels of the acceptable runs, best (smallest) ``rms_error`` first; an unacceptable run is
        never ranked."""
        return ranking(self.runs)

    def table(self) -> str:
        """The comparison table ``actuator-bench compare`` prints: per variant rms/max error [rad], u_rms and
        u_total_variation [N*m], the ratio to ``pd`` and the verdict."""
        return format_table(self.runs)

    def write(self, directory: str | Path) -> Path:
        """Write every variant's run directory and ``compare.json``, as ``actuator-bench compare`` does.

        Each file is written atomically, after removing what an earlier compare wrote there.

        Parameters
        ----------
        directory : str or pathlib.Path
            The compare directory (created if missing); each variant's run goes into ``directory/LABEL/``.

        Returns
        -------
        pathlib.Path
            The path of ``compare.json``.
        """
        out = Path(directory)
        ensure_writable_dir(out, "directory", create=True)
        clear_compare(out, self.runs)
        return write_compare(out, compare_document(self.runs, self.scenario_name, self.status), self.runs)


def compare(scenario: Scenario | str | Path, variants: Sequence[str] | Mapping[str, ControllerLike] | None = None, *,
            overrides: Sequence[str] = (), stop: StopRequest | None = None) -> CompareResult:
    """Run ``scenario`` once per variant, all else equal, and judge each run, as ``actuator-bench compare`` does.

    Parameters
    ----------
    scenario : Scenario or str or pathlib.Path
        A :class:`~actuator_bench.config.scenario.Scenario`, or a built-in name or YAML path loaded with
        ``overrides``.
    variants : sequence of str or mapping of str to controller, optional
        None: every built-in kind but the identification experiment. A sequence of kinds (labels as
        ``actuator-bench compare`` makes them, :func:`actuator_bench.runs.compare.variant_labels`). Or a mapping
        label -> controller (a kind, a factory or an instance, as for :func:`run`; labels made safe as
        directory names by :func:`actuator_bench.runs.compare.safe_labels`).
    overrides : sequence of str
        ``KEY=VALUE`` strings as ``--set``, only with a name or path; a ``controller.*`` key must be read
        by one of the variants' kinds.
    stop : StopRequest, optional
        Once requested, the variant running then ends (status ``interrupted``) and no other starts.

    Returns
    -------
    CompareResult
        The judged runs by label, their ranking and the table; ``status`` ``interrupted`` after a stop.

    Raises
    ------
    ScenarioError
        Bad input in ``scenario``, ``overrides`` or ``variants``.
    PluginError
        A plug-in variant that cannot be loaded or built (every plug-in is built once before the first
        variant runs).
    """
    if isinstance(variants, Mapping):
        items = list(variants.items())
        sc = _scenario_of(scenario, overrides, _kinds_for([c for _, c in items]))
        labels = safe_labels([str(k) for k, _ in items])
        vs = []
        for label, (_, ctrl) in zip(labels, items):
            scv, factory = _resolve(sc, ctrl)
            vs.append(Variant(label, scv, factory))
        runs = run_variants(vs, stop=stop)
    else:
        names = parse_variants(None) if variants is None else list(variants)
        sc = _scenario_of(scenario, overrides, names)
        runs = compare_kinds(sc, names, stop=stop)
    return CompareResult(sc.name, runs, "interrupted" if stop is not None and stop.requested else "ok")


class SweepResult:
    """The judged variants of a sweep, as :func:`sweep` returns it.

    ``keys`` (the swept keys), ``values`` (each variant's values of them), ``overrides`` (each variant's
    ``KEY=VALUE`` list), ``rows`` (each variant's metrics with ``status``, ``kind``, ``acceptable`` and
    ``violations``); :meth:`records` joins values and metrics, :meth:`summary` is ``summary.json``,
    :meth:`write` writes ``sweep.csv``, ``sweep.png`` and ``summary.json``.

    Parameters
    ----------
    spec : SweepSpec
        The variants: swept keys, their values and each variant's overrides.
    rows : list of dict
        Each variant's metrics (SI, as ``metrics.json``) with ``status``, in variant order.
    """

    def __init__(self, spec: SweepSpec, rows: list[dict[str, Any]]) -> None:
        self.spec = spec
        self.rows = rows

    @property
    def keys(self) -> list[str]:
        """The swept scenario keys, as given (``--grid`` keys, then ``--random`` keys)."""
        return list(self.spec.keys)

    @property
    def values(self) -> list[list[Any]]:
        """Each variant's values of :attr:`keys` (SI, as the keys' units say)."""
        return [list(v) for v in self.spec.values]

    @property
    def overrides(self) -> list[list[str]]:
        """Each variant's ``KEY=VALUE`` list: the overrides that reproduce it with ``run``."""
        return [list(v) for v in self.spec.variants]

    def records(self) -> list[dict[str, Any]]:
        """One dict per variant: the swept keys' values, then its metrics.

        Returns
        -------
        list of dict
            Key -> value for the swept keys, then the metrics of ``metrics.json`` with ``status``,
            ``kind``, ``acceptable`` and ``violations``; in variant order.
        """
        return [dict(zip(self.spec.keys, vals)) | row for vals, row in zip(self.spec.values, self.rows)]

    def summary(self) -> dict[str, Any]:
        """``summary.json``: per controller kind its ``count``, ``acceptable_fraction``, ``rms_error``
        ``p50``/``p90``/``max`` [rad] and the ``worst`` row with its overrides and violations."""
        return summarize(self.spec, self.rows)

    def write(self, directory: str | Path) -> Path:
        """Write ``sweep.csv``, ``sweep.png`` and ``summary.json``, as ``actuator-bench sweep`` does.

        Those of an earlier sweep in ``directory`` are replaced; other files are left alone.

        Parameters
        ----------
        directory : str or pathlib.Path
            The sweep directory (created if missing).

        Returns
        -------
        pathlib.Path
            The path of ``sweep.csv``.
        """
        out = Path(directory)
        ensure_writable_dir(out, "directory", create=True)
        clear_outputs(out, SWEEP_OUTPUTS)
        write_csv(out / "sweep.csv", self.spec, self.rows)
        write_plot(out / "sweep.png", self.spec, self.rows)
        write_summary(out / "summary.json", self.spec, self.rows)
        return out / "sweep.csv"

    def __len__(self) -> int:
        return len(self.rows)


def _axes(grid: Mapping[str, Sequence[Any]] | Sequence[str] | None) -> list[str]:
    if grid is None:
        return []
    if isinstance(grid, Mapping):
        out = []
        for key, vals in grid.items():
            if isinstance(vals, (str, bytes)) or not isinstance(vals, Sequence):
                raise ScenarioError(f"grid[{key!r}]", vals, "a list of values")
            out.append(f"{key}=" + ",".join(_fmt_value(v) for v in vals))
        return out
    return list(grid)


def sweep(scenario: Scenario | str | Path, grid: Mapping[str, Sequence[Any]] | Sequence[str] | None = None,
          random: Mapping[str, str] | Sequence[str] | None = None, *, n: int = 0, seed: int = 0,
          overrides: Sequence[str] = (), nthread: int | None = None,
          progress: ProgressFn | None = None, stop: StopRequest | None = None) -> SweepResult:
    """Variants of ``scenario``, each judged, run together on ``mujoco.batch``, as ``actuator-bench sweep`` does.

    Every combination of the ``grid`` values, crossed with ``n`` draws of the ``random`` keys, is one
    variant: a list of overrides. A plug-in kind runs one simulation at a time, with the results of
    :func:`run`. Controllers are given by kind (``controller.kind`` in ``overrides`` or ``grid``), so each
    row is reproducible from its overrides.

    Parameters
    ----------
    scenario : Scenario or str or pathlib.Path
        A built-in name or YAML path, or a :class:`~actuator_bench.config.scenario.Scenario` (its resolved YAML is
        the scenario as written: its nominal model stays fixed whatever the variants change).
    grid : mapping of str to sequence, or sequence of str, optional
        ``{key: [values]}`` (every combination), or ``["KEY=v1,v2", ...]`` as ``--grid``.
    random : mapping of str to str, or sequence of str, optional
        ``{key: "normal(mu,sd)" | "uniform(a,b)"}``, or ``["KEY=normal(...)", ...]`` as ``--random``; drawn
        ``n`` times (float keys only).
    n : int
        The number of random draws.
    seed : int
        The seed of the random draws.
    overrides : sequence of str
        The base ``--set`` list, applied to every variant.
    nthread : int, optional
        Lanes: single-threaded batches run by their own Python threads (default: one per CPU).
    progress : callable, optional
        Called as ``progress(done, total)`` [control steps, over every simulation].
    stop : StopRequest, optional
        Once requested, the simulations running then end after their current control step; the variants
        not finished are ``interrupted`` (scores empty, ``control_steps`` how far they got).

    Returns
    -------
    SweepResult
        The variants, their overrides and their judged metrics (``status`` ``ok``, ``diverged``,
        ``interrupted`` or ``invalid: ...`` for a random draw outside a key's range).

    Raises
    ------
    ScenarioError
        Bad input: an unknown key, a grid value out of range, a ``random`` spec that does not
        parse, or every random draw invalid.
    """
    rnd = [f"{k}={v}" for k, v in random.items()] if isinstance(random, Mapping) else list(random or [])
    spec = parse_sweep(_axes(grid), rnd, n, seed)
    source: Any = scenario
    if isinstance(scenario, Scenario):
        source = yaml_load(scenario.to_yaml())
    rows = run_sweep(source, list(overrides), spec, nthread=nthread, progress=progress, stop=stop)
    return SweepResult(spec, rows)
