"""``actuator-bench tune SCENARIO --kind K``: a kind's declared tunable keys tuned with Optuna's TPE (seeded);
tune.json, trials.csv, history.png, tuned.yaml, and the summary line on stdout (the study:
:mod:`actuator_bench.studies.tune`)."""

from __future__ import annotations

import argparse
from typing import Any

from ..runs.stop import StopRequest, import_ahead
from . import options
from .common import not_started, note, progress, stop_line
from .exits import EXIT_OK


def register(sub: Any) -> None:
    sp = options.command(sub, "tune", handle, "tune a kind's declared keys with Optuna TPE; tune.json, trials.csv, "
                         "history.png, tuned.yaml", stops_at_step=True)
    options.scenario(sp)
    sp.add_argument("--kind", required=True, help="the controller kind tuned (a built-in kind with tunable keys)")
    sp.add_argument("--keys", default=None, metavar="K1,K2",
                    help="a subset of the kind's tunable keys, dotted under controller. (default: all it declares)")
    sp.add_argument("--trials", type=int, default=24, help="trials, the first one the scenario's own values (default 24)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the TPE sampler and of the --random draws (default 0)")
    sp.add_argument("--on", default="nominal", metavar="nominal|plant",
                    help="what the trials simulate: nominal (default) the plant built from the nominal model; plant "
                         "the scenario's plant as given (tuning on the plant's truth)")
    sp.add_argument("--random", action="append", default=[], metavar="KEY=normal(mu,sd)|uniform(a,b)",
                    help="robust tuning: a plant.* key drawn for every trial (the same --n draws each); repeatable")
    sp.add_argument("--n", type=int, default=None, help="number of plant draws per trial (with --random)")
    sp.add_argument("--objective", default=None, metavar="worst|q90",
                    help="over the draws (with --random): worst (default) the largest rms error, q90 its 90th percentile")
    sp.add_argument("--tasks", default=None, metavar="all|T1,T2",
                    help="multi-task tuning: the suite's tasks built on SCENARIO (all, or their names) run by every "
                         "trial; the objective is the geo-mean of their rms errors, acceptable only when every task is")
    options.out(sp, "output directory (default runs/tune_<scenario name>_<kind>)")
    sp.add_argument("--threads", type=int, default=None, help="mujoco.batch lanes of a trial's draws (default: one per CPU)")
    options.quiet(sp)


def handle(args: argparse.Namespace) -> int:
    from ..errors import ScenarioError
    from ..outputs.files import clear_outputs, output_dir, replaced_line
    from ..studies.tune import TUNE_OUTPUTS, plan_tune, run_tune, write_tune

    stop: StopRequest = args._stop
    import_ahead("optuna", "matplotlib", "matplotlib.pyplot")   # ready when the study ends, also after a stop
    if args.threads is not None and args.threads < 1:
        raise ScenarioError("--threads", args.threads, "an integer >= 1")
    keys = None if args.keys is None else [k for k in args.keys.split(",")]
    if keys is not None and any(not k.strip() for k in keys):
        raise ScenarioError("--keys", args.keys, "comma-separated tunable keys, none empty")
    plan = plan_tune(args.scenario, args.overrides, args.kind, keys, args.trials, args.seed, args.on, args.random,
                     args.n, args.objective, args.tasks)
    out = output_dir(args.out, "tune_", f"{plan.scenario.name}_{plan.kind}")
    if not_started(stop, "the tune"):
        return stop.exit_status
    note(replaced_line(out, clear_outputs(out, TUNE_OUTPUTS)))
    draws = f", {len(plan.draws)} plant draws each" if plan.random else ""
    if plan.tasks:
        draws = f", {len(plan.tasks)} tasks ({len(plan.draws)} distinct simulations) each"
    bar = progress(args, f"tune {plan.scenario.name} --kind {plan.kind} ({plan.trials} trials{draws}, on {plan.on})",
                   delay=0.5)
    try:
        res = run_tune(plan, progress=bar, stop=stop, nthread=args.threads)
    finally:
        bar.close()
    written = write_tune(out, res)
    files = ", ".join(str(p) for p in written)
    fin = res.finished
    n_ok = sum(1 for t in fin if t.acceptable)
    d = res.trials[0] if res.trials and res.trials[0].finished else None
    what = "rms_error" if plan.objective == "rms" else f"{plan.objective} rms_error"
    if res.best is None:
        print(f"tune {plan.scenario.name} --kind {plan.kind} (on {plan.on}): no physically acceptable trial among the "
              f"{len(fin)} finished; no tuned.yaml -> {files}")
    else:
        b = res.best
        vs = f" vs {d.rms_error:.6g} rad of the defaults (trial 0, {'acceptable' if d.acceptable else 'UNACCEPTABLE'})" \
            if d is not None else ""
        params = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in b.params.items())
        on_given = ""
        if res.tuned is not None:
            t = res.tuned["tuned"]
            rms = "nan" if t["rms_error"] is None else f"{t['rms_error']:.6g}"
            on_given = (f"; tuned.yaml on the scenario as given: {what.split()[-1]} {rms} rad, "
                        f"{'physically acceptable' if t['acceptable'] else 'physically UNACCEPTABLE'}")
        print(f"tune {plan.scenario.name} --kind {plan.kind} (on {plan.on}): best trial {b.number} of {len(fin)} "
              f"({n_ok} acceptable): {params}: {what} {b.rms_error:.6g} rad{vs}{on_given} -> {files}")
    if stop.requested:
        stop_line(stop, f"{len(fin)} of {plan.trials} trials finished (the best chosen among them), "
                        f"{len(res.trials) - len(fin)} interrupted, not ranked; written in {out}")
        return stop.exit_status
    return EXIT_OK
