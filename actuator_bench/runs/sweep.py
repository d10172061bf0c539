"""Grid and Monte Carlo sweeps: variants of one scenario, run together on ``mujoco.batch``.

A variant is a list of ``KEY=VALUE`` overrides of the base scenario (the same ``--set`` mechanism as
``run``), so a variant may change model values, observer/controller parameters and the controller
kind. ``--grid KEY=v1,v2,...`` gives every combination; ``--random KEY=normal(mu,sd)`` or
``KEY=uniform(a,b)`` with ``--n N`` gives N draws (seeded by ``--seed``), crossed with the grid.

Results: ``sweep.csv`` (one row per variant: a column per swept key named exactly as given, then
the metrics under their ``metrics.json`` names, then ``status``) and ``sweep.png`` (each metric
against each swept key). Locally the variants run through :func:`actuator_bench.runs.batch.run_batch`;
with ``executor="dask"`` they are split into chunks run on a Dask distributed cluster (each worker
imports this package and runs :func:`run_chunk`); the CSV is the same.

Example
-------
>>> spec = parse_sweep(["controller.kp=5,10"], [], n=0, seed=0)
>>> spec.keys, spec.variants
(['controller.kp'], [['controller.kp=5'], ['controller.kp=10']])
>>> parse_sweep([], ["plant.load_inertia=uniform(8, 12)"], n=2, seed=0).random_keys
('plant.load_inertia',)
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config.overrides import apply_overrides
from ..config.scenario import key_types, read_scenario_source, scenario_from_dict
from ..config.yamlio import yaml_load
from ..control.plugins import PluginError, canonical_kind, is_import_path
from ..control.registry import DEFAULT_KIND
from ..errors import ScenarioError
from ..judge.metrics import DETERMINISTIC_METRICS
from ..outputs.files import atomic_path, atomic_write_text
from .batch import run_batch
from .stop import StopRequest, imported_ahead

#: columns of sweep.csv after the swept keys
CSV_METRICS = DETERMINISTIC_METRICS

_RANDOM = re.compile(r"^\s*(normal|uniform)\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)\s*$")


@dataclass
class SweepSpec:
    """The swept keys (in CSV order) and each variant's overrides (``KEY=VALUE`` strings)."""

    keys: list[str]
    variants: list[list[str]]
    values: list[list[Any]]
    random_keys: tuple[str, ...] = ()


def _split_key(text: str, flag: str) -> tuple[str, str]:
    if "=" not in text:
        raise ScenarioError(flag, text, "KEY=VALUES, e.g. plant.friction.coulomb=6,8,10")
    key, vals = text.split("=", 1)
    key = key.strip()
    if not key or any(not p for p in key.split(".")):
        raise ScenarioError(flag, text, "a dotted scenario key before '='")
    return key, vals


def _fmt(v: Any) -> str:
    return repr(v) if isinstance(v, float) else str(v)


#: the most variants one sweep may have (a million 20 s runs are days on a cluster): more is refused
MAX_VARIANTS = 10 ** 6


