"""The fair comparison on the suite: every kind tuned with the same budget on the nominal model, then scored on
the standard task suite.

For each built-in tracking kind that declares tunable keys, ``actuator-bench tune`` (the same study,
:mod:`actuator_bench.studies.tune`) runs on the nominal model (``--on nominal``: the plant built from the
nominal model, never the scenario's plant) of each base scenario of the suite's tasks (``paper_simulation``
and ``paper_experiment``) with the same budget: ``--trials`` trials, seed ``--seed``, all the kind's declared
keys. Then the suite (:func:`actuator_bench.runs.suite.run_suite`, as ``actuator-bench suite --tuned``) runs
every kind at its defaults and every kind with its tuned values (``KIND@tuned``: the values tuned on a base
set on the tasks built on it). A kind none of whose trials on a base was physically acceptable has no tuned
values: it is listed as such and scored at its defaults only.

The tasks are plants and references the tuner never saw (steps, ramps, kicks, model mismatch, LuGre, a
voltage drive, faults, coarse encoders), except the two tasks that are the bases' own sines (``sine``,
``sine_bench``), on which the tune is in-sample. With ``--tasks`` (multi-task tuning, ``tune --tasks all``)
every trial runs all the tasks of its base on the nominal model: the references, durations, sensors and
nameplate drives are then in-sample, the plants (faults, mismatch, LuGre, spread) are still unseen.

Writes into ``--out``: ``tune/BASE/KIND/`` (each tune's outputs), ``suite/suite.json`` and
``suite/report.html``, ``fair_suite.json`` (the table's numbers); prints the Markdown table docs/suite.md holds.
The same result from the command line::

    actuator-bench tune paper_simulation --kind K --trials 24 --seed 0 --out runs/fair_suite/tune/paper_simulation/K
    actuator-bench tune paper_experiment --kind K --trials 24 --seed 0 --out runs/fair_suite/tune/paper_experiment/K
    actuator-bench suite --tuned runs/fair_suite/tune/paper_simulation/K --tuned runs/fair_suite/tune/paper_experiment/K ...

Usage::

    python scripts/fair_suite.py --trials 24 --seed 0 --jobs 2 --out runs/fair_suite
    python scripts/fair_suite.py --table runs/fair_suite/fair_suite.json      # the tables again
    python scripts/fair_suite.py --tasks --trials 24 --seed 0 --jobs 2 \
        --out runs/fair_suite_tasks_all  # multi-task tuning: each tune over every task of its base (tune --tasks all)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from actuator_bench.control.registry import REGISTRY, compared_kinds
from actuator_bench.outputs.files import atomic_write_text, write_json
from actuator_bench.outputs.report import report_html
from actuator_bench.runs.suite import TASKS, read_tuned, run_suite, suite_document


def _tune(args: tuple[str, str, int, int, str, str | None]) -> dict[str, Any]:
    """One tune (base, kind) written into its directory; what the table needs of it."""
    from actuator_bench.studies.tune import plan_tune, run_tune, write_tune

    base, kind, trials, seed, out, tasks = args
    t0 = time.perf_counter()
    res = run_tune(plan_tune(base, [], kind, trials=trials, seed=seed, on="nominal", tasks=tasks), nthread=1)
    write_tune(Path(out), res)
    return {"base": base, "kind": kind, "dir": out, "wall_s": time.perf_counter() - t0,
            "acceptable_trials": sum(1 for t in res.trials if t.acceptable),
            "best": None if res.best is None else {"params": res.best.params, "rms_error": res.best.rms_error,
                                                   "number": res.best.number},
            "defaults": {"rms_error": res.trials[0].rms_error, "acceptable": res.trials[0].acceptable}}


def _fmt(g: float | None) -> str:
    return "–" if g is None or not math.isfinite(g) else f"{g:.3g}"


def render(summary: dict[str, Any]) -> str:
    """The two Markdown tables of docs/suite.md from ``fair_suite.json``: the scores at the defaults and tuned,
    side by side; the tuned values."""
    bases = summary["bases"]
    rows = ["| kind | defaults: physically unacceptable in | defaults: geo-mean rms/pd | tuned: physically unacceptable in "
            "| tuned: geo-mean rms/pd | tuned: unacceptable tasks |", "|---|---:|---:|---:|---:|---|"]
    vals = ["| kind | " + " | ".join(f"tuned on `{b}` (trial of {summary['trials']})" for b in bases) + " |",
            "|---|" + "---|" * len(bases)]
    order = [k for k in compared_kinds() if k in summary["kinds"]]   # the registry's order (the file's is sorted)
    for k in order:
        row = summary["kinds"][k]
        sd, st = row["defaults"], row["tuned"]
        n = sd["tasks"]
        tuned = (f"{st['unacceptable']} of {n} | {_fmt(st['geo_mean_rms_vs_pd'])} | "
                 f"{', '.join(st['unacceptable_tasks']) or '-'}" if st else "– | – | no tuned values: "
                 + "; ".join(f"no acceptable trial on {b}" for b in bases if row["tunes"][b]["best"] is None))
        rows.append(f"| `{k}` | {sd['unacceptable']} of {n} | {_fmt(sd['geo_mean_rms_vs_pd'])} | {tuned} |")
        cells = []
        for b in bases:
            best = row["tunes"][b]["best"]
            cells.append("none of the trials acceptable" if best is None else
                         ", ".join(f"`{p}`={'rule' if v is None else f'{v:.3g}'}" for p, v in sorted(best["params"].items()))
                         + f" ({best['number']})")
        vals.append(f"| `{k}` | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n\n" + "\n".join(vals) + f"\n\nranking: {', '.join(summary['ranking'])}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2, help="tunes run at once (processes)")
    ap.add_argument("--kinds", default=None, help="comma-separated kinds (default: every tracking kind with tunables)")
    ap.add_argument("--tasks", action="store_true",
                    help="multi-task tuning: each tune runs every task of its base (tune --tasks all) instead of the "
                         "base's own sine")
    ap.add_argument("--out", default="runs/fair_suite")
    ap.add_argument("--table", default=None, metavar="FAIR_SUITE_JSON", help="only print the tables of an earlier run")
    a = ap.parse_args()
    if a.table is not None:
        print(render(json.loads(Path(a.table).read_text())))
        return
    out = Path(a.out)
    kinds = a.kinds.split(",") if a.kinds else [k for k in compared_kinds() if REGISTRY[k].tunable]
    bases = list(dict.fromkeys(t.scenario for t in TASKS))
    jobs = [(b, k, a.trials, a.seed, str(out / "tune" / b / k), "all" if a.tasks else None) for k in kinds for b in bases]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        tunes = list(pool.map(_tune, jobs))
    tune_s = time.perf_counter() - t0
    found = {(t["base"], t["kind"]): t for t in tunes}
    tuned_ok = [k for k in kinds if all(found[(b, k)]["best"] is not None for b in bases)]
    tuned = read_tuned([found[(b, k)]["dir"] for k in tuned_ok for b in bases], TASKS)
    t1 = time.perf_counter()
    run = run_suite(list(compared_kinds()), TASKS, tuned=tuned)
    suite_s = time.perf_counter() - t1
    doc = suite_document(run, os.getloadavg())
    (out / "suite").mkdir(parents=True, exist_ok=True)
    write_json(out / "suite" / "suite.json", doc)     # as `actuator-bench suite` writes them
    traces = {label: {t: c.trace for t, c in per.items()} for label, per in run.cells.items()}
    atomic_write_text(out / "suite" / "report.html", report_html(doc, traces))
    table = {k: {"defaults": doc["score"][k], "tuned": doc["score"].get(k + "@tuned"),
                 "tunes": {b: found[(b, k)] for b in bases}} for k in kinds}
    summary = {"trials": a.trials, "seed": a.seed, "tasks": a.tasks, "bases": bases, "kinds": table, "ranking": doc["ranking"],
               "tune_wall_s": tune_s, "suite_wall_s": suite_s, "load_average": list(os.getloadavg()), "cpus": os.cpu_count()}
    (out / "fair_suite.json").write_text(json.dumps(summary, indent=1, sort_keys=True, default=str))
    print(render(summary))
    print(f"\ntunes: {len(jobs)} x {a.trials} trials in {tune_s:.0f} s; suite: {len(run.cells)} labels x {len(TASKS)} "
          f"tasks in {suite_s:.0f} s; load average {os.getloadavg()[0]:.1f}")

if __name__ == "__main__":
    main()
