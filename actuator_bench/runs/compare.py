"""Run one scenario once per controller variant, judge each run, tabulate and rank the acceptable ones.

``DIR/compare.json`` (:func:`compare_document`, written by :func:`actuator_bench.outputs.files.write_compare`)
= ``{"scenario": NAME, "status": "ok" | "interrupted", "ranking": [finished acceptable variants, best
rms_error first], "variants": {LABEL: METRICS, ...}}`` (each variant's metrics carry ``status``,
``acceptable`` and ``violations``, see :mod:`actuator_bench.judge.metrics`, and ``kind``, the controller
kind it ran) and one run directory per variant, ``DIR/LABEL/`` (scenario.yaml, traces.npz,
metrics.json). A variant that is physically unacceptable (it would break the gearbox, limit-cycles,
saturates, chatters or diverges) is reported but never ranked, however small its tracking error; so
is a variant cut short by a stop request (status ``interrupted``: its metrics, ``acceptable``
included, are those of the part that ran, listed but never ranked).
Each variant's METRICS also carry ``loop``: its linear loop on the nominal rigid and contact
two-mass model (:func:`actuator_bench.judge.analysis.loop_margins`: crossover, gain and phase margins),
null for a plug-in (it has no linear model).

A variant's LABEL is its kind for a built-in or an entry point; for an import path
``package.module:Name`` it is ``package.module.Name``, for a file path ``dir/file.py:Name``
``file.Name``; any character but letters, digits, ``.``, ``_`` and ``-`` becomes ``_``, and a label
already taken gets ``-2``, ``-3``, ... (:func:`variant_labels`).

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> res = compare(load_scenario("paper_simulation", ["sim.duration=0.5"]), ["pd"])
>>> sorted(res)
['pd']
>>> variant_labels(["pd", "my_pkg.ctrl:Mine", "/tmp/x/mine.py:Mine", "other/mine.py:Mine"])
['pd', 'my_pkg.ctrl.Mine', 'mine.Mine', 'mine.Mine-2']
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config.context import context_of
from ..config.scenario import Scenario, with_kind
from ..control.base import ControllerContext
from ..control.plugins import is_import_path, is_plugin_kind
from ..control.registry import DEFAULT_KIND, REGISTRY, compared_kinds
from ..errors import ScenarioError, did_you_mean
from ..judge.metrics import ACCEPTABLE_TEXT, UNACCEPTABLE_TEXT
from ..outputs.files import jsonable as _jsonable
from .runner import RunResult, plan_run, run_plan
from .stop import StopRequest

TABLE_COLUMNS = ("rms_error", "max_error", "u_rms", "u_total_variation")


def parse_variants(text: str | None) -> list[str]:
    """``"a,b"`` -> ``["a", "b"]``; ``None`` -> every registered kind but the experiments
    (:func:`~actuator_bench.control.registry.compared_kinds`). A name must be a registered kind or a plug-in
    (import path, file path or installed entry point); others are refused."""
    if text is None:
        return compared_kinds()
    names = [t.strip() for t in text.split(",") if t.strip()]
    allowed = ", ".join(REGISTRY) + ", or a plug-in package.module:Name, path/to/file.py:Name or an installed entry point"
    if not names:
        raise ScenarioError("--variants", text, "a comma-separated list of " + allowed)
    for n in names:
        if n not in REGISTRY and not is_plugin_kind(n):
            raise ScenarioError("--variants", n, "one of " + allowed, did_you_mean(n, REGISTRY))
    if len(set(names)) != len(names):
        raise ScenarioError("--variants", text, "each variant once")
    return names


def safe_labels(names: Sequence[str]) -> list[str]:
    """``names`` made safe as directory names (any character but letters, digits, ``.``, ``_``, ``-``
    becomes ``_``; a name of dots only gets a leading ``_``) and unique (``-2``, ``-3``, ... in order)."""
    out: list[str] = []
    for name in names:
        label = re.sub(r"[^A-Za-z0-9._-]", "_", name)
        if label.strip(".") == "":
            label = "_" + label
        base, i = label, 1
        while label in out:
            i += 1
            label = f"{base}-{i}"
        out.append(label)
    return out


def variant_labels(kinds: Sequence[str]) -> list[str]:
    """The output sub-directory name of each kind (module docstring), unique and safe in a path."""
    names = []
    for kind in kinds:
        if is_import_path(kind):
            left, _, attr = kind.rpartition(":")
            if left.endswith(".py"):
                left = Path(left).stem
            kind = f"{left}.{attr}"
        names.append(kind)
    return safe_labels(names)


@dataclass(frozen=True)
class Variant:
    """One run of a comparison: its label (output sub-directory), its scenario, and the controller
    factory handed over in Python (None: the scenario's ``controller.kind`` builds it)."""

    label: str
    scenario: Scenario
    controller: Callable[[ControllerContext], Any] | None = None


def run_variants(variants: Sequence[Variant], run: Callable[[Variant], RunResult] | None = None,
                 stop: StopRequest | None = None) -> dict[str, RunResult]:
    """Run each variant, in order; results keyed by label. By default every variant is planned
    (:func:`~actuator_bench.runs.runner.plan_run`: its controller built, a plug-in imported and built)
    before the first runs, so a bad one fails before anything runs; ``run``, if given, runs a
    variant instead (and plans it itself).

    Once ``stop`` is requested no further variant starts; the variant that was running ends early
    (status ``interrupted``) and is kept with the finished ones.
    """
    plans = {v.label: plan_run(v.scenario, controller=v.controller) for v in variants} if run is None else {}
    out: dict[str, RunResult] = {}
    for v in variants:
        if stop is not None and stop.requested:
            break
        out[v.label] = run(v) if run is not None else run_plan(plans.pop(v.label), stop=stop)
    return out


def compare(sc: Scenario, variants: Sequence[str],
            run: Callable[[Scenario, str], RunResult] | None = None,
            stop: StopRequest | None = None) -> dict[str, RunResult]:
    """Run ``sc`` with ``controller.kind`` = each variant (all else equal), in order; results keyed
    by :func:`variant_labels` (``run(scenario, label)``, if given, runs one). Every variant is
    validated (plug-ins imported) before the first run; see :func:`run_variants` for ``stop``."""
    vs = [Variant(label, with_kind(sc, kind)) for label, kind in zip(variant_labels(variants), variants)]
    return run_variants(vs, None if run is None else (lambda v: run(v.scenario, v.label)), stop)


def compare_document(results: dict[str, RunResult], scenario_name: str, status: str = "ok") -> dict[str, Any]:
    """The content of ``compare.json``: scenario, status, ranking, every variant's metrics, kind and
    linear loop (null for a plug-in)."""
    from ..judge.analysis import jsonable, loop_margins  # python-control: imported only where the margins are computed

    doc: dict[str, Any] = {"scenario": scenario_name, "status": status, "ranking": ranking(results),
                           "variants": {n: _jsonable(r.metrics) for n, r in results.items()}}
    for n, r in results.items():   # each variant's linear loop on the nominal rigid and contact two-mass model
        kind = r.scenario.controller.kind
        doc["variants"][n]["kind"] = kind
        doc["variants"][n]["loop"] = (jsonable(loop_margins(context_of(r.scenario), r.scenario.sensors))
                                      if kind in REGISTRY else None)
    return doc


def finished(m: dict[str, Any]) -> bool:
    """True for a run that reached the end of its duration (status ``ok``): one cut short
    (``interrupted``), diverged or stopped by its controller's failure is not."""
    return m.get("status") == "ok"


def ranking(results: dict[str, RunResult]) -> list[str]:
    """The finished (:func:`finished`), acceptable variants, best (smallest) rms_error first. A variant
    cut short is never ranked: its metrics are those of the part that ran."""
    ok = [n for n, r in results.items() if finished(r.metrics) and r.metrics.get("acceptable")
          and math.isfinite(r.metrics.get("rms_error", math.nan))]
    return sorted(ok, key=lambda n: results[n].metrics["rms_error"])


def verdict_text(m: dict[str, Any], duration: float) -> str:
    """A variant's verdict in the table: ``physically acceptable``, ``physically UNACCEPTABLE: <first
    violation>`` (:func:`~actuator_bench.judge.metrics.verdict_line`: the verdict is physical acceptability,
    not precision) or, for a run cut short, ``interrupted at t=... s of ... s, not ranked`` (with the first
    violation so far, if any: the part that ran is no verdict on the whole run)."""
    viol = m.get("violations") or []
    if m.get("status") == "interrupted":
        t = m.get("interrupted_at_time", m.get("sim_time_s", math.nan))
        return f"interrupted at t={t:.6g} s of {duration:g} s, not ranked" + (f" (so far: {viol[0]})" if viol else "")
    if m.get("acceptable"):
        return ACCEPTABLE_TEXT + (" (error growth not judged)" if m.get("error_growth_judged") is False else "")
    return f"{UNACCEPTABLE_TEXT}: " + (viol[0] if viol else m.get("status", "?"))


def format_table(results: dict[str, RunResult]) -> str:
    """A fixed-width table: rank, variant, the TABLE_COLUMNS metrics, rms_error ratio to the default kind ``pd``
    (:data:`~actuator_bench.control.registry.DEFAULT_KIND`, a finished one), and the verdict (:func:`verdict_text`).
    Only the ranked variants get a rank number (``-`` for the others: unacceptable or cut short)."""
    base = results.get(DEFAULT_KIND)
    base_rms = base.metrics.get("rms_error") if base is not None and finished(base.metrics) else None
    rank = {n: i + 1 for i, n in enumerate(ranking(results))}
    width = max([15] + [len(n) + 1 for n in results])
    head = f"{'#':>2} {'variant':<{width}}" + "".join(f"{c:>18}" for c in TABLE_COLUMNS) + f"{'rms/' + DEFAULT_KIND:>9}  verdict"
    lines = [head, "-" * len(head)]
    order = [n for n in rank] + [n for n in results if n not in rank]
    for name in order:
        m = results[name].metrics
        cells = "".join(f"{m.get(c, float('nan')):>18.6g}" for c in TABLE_COLUMNS)
        ratio = m.get("rms_error", float("nan")) / base_rms if base_rms else float("nan")
        verdict = verdict_text(m, results[name].scenario.sim.duration)
        r = str(rank[name]) if name in rank else "-"
        lines.append(f"{r:>2} {name:<{width}}{cells}{ratio:>9.3f}  {verdict}")
    return "\n".join(lines)
