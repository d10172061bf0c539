"""Run controller kinds on the task suite (research/compensator/tasks.py) and print the scorecard.

Usage (from the repository root or anywhere; paths of plug-ins are taken from the current directory)::

    python research/compensator/suite.py --kinds pd,pid_ff,dob,research/compensator/backlash_servo.py:BacklashServo \
        [--suite tasks|heldout|heldout2] [--tasks sine,step] [--jobs 2] [--json out.json] [--param KEY=VALUE ...]

A kind is a built-in name or a plug-in (``path/to/file.py:Class``); a plug-in may carry its own
``controller.params`` after ``@``: ``file.py:Class@kp=20@ki=0`` (its label keeps them), a built-in
its ``controller.*`` keys: ``coulomb_ff@kp=1916@kd=251``. ``--param``
sets ``controller.params.KEY=VALUE`` for every plug-in kind. ``pd`` always runs (the ratio rms/pd
is to it, task by task).

Printed per task and kind: rms_error [rad], rms/pd [-], acceptable, the first violation; per kind:
geo-mean of rms/pd over its acceptable tasks next to the count of unacceptable tasks (never merged),
and the tasks where it is unacceptable while ``dob`` is acceptable (when dob ran). Everything goes
through the public API (``actuator_bench.run``), one run per (task, kind), ``--jobs`` processes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

_SUITES = {"tasks": "tasks", "heldout": "heldout", "heldout2": "heldout2"}

BUILTIN_KINDS = ("pd", "paper", "paper_smooth", "paper_smooth_w", "coulomb_ff", "pd_equiv", "pid", "pid_ff", "lugre",
                 "friedland_park", "dob", "backlash_inverse")


def parse_kind(spec: str) -> tuple[str, str, list[str]]:
    """(label, kind, params overrides) of ``kind[@k=v@...]``; a plug-in path is made absolute."""
    kind, *params = spec.split("@")
    label = kind
    if ":" in kind:
        path, _, cls = kind.rpartition(":")
        if path.endswith(".py"):
            kind = f"{Path(path).resolve()}:{cls}"
            label = f"{Path(path).stem}.{cls}"
    if params:
        label += "@" + "@".join(params)
    prefix = "controller.params." if ":" in kind else "controller."
    return label, kind, [prefix + p for p in params]


def _task(suite: str, name: str) -> Any:
    import importlib

    mod = importlib.import_module(_SUITES[suite])
    for t in mod.TASKS:
        if t.name == name:
            return t
    raise KeyError(f"task {name!r} not in suite {suite!r}: {', '.join(t.name for t in mod.TASKS)}")


def run_one(job: tuple[str, str, str, list[str], str]) -> dict[str, Any]:
    """Run task ``name`` of ``suite`` with ``kind`` (extra overrides ``extra``); the metrics the scorecard needs."""
    import actuator_bench as ab

    name, label, kind, extra, suite = job
    t = _task(suite, name)
    t0 = time.perf_counter()
    try:
        res = ab.run(t.base, kind, overrides=list(t.sets) + list(extra))
    except Exception as exc:   # a bad key or plug-in: one line (the library's errors do not pickle)
        raise RuntimeError(f"task {name}, kind {label}: {exc}") from None
    wall = time.perf_counter() - t0
    m = res.metrics
    return {"task": name, "label": label, "kind": kind, "rms_error": float(m.get("rms_error", math.nan)),
            "max_error": float(m.get("max_error", math.nan)), "acceptable": bool(res.acceptable),
            "violations": res.violations, "status": res.status, "wall_s": wall,
            "contact_reversals": m.get("contact_reversals"), "excess_reversal_rate": m.get("excess_reversal_rate"),
            "chatter_torque_rms": m.get("chatter_torque_rms"), "error_growth": m.get("error_growth")}


def geo_mean(xs: list[float]) -> float:
    xs = [x for x in xs if math.isfinite(x) and x > 0]
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else math.nan


def score(results: dict[str, dict[str, dict[str, Any]]], task_names: list[str]) -> dict[str, dict[str, Any]]:
    """Per label: geo-mean rms/pd over acceptable tasks, count unacceptable, the unacceptable tasks,
    and those among them where dob is acceptable."""
    out = {}
    dob = results.get("dob")
    for label, per in results.items():
        ok = [per[t]["rms_vs_pd"] for t in task_names if per[t]["acceptable"]]
        bad = [t for t in task_names if not per[t]["acceptable"]]
        out[label] = {"geo_mean_rms_vs_pd": geo_mean(ok), "acceptable_tasks": len(ok), "unacceptable": len(bad),
                      "unacceptable_tasks": bad,
                      "unacceptable_where_dob_ok": [t for t in bad if dob is not None and dob[t]["acceptable"]]}
    return out


def short(v: str, n: int = 70) -> str:
    return v if len(v) <= n else v[:n - 3] + "..."


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kinds", default=",".join(BUILTIN_KINDS), help="comma-separated kinds (default: all built-ins)")
    ap.add_argument("--tasks", default=None, help="comma-separated task names (default: all)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--param", action="append", default=[], help="controller.params KEY=VALUE for every plug-in kind")
    ap.add_argument("--json", default=None, help="write the results here (JSON)")
    ap.add_argument("--quiet", action="store_true", help="print only the per-kind score")
    ap.add_argument("--suite", default="tasks", choices=sorted(_SUITES), help="task list: tasks (the suite) or heldout")
    a = ap.parse_args(argv)
    specs = [s.strip() for s in a.kinds.split(",") if s.strip()]
    if "pd" not in specs:
        specs = ["pd"] + specs
    kinds = [parse_kind(s) for s in specs]
    import importlib

    mod = importlib.import_module(_SUITES[a.suite])
    names = [t.name for t in mod.TASKS] if a.tasks is None else [s.strip() for s in a.tasks.split(",")]
    for n in names:
        _task(a.suite, n)
    jobs = []
    for label, kind, extra in kinds:
        plug = [f"controller.params.{p}" for p in a.param] if ":" in kind else []
        for n in names:
            jobs.append((n, label, kind, extra + plug, a.suite))
    t0 = time.perf_counter()
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(run_one, jobs))
    else:
        rows = [run_one(j) for j in jobs]
    wall = time.perf_counter() - t0
    results: dict[str, dict[str, dict[str, Any]]] = {}
    for r in rows:
        results.setdefault(r["label"], {})[r["task"]] = r
    for per in results.values():
        for n in names:
            per[n]["rms_vs_pd"] = per[n]["rms_error"] / results["pd"][n]["rms_error"]
    sc = score(results, names)
    labels = [k[0] for k in kinds]
    if not a.quiet:
        for n in names:
            t = _task(a.suite, n)
            print(f"\n## {n} ({t.category}, {t.base}): {t.tests}")
            for label in labels:
                r = results[label][n]
                verdict = "ok" if r["acceptable"] else "NO: " + short(r["violations"][0] if r["violations"] else r["status"])
                print(f"  {label:<34} rms {r['rms_error']:<10.4g} rms/pd {r['rms_vs_pd']:<9.4g} "
                      f"wall {r['wall_s']:4.1f}s  {verdict}")
    print(f"\n# score ({a.suite} v{mod.VERSION}, {len(names)} tasks, {len(rows)} runs in {wall:.0f} s wall, "
          f"{a.jobs} jobs on {os.cpu_count()} cores)")
    print(f"  {'kind':<34} {'geo-mean rms/pd (acceptable)':>28} {'unacceptable':>13}  where (* = dob acceptable there)")
    for label in sorted(labels, key=lambda k: (sc[k]["unacceptable"], sc[k]["geo_mean_rms_vs_pd"])):
        s = sc[label]
        where = ", ".join(t + ("*" if t in s["unacceptable_where_dob_ok"] else "") for t in s["unacceptable_tasks"])
        print(f"  {label:<34} {s['geo_mean_rms_vs_pd']:>28.4g} {s['unacceptable']:>6} of {len(names):<4}  {where}")
    if a.json:
        Path(a.json).write_text(json.dumps({"suite": a.suite, "version": mod.VERSION, "tasks": [
            {"name": n, "category": _task(a.suite, n).category} for n in names],
            "results": results, "score": sc, "wall_s": wall}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
