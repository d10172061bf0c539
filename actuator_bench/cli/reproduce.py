"""``actuator-bench reproduce SET``: a published set of experiments on the bench's own elements, each
number checked against the paper's (docs/lugre1995.md); SET.json, one CSV and one figure per experiment.

The sets (:data:`SETS`): ``lugre1995`` - Canudas de Wit, Olsson, Astrom, Lischinsky, IEEE TAC 40(3),
1995: stick-slip, presliding, frictional lag, break-away against the force rate, PID hunting on a unit
mass with the plant's native LuGre element (:func:`actuator_bench.studies.lugre1995.reproduce_lugre1995`).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..errors import ScenarioError, SimulationDiverged, did_you_mean
from ..runs.stop import Interrupted, StopRequest
from . import options
from .common import not_started, note, progress, stop_line
from .exits import EXIT_DIVERGED, EXIT_OK

#: the experiment sets, in the order ``--help`` lists them
SETS = ("lugre1995",)


def register(sub: Any) -> None:
    sp = options.command(sub, "reproduce", handle,
                         "a published set of experiments on the bench's own elements (lugre1995: the LuGre "
                         "paper's five); SET.json, a CSV and a figure per experiment", stops_at_step=True)
    sp.add_argument("set", choices=SETS, help="the experiment set: " + ", ".join(SETS))
    options.out(sp, "output directory (default runs/reproduce_<set>); what an earlier reproduction wrote there "
                    "is replaced")
    sp.add_argument("--experiments", default=None, metavar="a,b,...",
                    help="only these experiments of the set, in this order (default all; lugre1995: stick_slip, "
                         "presliding, frictional_lag, breakaway_vs_rate, pid_hunting)")
    sp.add_argument("--no-convergence", action="store_true",
                    help="skip the second pass at half the timestep (the convergence section of SET.json)")
    options.quiet(sp)


def _experiments(text: str | None, known: tuple[str, ...]) -> list[str] | None:
    """The ``--experiments`` list (None: all), each a known name, none twice, not empty."""
    if text is None:
        return None
    names = [n.strip() for n in text.split(",")]
    allowed = "a comma-separated list of " + ", ".join(known)
    if not text.strip() or any(not n for n in names):
        raise ScenarioError("--experiments", text, allowed + " (no empty names)")
    for n in names:
        if n not in known:
            raise ScenarioError("--experiments", n, allowed, did_you_mean(n, known))
    twice = [n for i, n in enumerate(names) if n in names[:i]]
    if twice:
        raise ScenarioError("--experiments", twice[0], allowed + ", each at most once")
    return names


def handle(args: argparse.Namespace) -> int:
    from ..outputs.files import clear_outputs, output_dir, replaced_line
    from ..studies import lugre1995 as study

    stop: StopRequest = args._stop
    names = _experiments(args.experiments, tuple(study.EXPERIMENTS))
    out = output_dir(args.out, "reproduce_", args.set)
    if not_started(stop, "the reproduction"):
        return stop.exit_status
    # every file of the set (not only the experiments asked for): none of an earlier reproduction is left
    # beside a lugre1995.json that does not list it
    note(replaced_line(out, clear_outputs(out, study.output_names()) if out.is_dir() else []))
    bar = progress(args, f"reproduce {args.set}")
    try:
        doc = study.reproduce_lugre1995(out, convergence=not args.no_convergence, experiments=names,
                                        progress=bar, stop=stop)
    except (Interrupted, SimulationDiverged) as exc:
        bar.close()
        unfinished = json.loads((out / "lugre1995.json").read_text())["unfinished"]
        done = unfinished["finished"]
        kept = (f"kept {', '.join(done)} (CSV, PNG) and lugre1995.json with an 'unfinished' section in {out}" if done
                else f"kept lugre1995.json with an 'unfinished' section in {out}")
        if isinstance(exc, Interrupted):
            stop_line(stop, f"in {unfinished['stopped_in']}; {len(done)} of {len(names or study.EXPERIMENTS)} "
                            f"experiments finished; {kept}")
            return stop.exit_status
        sys.stderr.write(f"actuator-bench: {exc} (in {unfinished['stopped_in']}); {kept}\n")
        return EXIT_DIVERGED
    finally:
        bar.close()
    for line in study.summary_lines(doc):
        print(line)
    print(f"-> {out / 'lugre1995.json'}, " + ", ".join(str(out / f"{n}.{{csv,png}}") for n in names or study.EXPERIMENTS))
    if stop.requested:   # the signal came after the last experiment: everything is written
        stop_line(stop, f"after the reproduction completed; its outputs are written in {out}")
        return stop.exit_status
    return EXIT_OK