def parse_sweep(grid: Sequence[str], random: Sequence[str], n: int, seed: int) -> SweepSpec:
    """Build the variants of ``--grid`` and ``--random`` (``n`` draws, generator seeded with ``seed``)."""
    axes: list[tuple[str, list[Any]]] = []
    for g in grid:
        key, vals = _split_key(g, "--grid")
        items = [x.strip() for x in vals.split(",")]
        if not items or any(x == "" for x in items):
            raise ScenarioError("--grid", g, "KEY=v1,v2,... with no empty value")
        axes.append((key, [yaml_load(x, key) for x in items]))
    rnd: list[tuple[str, str, float, float]] = []
    for r in random:
        key, dist = _split_key(r, "--random")
        mt = _RANDOM.match(dist)
        if not mt:
            raise ScenarioError("--random", r, "KEY=normal(mu,sd) or KEY=uniform(a,b)")
        try:
            p1, p2 = float(mt.group(2)), float(mt.group(3))
        except ValueError:
            raise ScenarioError("--random", r, "numeric distribution parameters") from None
        if not (math.isfinite(p1) and math.isfinite(p2)) or (mt.group(1) == "normal" and p2 < 0) or \
                (mt.group(1) == "uniform" and p2 < p1):
            raise ScenarioError("--random", r, "normal(mu, sd >= 0) or uniform(a, b >= a), finite")
        types = key_types(key)
        if types != frozenset({"float"}):
            held = "no such key" if not types else "it holds " + "/".join(sorted(types))
            raise ScenarioError(key, r, f"a float-valued scenario key for --random ({held}; sweep other keys with --grid)")
        rnd.append((key, mt.group(1), p1, p2))
    keys = [k for k, _ in axes] + [k for k, *_ in rnd]
    for k in keys:
        if k == "record" or k.startswith("record."):
            raise ScenarioError("--grid/--random", k, "a key that changes a simulation (a sweep stores no traces, "
                                "so record.* has no effect)")
    if len(set(keys)) != len(keys):
        raise ScenarioError("--grid/--random", ",".join(keys), "each key swept once")
    if not keys:
        raise ScenarioError("sweep", "", "at least one --grid or --random")
    if rnd and n < 1:
        raise ScenarioError("--n", n, "an integer >= 1 with --random")
    count = math.prod(len(vals) for _, vals in axes) * (n if rnd else 1)
    if count > MAX_VARIANTS:   # before anything is drawn or built (1e10 draws would not finish)
        flag, value = ("--n", n) if rnd and n > MAX_VARIANTS // max(1, count // n) else ("--grid", " ".join(grid))
        raise ScenarioError(flag, value if len(str(value)) <= 80 else f"{str(value)[:60]}... ({count} variants)",
                            f"at most {MAX_VARIANTS} variants in one sweep (this one has {count}); split it")
    rng = np.random.default_rng(seed)
    draws: list[list[float]] = []
    for _ in range(n if rnd else 0):
        row = []
        for _, kind, p1, p2 in rnd:
            row.append(float(rng.normal(p1, p2)) if kind == "normal" else float(rng.uniform(p1, p2)))
        draws.append(row)
    combos = list(itertools.product(*[vals for _, vals in axes])) if axes else [()]
    variants: list[list[str]] = []
    values: list[list[Any]] = []
    for combo in combos:
        for draw in (draws if rnd else [[]]):
            row_values = list(combo) + list(draw)
            values.append(row_values)
            variants.append([f"{k}={_fmt(v)}" for k, v in zip(keys, row_values)])
    return SweepSpec(keys, variants, values, tuple(k for k, *_ in rnd))


#: a built-in name, a YAML path, or a raw scenario mapping as written
ScenarioSource = str | Path | Mapping[str, Any]


def scenario_source(source: ScenarioSource) -> dict[str, Any]:
    """The raw mapping (the scenario as written) of a name, a path or a mapping (copied)."""
    if isinstance(source, Mapping):
        return copy.deepcopy(dict(source))
    return read_scenario_source(source)[0]


def sweep_kinds(raw: dict[str, Any], base_overrides: Sequence[str], variants: Sequence[Sequence[str]]) -> tuple[str, ...]:
    """The controller kinds the variants run (a ``controller.*`` key must be read by one of them)."""
    kinds: list[str] = []
    for ov in variants:
        r = copy.deepcopy(raw)
        apply_overrides(r, list(base_overrides) + list(ov))   # the order scenario_from_dict applies them in
        ctrl = r.get("controller")
        kind = ctrl.get("kind", DEFAULT_KIND) if isinstance(ctrl, dict) else DEFAULT_KIND
        if isinstance(kind, str) and kind not in kinds:
            kinds.append(kind)
    return tuple(kinds)


