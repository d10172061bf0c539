"""``actuator-bench sweep SCENARIO``: grid / Monte Carlo variants of a scenario on mujoco.batch (or
Dask); sweep.csv, summary.json, sweep.png, and the summary line on stdout."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import ScenarioError
from ..runs.stop import StopRequest, import_ahead
from . import options
from .common import executor_flags, load, not_started, note, progress, stop_line
from .exits import EXIT_BAD_INPUT, EXIT_OK


def register(sub: Any) -> None:
    sp = options.command(sub, "sweep", handle,
                         "grid / Monte Carlo variants of a scenario on mujoco.batch; sweep.csv + sweep.png",
                         stops_at_step=True)
    options.scenario(sp)
    sp.add_argument("--grid", action="append", default=[], metavar="KEY=v1,v2,...", help="swept key and its values; repeatable")
    sp.add_argument("--random", action="append", default=[], metavar="KEY=normal(mu,sd)|uniform(a,b)",
                    help="randomly drawn key; repeatable (with --n)")
    sp.add_argument("--n", type=int, default=None, help="number of random draws (with --random)")
    sp.add_argument("--seed", type=int, default=None, help="seed of the random draws (with --random; default 0)")
    options.out(sp, "output directory (default runs/sweep_<scenario name>)")
    sp.add_argument("--executor", choices=("local", "dask"), default="local")
    sp.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (with --executor dask)")
    sp.add_argument("--chunk", type=int, default=None, help="variants per Dask task, one mujoco.batch each "
                    "(with --executor dask; default 64)")
    sp.add_argument("--threads", type=int, default=None, help="mujoco.batch threads of a local sweep (default: one per CPU)")
    options.quiet(sp)


def handle(args: argparse.Namespace) -> int:
    from ..outputs.files import SWEEP_OUTPUTS, clear_outputs, output_dir, replaced_line
    from ..runs.sweep import (
        PLOT_IMPORTS,
        build_variants,
        parse_sweep,
        run_sweep,
        spec_kinds,
        write_csv,
        write_plot,
        write_summary,
    )

    stop: StopRequest = args._stop
    import_ahead(*PLOT_IMPORTS)   # ready when the sweep ends: sweep.png is written also after a stop

    # flags that would have no effect are refused, not ignored
    if not args.random:
        for flag, value in (("--n", args.n), ("--seed", args.seed)):
            if value is not None:
                raise ScenarioError(flag, value, "--random KEY=normal(mu,sd)|uniform(a,b) (it applies to the random draws only)")
    chunk = executor_flags(args, "sweep")
    spec = parse_sweep(args.grid, args.random, 0 if args.n is None else args.n, 0 if args.seed is None else args.seed)
    # validates the base scenario and --set: a controller key is accepted when a variant's kind reads it (as in
    # compare and in the Python sweep), e.g. controller.params with --grid controller.kind=pd,./file.py:Name
    kinds = spec_kinds(args.scenario, args.overrides, spec)
    base = load(args, kinds)
    out = output_dir(args.out, "sweep_", base.name)
    build_variants(args.scenario, args.overrides, spec)   # every refusal before anything is removed
    if not_started(stop, "the sweep"):
        return stop.exit_status
    note(replaced_line(out, clear_outputs(out, SWEEP_OUTPUTS)))
    bar = progress(args, f"sweep {base.name} ({len(spec.variants)} variants)", delay=0.5)
    try:
        results = run_sweep(args.scenario, args.overrides, spec, executor=args.executor, scheduler=args.scheduler,
                            chunk=chunk, nthread=args.threads, progress=bar, stop=stop)
    finally:
        bar.close()
    write_csv(out / "sweep.csv", spec, results)
    write_plot(out / "sweep.png", spec, results)
    write_summary(out / "summary.json", spec, results)
    # the summary line
    done = [r for r in results if r.get("status") != "interrupted"]   # an interrupted row is never judged here
    n_cut = len(results) - len(done)
    n_bad = sum(1 for r in done if r.get("status") != "ok")
    n_unacc = sum(1 for r in done if r.get("acceptable") is not True)
    cut = f"{n_cut} interrupted, not judged; of the {len(done)} finished: " if n_cut else ""
    print(f"{len(results)} variants ({cut}{n_bad} not ok, {n_unacc} physically unacceptable) -> {out / 'sweep.csv'}, "
          f"{out / 'summary.json'}, {out / 'sweep.png'}")
    if stop.requested:
        stop_line(stop, f"{len(done)} of {len(results)} variants finished, {n_cut} marked interrupted "
                        f"in {out / 'sweep.csv'} (with the metrics of what they simulated)")
        return stop.exit_status
    failed = [(i, r) for i, r in enumerate(results) if r.get("status") == "controller_error"]
    for i, r in failed:
        sys.stderr.write(f"actuator-bench: error: variant {i} ({' '.join(spec.variants[i])}): controller.kind "
                         f"{r.get('kind')!r}: {r.get('controller_error')}\n")
    return EXIT_BAD_INPUT if failed else EXIT_OK
