"""``actuator-bench compare SCENARIO``: run a scenario once per controller variant; print a table,
write compare.json and one run directory per variant."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from ..config.scenario import Scenario
from ..runs.stop import StopRequest
from . import options
from .common import load, not_started, note, progress, refuse_sets, stop_line
from .exits import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK
from .live import after_live, rerun_setup, sinks


def register(sub: Any) -> None:
    sp = options.command(sub, "compare", handle,
                         "run a scenario once per controller variant; print a table, write compare.json",
                         stops_at_step=True)
    options.scenario(sp)
    options.out(sp, "output directory (default runs/compare_<scenario name>)")
    sp.add_argument("--variants", default=None, metavar="A,B,...", help="controller variants (default: all registered)")
    options.live(sp)
    options.quiet(sp)


def handle(args: argparse.Namespace) -> int:
    from ..config.scenario import with_kind
    from ..control.registry import REGISTRY
    from ..outputs.files import RunFiles, check_disk, clear_compare, ensure_writable_dir, output_dir, replaced_line, write_compare
    from ..runs.compare import compare, compare_document, format_table, parse_variants, variant_labels
    from ..runs.runner import RunPlan, plan_run, run_plan

    stop: StopRequest = args._stop
    refuse_sets(args, None, ("controller.kind",), "a key other than controller.kind: compare sets it to each of --variants")
    variants = parse_variants(args.variants)
    sc = load(args, tuple(variants))
    modes, url = rerun_setup(args)
    out = output_dir(args.out, "compare_", sc.name)
    labels = variant_labels(variants)   # the variants' sub-directories
    # every controller built (a plug-in imported and built) before anything runs
    plans: dict[str, RunPlan] = {label: plan_run(with_kind(sc, v)) for label, v in zip(labels, variants)}
    check_disk(out, list(plans.values()))   # before anything of an earlier compare is removed
    if not_started(stop, "the first variant"):
        return stop.exit_status
    note(replaced_line(out, clear_compare(out, dict.fromkeys([*REGISTRY, *labels]))))
    compare_id = f"compare-{sc.name}-{int(time.time())}"

    # one bar for the whole comparison, in control steps of every variant
    bar = progress(args, f"compare {sc.name}")
    total = sum(p.steps for p in plans.values())
    base = {name: sum(p.steps for p in list(plans.values())[:i]) for i, name in enumerate(plans)}

    def run_one(scv: Scenario, name: str) -> Any:
        ensure_writable_dir(out / name, create=True)
        files = RunFiles(out / name)
        store, metric_store = files.stores(plans[name])
        part = bar.part(base[name], total, detail=f"{name}, {list(plans).index(name) + 1} of {len(plans)}")
        # one recording per variant (same application), so the viewer can overlay them
        res = run_plan(plans[name], store=store, metric_store=metric_store, progress=part, stop=stop,
                       observers=sinks(args, modes, url, out / name, name, f"{compare_id}-{name}"))
        files.write(res)   # each variant is complete on disk as soon as it ran
        return res

    try:
        results = compare(sc, variants, run_one, stop=stop)
    finally:
        bar.close()
    path = write_compare(out, compare_document(results, sc.name, "interrupted" if stop.requested else "ok"))
    if args.figures and not stop.requested:
        from ..outputs import write_figures

        write_figures(out)
    print(format_table(results))
    print(f"-> {path}")
    if stop.requested:
        cut = [n for n, r in results.items() if r.interrupted is not None]
        done = [n for n, r in results.items() if r.interrupted is None]
        stop_line(stop, f"{len(done)} of {len(variants)} variants finished"
                        + (f", {cut[0]} cut at t={results[cut[0]].metrics['sim_time_s']:.6g} s" if cut else "")
                        + f"; kept in {path}")
        return stop.exit_status
    after_live(modes)
    failed = [n for n, r in results.items() if r.error is not None]
    for n in failed:
        sys.stderr.write(f"actuator-bench: error: variant {n}: {results[n].error}\n")
    bad = [n for n, r in results.items() if r.diverged is not None]
    for n in bad:
        sys.stderr.write(f"actuator-bench: variant {n}: {results[n].diverged}\n")
    return EXIT_BAD_INPUT if failed else EXIT_DIVERGED if bad else EXIT_OK