def _variant(raw: dict[str, Any], overrides: Sequence[str], kinds: tuple[str, ...]) -> Any:
    """The validated scenario of one variant: the scenario as written with the base and variant overrides.

    The nominal model is that of the scenario as written: a swept plant key never reaches it.
    """
    return scenario_from_dict(raw, list(overrides), kinds)


def _check_disjoint(base_overrides: Sequence[str], keys: Sequence[str]) -> None:
    """A swept key may not also be given with ``--set`` (nor one of its sections or sub-keys)."""
    for a in base_overrides:
        b = a.split("=", 1)[0].strip()
        for k in keys:
            if b == k or b.startswith(k + ".") or k.startswith(b + "."):
                raise ScenarioError(k, a, "a swept key not also given with --set (drop one of them)")


def spec_kinds(source: ScenarioSource, base_overrides: Sequence[str], spec: SweepSpec) -> tuple[str, ...]:
    """The controller kinds ``spec``'s variants run (a swept key given with ``--set`` too is refused first)."""
    _check_disjoint(base_overrides, spec.keys)
    return sweep_kinds(scenario_source(source), base_overrides, spec.variants)


def build_variants(source: ScenarioSource, base_overrides: Sequence[str], spec: SweepSpec) -> tuple[list[Any], list[str]]:
    """Validated scenarios of every variant, or ``None`` and a reason where a *random* draw is invalid.

    A grid value that is invalid is bad input (raised); a random draw outside a key's range makes
    only that row ``invalid``.
    """
    _check_disjoint(base_overrides, spec.keys)
    raw = scenario_source(source)
    kinds = sweep_kinds(raw, base_overrides, spec.variants)
    out, status = [], []
    first: ScenarioError | None = None
    for ov in spec.variants:
        try:
            out.append(_variant(raw, list(base_overrides) + list(ov), kinds))
            status.append("")
        except ScenarioError as exc:
            if exc.key in spec.random_keys:
                out.append(None)
                status.append(f"invalid: {exc}")
                first = first or exc
            else:
                raise
    if first is not None and all(sc is None for sc in out):
        # not one draw is a valid scenario: the distribution, not bad luck (exit 2 with the first reason)
        raise ScenarioError(first.key, first.value, f"{first.expected} (every one of the {len(out)} random draws is invalid)")
    return out, status


def run_chunk(source: ScenarioSource, base_overrides: list[str], variants: list[list[str]],
              nthread: int | None = None) -> list[dict[str, Any]]:
    """Run a chunk of variants on one ``mujoco.batch`` (the unit of work of a Dask task)."""
    raw = scenario_source(source)
    kinds = sweep_kinds(raw, base_overrides, variants)
    scs = [_variant(raw, base_overrides + ov, kinds) for ov in variants]
    return [res.metrics for res in run_batch(scs, nthread=nthread)]


#: the metrics of a variant that was stopped before it simulated anything (how far it got: nowhere)
_PROGRESS_METRICS = ("steps", "control_steps", "sim_time_s")


def _interrupted(m: dict[str, Any] | None = None) -> dict[str, Any]:
    """The row of a variant stopped before its first control step (or whose Dask chunk was cancelled:
    nothing came back): how far it got, no scores, no verdict."""
    out: dict[str, Any] = {k: (m or {}).get(k, 0) for k in _PROGRESS_METRICS}
    out["status"] = "interrupted"
    return out


def is_interrupted(row: Mapping[str, Any]) -> bool:
    """True for a row cut short by a stop request: its metrics are those of the part that ran (if any);
    it is counted apart, never as acceptable or unacceptable (:func:`summarize`)."""
    return row.get("status") == "interrupted"


