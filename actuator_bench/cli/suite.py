"""``actuator-bench suite``: every controller kind on the standard task suite (docs/suite.md); the
scorecard on stdout, suite.json and report.html in ``--out``."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from ..runs.stop import StopRequest, import_ahead
from . import options
from .common import executor_flags, not_started, note, progress, stop_line
from .exits import EXIT_BAD_INPUT, EXIT_OK

#: what the command writes in ``--out`` (and replaces there, nothing else)
SUITE_OUTPUTS = ("suite.json", "report.html")


def register(sub: Any) -> None:
    sp = options.command(sub, "suite", handle,
                         "every controller kind on the standard task suite; suite.json + report.html",
                         stops_at_step=True)
    sp.add_argument("--kinds", default=None, metavar="K,...",
                    help="built-in controller kinds (default: all but the experiment kinds; pd, the baseline, always runs)")
    sp.add_argument("--controller", action="append", default=[], metavar="PLUGIN",
                    help="a plug-in controller (package.module:Name, path/to/file.py:Name or an entry point); repeatable")
    sp.add_argument("--tuned", action="append", default=[], metavar="DIR",
                    help="a built-in kind with the values an `actuator-bench tune` run found (its --out DIR or tune.json; "
                         "one tune per base scenario of the tasks, set on the tasks built on it); runs as KIND@tuned; "
                         "repeatable")
    sp.add_argument("--tasks", default=None, metavar="T,...",
                    help="a subset of the suite's tasks (default: all; a subset's score is not the suite's)")
    options.out(sp, "output directory (default runs/suite)")
    sp.add_argument("--executor", choices=("local", "dask"), default="local")
    sp.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (with --executor dask)")
    sp.add_argument("--chunk", type=int, default=None,
                    help="batchable runs per Dask task, one mujoco.batch each (with --executor dask; default 64)")
    sp.add_argument("--threads", type=int, default=None, help="mujoco.batch threads of a local suite (default: one per CPU)")
    options.quiet(sp)


def _cut_text(doc: dict[str, Any]) -> str:
    """When the stop came: the (kind, task) runs finished, and where the ones cut short stopped."""
    cells = [(k, t, c) for k, per in doc["results"].items() for t, c in per.items()]
    done = [x for x in cells if x[2].get("status") != "interrupted"]
    cut = [x for x in cells if x[2].get("status") == "interrupted" and x[2].get("control_steps")]
    text = f"after {doc['timing']['wall_s']:.1f} s, {len(done)} of {len(cells)} (kind, task) runs finished"
    if cut:
        k, t, c = cut[0]
        more = f" and {len(cut) - 1} more" if len(cut) > 1 else ""
        text += f", {k} on {t}{more} cut at t={c.get('sim_time_s', 0.0):.6g} s"
    return text


def handle(args: argparse.Namespace) -> int:
    from ..outputs.files import atomic_write_text, clear_outputs, ensure_writable_dir, output_dir, replaced_line, write_json
    from ..runs.suite import format_scorecard, parse_kinds, read_tuned, run_suite, select_tasks, suite_document, validate

    stop: StopRequest = args._stop
    import_ahead("matplotlib.figure", "matplotlib.backends.backend_agg")   # the report is written also after a stop
    chunk = executor_flags(args, "suite")
    kinds = parse_kinds(args.kinds, args.controller)
    tasks = select_tasks(args.tasks)
    tuned = read_tuned(args.tuned, tasks)
    validate(kinds, tasks, tuned)   # every task valid for every kind, every plug-in built: before anything is removed
    out = output_dir(args.out, "", "suite")
    if not_started(stop, "the suite"):
        return stop.exit_status
    ensure_writable_dir(out, create=True)
    note(replaced_line(out, clear_outputs(out, SUITE_OUTPUTS)))
    bar = progress(args, f"suite ({len(kinds) + len(tuned)} kinds x {len(tasks)} tasks)", delay=0.5)
    try:
        run = run_suite(kinds, tasks, executor=args.executor, scheduler=args.scheduler, chunk=chunk,
                        nthread=args.threads, progress=bar, stop=stop, tuned=tuned)
    finally:
        bar.close()
    doc = suite_document(run, os.getloadavg())
    write_json(out / "suite.json", doc)
    from ..outputs.report import report_html

    traces = {label: {t: c.trace for t, c in per.items()} for label, per in run.cells.items()}
    atomic_write_text(out / "report.html", report_html(doc, traces))
    print(format_scorecard(doc))
    print(f"-> {out / 'suite.json'}, {out / 'report.html'}")
    if stop.requested:
        stop_line(stop, _cut_text(doc) + "; kinds with a task cut short are not ranked; kept in " + str(out / "suite.json"))
        return stop.exit_status
    failed = [(k, t, c) for k, per in doc["results"].items() for t, c in per.items() if c.get("status") == "controller_error"]
    for k, t, c in failed:
        sys.stderr.write(f"actuator-bench: error: kind {k} on task {t}: {c.get('controller_error')}\n")
    return EXIT_BAD_INPUT if failed else EXIT_OK
