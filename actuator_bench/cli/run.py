"""``actuator-bench run SCENARIO``: simulate a scenario; write scenario.yaml, traces.npz, metrics.json."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..runs.stop import StopRequest
from . import options
from .common import load, not_started, note, progress, stop_line
from .exits import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK
from .live import after_live, rerun_setup, sinks


def register(sub: Any) -> None:
    sp = options.command(sub, "run", handle, "simulate a scenario; write scenario.yaml, traces.npz, metrics.json",
                         stops_at_step=True)
    options.scenario(sp)
    options.out(sp, "output directory (default runs/<scenario name>); what an earlier run wrote there is replaced")
    options.live(sp)
    options.quiet(sp)


def handle(args: argparse.Namespace) -> int:
    from ..judge.metrics import verdict_line
    from ..outputs.files import RunFiles, output_dir, replaced_line
    from ..runs.runner import plan_run, run_plan

    stop: StopRequest = args._stop
    sc = load(args)
    modes, url = rerun_setup(args)
    out = output_dir(args.out, "", sc.name)
    plan = plan_run(sc)                 # builds the controller; refuses an absurd duration
    files = RunFiles(out)
    files.check_space(plan)             # before anything of an earlier run is removed
    if not_started(stop, "the run"):
        return stop.exit_status
    note(replaced_line(out, files.clear()))
    store, metric_store = files.stores(plan)
    bar = progress(args, f"run {sc.name}")
    # the recording's final flush (in rerun's threads) overlaps the writing of the run's files
    live_sinks = sinks(args, modes, url, out, sc.name, block_on_finish=False)
    try:
        res = run_plan(plan, store=store, metric_store=metric_store, progress=bar, observers=live_sinks, stop=stop)
    finally:
        bar.close()
    files.write(res)
    if args.figures and not stop.requested:
        from ..outputs import write_figures

        write_figures(out)
    for sink in live_sinks:
        sink.wait()
    m = res.metrics
    if stop.requested:
        if res.interrupted is not None:
            stop_line(stop, f"t={m['sim_time_s']:.6g} s of {sc.sim.duration:g} s reached (control step "
                            f"{m['control_steps']}); kept {m['control_steps']} samples in {out}")
        else:
            stop_line(stop, f"after the run completed; its outputs are written in {out}")
        return stop.exit_status
    if res.error is not None:
        sys.stderr.write(f"actuator-bench: error: {res.error}; kept {m['control_steps']} samples in {out}\n")
        return EXIT_BAD_INPUT
    if res.diverged is not None:
        sys.stderr.write(f"actuator-bench: {res.diverged}; kept {m['control_steps']} samples in {out}\n")
        return EXIT_DIVERGED
    # the tracking score and, next to it, the verdict named as what it is: physical acceptability
    print(f"{sc.name}: rms_error {m['rms_error']:.6g} rad, {verdict_line(m)}; "
          f"max_error {m['max_error']:.6g} rad, u_rms {m['u_rms']:.6g} N*m, {m['steps']} steps in "
          f"{m['wall_time_s']:.3f} s ({m['realtime_factor']:.1f}x real time) -> {out}")
    after_live(modes)
    return EXIT_OK