def run_sweep(source: ScenarioSource, base_overrides: Sequence[str], spec: SweepSpec, *, executor: str = "local",
              scheduler: str | None = None, chunk: int = 64, nthread: int | None = None,
              progress: Callable[[int, int], None] | None = None, stop: StopRequest | None = None) -> list[dict[str, Any]]:
    """Metrics of every variant (with ``status``), in variant order. Once ``stop`` is requested the
    variants not finished are ``interrupted``: a variant that was running keeps the metrics of what it
    simulated (:func:`actuator_bench.judge.metrics.run_metrics` on its partial record, as an interrupted
    ``run``: ``control_steps`` how far it got, ``interrupted_at_*``); one that never started, or whose
    Dask chunk was cancelled, has no scores (``control_steps`` 0)."""
    scs, status = build_variants(source, base_overrides, spec)
    ok_idx = [i for i, s in enumerate(scs) if s is not None]
    results: list[dict[str, Any]] = [{"status": status[i]} for i in range(len(scs))]
    metrics: list[dict[str, Any]]
    if executor == "local":
        metrics = [r.metrics for r in run_batch([scs[i] for i in ok_idx], nthread=nthread, progress=progress, stop=stop)]
    elif executor == "dask":
        if not scheduler:
            raise ScenarioError("--scheduler", scheduler, "the address of a Dask scheduler, e.g. tcp://127.0.0.1:8786")
        metrics = _run_dask(source, list(base_overrides), [spec.variants[i] for i in ok_idx], scheduler, chunk,
                            progress, stop)
    else:
        raise ScenarioError("--executor", executor, "local or dask")
    for i, m in zip(ok_idx, metrics, strict=True):
        results[i] = _interrupted(m) if is_interrupted(m) and not m.get("control_steps") else m
    raw = scenario_source(source)
    for i, (ov, r) in enumerate(zip(spec.variants, results)):
        r["kind"] = scs[i].controller.kind if scs[i] is not None else sweep_kinds(raw, base_overrides, [ov])[0]
    return results


def _connect(client_cls: Any, scheduler: str, stop: StopRequest | None, timeout: float = 10.0) -> Any:
    """A Dask client of ``scheduler``, connected in a daemon thread while this one polls ``stop``
    (a connection can take the whole ``timeout`` [s]); None once a stop is requested."""
    import threading

    got: dict[str, Any] = {}

    def connect() -> None:
        try:
            got["client"] = client_cls(scheduler, timeout=timeout)
        except Exception as exc:  # noqa: BLE001 - reported below as the scheduler's problem
            got["error"] = exc

    t = threading.Thread(target=connect, name="actuator-bench-dask-connect", daemon=True)
    t.start()
    while t.is_alive():
        if stop is not None and stop.requested:
            return None
        t.join(0.1)
    if "error" in got:   # unreachable, or something else answers there (its bytes are not Dask's)
        exc = got["error"]
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError("--scheduler", scheduler, f"a reachable Dask scheduler ({type(exc).__name__}: {why[:200]})")
    return got["client"]


def _absolute_kind(kind: Any) -> Any:
    """``kind`` with a plug-in file path made absolute (from this process's working directory); any
    other value unchanged (the caller validated every variant before anything is sent)."""
    if not isinstance(kind, str) or not is_import_path(kind):
        return kind
    try:
        return canonical_kind(kind)
    except PluginError:   # pragma: no cover - refused when the variants were built
        return kind


def _caller_paths(raw: dict[str, Any]) -> dict[str, Any]:
    """``raw`` (a scenario as written) with its ``controller.kind`` through :func:`_absolute_kind`."""
    ctrl = raw.get("controller")
    if isinstance(ctrl, dict) and "kind" in ctrl:
        ctrl["kind"] = _absolute_kind(ctrl["kind"])
    return raw


def _caller_assignment(assignment: str) -> str:
    """A ``KEY=VALUE`` override with a plug-in file path in ``controller.kind`` (or in a ``controller``
    mapping) made absolute; any other override returned as it is."""
    key, _, text = assignment.partition("=")
    key = ".".join(part.strip() for part in key.split("."))
    if key not in ("controller", "controller.kind") or not text.strip():
        return assignment
    value = yaml_load(text, key)
    if key == "controller.kind":
        new = _absolute_kind(value)
        return assignment if new == value else f"{key}={json.dumps(new)}"
    if not isinstance(value, dict) or _absolute_kind(value.get("kind")) == value.get("kind"):
        return assignment
    return f"{key}={json.dumps(_caller_paths(copy.deepcopy(value)))}"


def dask_map(fn: Callable[..., Any], payloads: Sequence[tuple[Any, ...]], scheduler: str,
             progress: Callable[[int, int], None] | None = None, stop: StopRequest | None = None) -> list[Any | None]:
    """``fn(*payload)`` for each payload on the Dask cluster at ``scheduler``, results in payload order;
    ``None`` for a payload that did not come back (a stop request cancels what is pending; chunks
    already running finish on the workers, which stay busy until then). ``progress(done, total)`` in
    payloads. The client connects while ``stop`` is polled (:func:`_connect`); no scheduler listening,
    or no ``distributed`` installed, is bad input (ScenarioError)."""
    try:
        from distributed import Client, wait
    except ImportError:
        raise ScenarioError("--executor", "dask", "the optional dependency: pip install 'actuator-bench[dask]'") from None
    parts: list[Any | None] = [None] * len(payloads)
    client = _connect(Client, scheduler, stop)
    if client is None:   # stopped while connecting: nothing ran
        return parts
    try:
        futures = [client.submit(fn, *p, pure=False) for p in payloads]
        index = {f.key: i for i, f in enumerate(futures)}
        pending = set(futures)
        done = 0
        while pending:
            if stop is not None and stop.requested:
                client.cancel(list(pending))
                break
            try:   # poll, so that a stop request is seen within a fraction of a second
                finished, pending = wait(list(pending), timeout=0.2, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            for fut in finished:
                parts[index[fut.key]] = fut.result()
                done += 1
                if progress is not None:
                    progress(done, len(payloads))
    finally:
        client.close()
    return parts


def _run_dask(source: ScenarioSource, base: list[str], variants: list[list[str]], scheduler: str, chunk: int,
              progress: Callable[[int, int], None] | None, stop: StopRequest | None = None) -> list[dict[str, Any]]:
    try:
        import distributed  # noqa: F401 - refused before anything else when missing
    except ImportError:
        raise ScenarioError("--executor", "dask", "the optional dependency: pip install 'actuator-bench[dask]'") from None
    # the workers get the scenario as written and every plug-in file path made absolute here: a relative path is
    # the caller's (docs/api.md), whatever the workers' working directory is
    src = _caller_paths(scenario_source(source))
    base = [_caller_assignment(a) for a in base]
    variants = [[_caller_assignment(a) for a in ov] for ov in variants]
    chunks = [variants[i:i + chunk] for i in range(0, len(variants), chunk)]
    parts = dask_map(run_chunk, [(src, base, c) for c in chunks], scheduler, progress, stop)
    return [m for p, c in zip(parts, chunks, strict=True) for m in (p if p is not None else [_interrupted() for _ in c])]


def write_csv(path: Path, spec: SweepSpec, results: list[dict[str, Any]]) -> None:
    """``sweep.csv`` (atomically): swept keys as given, then :data:`CSV_METRICS`, then ``status`` and
    ``violations`` (the verdict's one-line reasons, joined by ``; ``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(list(spec.keys) + list(CSV_METRICS) + ["status", "violations"])
    for vals, m in zip(spec.values, results, strict=True):
        w.writerow([_fmt(v) for v in vals] + [_fmt(m.get(c, float("nan"))) for c in CSV_METRICS]
                   + [m.get("status", ""), "; ".join(m.get("violations") or [])])
    atomic_write_text(path, fh.getvalue())


def summarize(spec: SweepSpec, results: list[dict[str, Any]]) -> dict[str, Any]:
    """``summary.json``: per controller kind, over its rows: ``count`` (all rows), ``interrupted`` (rows
    cut short by a stop request, :func:`is_interrupted`: counted apart, their partial metrics never
    judged here), and over the finished rows (the others): ``acceptable_fraction`` (null when none
    finished), ``rms_error`` ``p50``/``p90``/``max`` (rows with a finite rms error) and the ``worst``
    row with its overrides and violations (null when none finished): a row without an rms error
    (invalid) is worst, then any physically unacceptable row, then the largest rms error."""
    kinds: dict[str, list[int]] = {}
    for i, r in enumerate(results):
        kinds.setdefault(str(r.get("kind", "")), []).append(i)
    out: dict[str, Any] = {}
    for kind, rows in kinds.items():
        idx = [i for i in rows if not is_interrupted(results[i])]
        rms = np.array([float(results[i].get("rms_error", math.nan)) for i in idx])
        fin = rms[np.isfinite(rms)]
        def badness(i: int) -> tuple[bool, bool, float]:
            e = float(results[i].get("rms_error", math.nan))
            return (not math.isfinite(e), results[i].get("acceptable") is not True, e if math.isfinite(e) else 0.0)

        worst = max(idx, key=badness) if idx else None
        out[kind] = {
            "count": len(rows),
            "interrupted": len(rows) - len(idx),
            "acceptable_fraction": (sum(1 for i in idx if results[i].get("acceptable") is True) / len(idx)) if idx else None,
            "rms_error": {"p50": float(np.percentile(fin, 50)) if fin.size else None,
                          "p90": float(np.percentile(fin, 90)) if fin.size else None,
                          "max": float(fin.max()) if fin.size else None},
            "worst": None if worst is None else
            {"overrides": spec.variants[worst], "rms_error": results[worst].get("rms_error"),
             "status": results[worst].get("status"), "violations": results[worst].get("violations", [])},
        }
    return out


def write_summary(path: Path, spec: SweepSpec, results: list[dict[str, Any]]) -> None:
    """Write :func:`summarize` as JSON (NaN as null)."""
    import json

    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x

    atomic_write_text(path, json.dumps(clean(summarize(spec, results)), indent=2) + "\n")


#: what :func:`write_plot` imports (about a second; it selects the Agg backend when it draws):
#: imported ahead by ``sweep`` (:func:`actuator_bench.runs.stop.import_ahead`)
PLOT_IMPORTS = ("matplotlib", "matplotlib.pyplot")


def write_plot(path: Path, spec: SweepSpec, results: list[dict[str, Any]],
               metrics: Sequence[str] = ("rms_error", "u_rms")) -> None:
    """``sweep.png``: a ``--random`` sweep's distribution of rms_error per kind (:func:`write_ecdf`);
    otherwise each metric against each swept key (categorical keys as positions). Interrupted rows
    are not drawn (their metrics are of a shorter run)."""
    if spec.random_keys:
        write_ecdf(path, results)
        return
    with np.errstate(over="ignore", invalid="ignore"):   # matplotlib's transforms of values near the double range
        _write_grid_plot(path, spec, results, metrics)


def _write_grid_plot(path: Path, spec: SweepSpec, results: list[dict[str, Any]], metrics: Sequence[str]) -> None:
    imported_ahead()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nk, nm = len(spec.keys), len(metrics)
    fig, axes = plt.subplots(nm, nk, figsize=(4.5 * nk, 3.2 * nm), squeeze=False)
    kind_col = spec.keys.index("controller.kind") if "controller.kind" in spec.keys else None
    for c, key in enumerate(spec.keys):
        xs = [v[c] for v in spec.values]
        numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
        # values too many decades apart for linear ticks: a log axis if all positive; spread over more than
        # the double range can tick (e.g. -1e308 and 1e308): drawn as categories
        x_log = numeric and min(xs) > 0 and max(xs) / min(xs) > 1e12
        if numeric and not x_log and not float(max(xs)) - float(min(xs)) < 1e300:
            numeric = False
        cats = sorted({str(x) for x in xs}) if not numeric else []
        for r, met in enumerate(metrics):
            ax = axes[r][c]
            groups: dict[str, list[int]] = {}
            for i, v in enumerate(spec.values):
                g = str(v[kind_col]) if kind_col is not None and kind_col != c else "all"
                groups.setdefault(g, []).append(i)
            for g, idx in groups.items():
                x = [xs[i] if numeric else cats.index(str(xs[i])) for i in idx]
                y = [float("nan") if is_interrupted(results[i]) else results[i].get(met, float("nan")) for i in idx]
                order = np.argsort(x)
                ax.plot(np.array(x)[order], np.array(y, dtype=float)[order], "o-" if numeric else "o", label=g, ms=4)
            ys = np.array([results[i].get(met, float("nan")) for i in range(len(results)) if not is_interrupted(results[i])],
                          dtype=float)
            ys = ys[np.isfinite(ys)]
            if ys.size and ys.min() > 0 and ys.max() / ys.min() > 20:
                ax.set_yscale("log")   # e.g. pd vs compensators: decades apart
            if not numeric:
                ax.set_xticks(range(len(cats)), cats, rotation=20)
            elif x_log:
                ax.set_xscale("log")
            ax.set_xlabel(key)
            ax.set_ylabel(met + (" [rad]" if "error" in met else " [N*m]" if met.startswith("u_") else ""))
            ax.grid(True, alpha=0.3)
            if len(groups) > 1:
                ax.legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def write_ecdf(path: Path, results: list[dict[str, Any]], metric: str = "rms_error") -> None:
    """The empirical distribution (ECDF) of ``metric`` per controller kind over its finished rows, log
    scale; unacceptable rows are marked with a cross, and the legend gives each kind's acceptable
    fraction (of its finished rows) and how many rows were interrupted (not drawn)."""
    imported_ahead()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds: dict[str, list[dict[str, Any]]] = {}
    cut: dict[str, int] = {}
    for r in results:
        kind = str(r.get("kind", ""))
        kinds.setdefault(kind, [])
        if is_interrupted(r):
            cut[kind] = cut.get(kind, 0) + 1
        else:
            kinds[kind].append(r)
    fig, ax = plt.subplots(figsize=(9.5, 4.2))
    drawn = 0
    for kind, rows in kinds.items():
        vals = sorted((float(r.get(metric, math.nan)), bool(r.get("acceptable"))) for r in rows
                      if math.isfinite(float(r.get(metric, math.nan))))
        if not vals:
            continue
        x = np.array([v for v, _ in vals])
        y = np.arange(1, x.size + 1) / len(rows)      # rows without a value never reach 1
        ok = sum(1 for r in rows if r.get("acceptable") is True) / len(rows)
        more = f", {cut[kind]} interrupted" if cut.get(kind) else ""
        line, = ax.step(x, y, where="post", label=f"{kind} ({100 * ok:.0f} % acceptable, n={len(rows)}{more})")
        drawn += 1
        bad = np.array([not a for _, a in vals])
        if bad.any():
            ax.plot(x[bad], y[bad], "x", color=line.get_color(), ms=6)
    ax.set_xlabel(f"{metric} [rad]" if "error" in metric else metric)
    ax.set_ylabel("fraction of draws <= x")
    ax.set_title("Monte Carlo: distribution per controller (x = physically unacceptable)")
    ax.grid(True, which="both", alpha=0.3)
    if drawn:
        ax.set_xscale("log")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)   # beside, never on the data
    else:   # e.g. a sweep stopped before any draw finished
        ax.text(0.5, 0.5, f"no finished draw has a finite {metric}", ha="center", va="center", transform=ax.transAxes)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
