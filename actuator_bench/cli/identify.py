"""``actuator-bench identify SCENARIO``: run an identification experiment on the scenario's plant and
estimate friction, backlash and inertias from the measurements; identified.json + nominal.yaml."""

from __future__ import annotations

import argparse
from typing import Any

from . import options
from .common import load, progress
from .exits import EXIT_OK


def register(sub: Any) -> None:
    sp = options.command(sub, "identify", handle,
                         "run an identification experiment on the scenario's plant; estimate friction, "
                         "backlash and inertias from the measurements; identified.json + nominal.yaml")
    options.scenario(sp)
    options.out(sp, "output directory (default runs/identify_<scenario name>)")
    options.quiet(sp)


def handle(args: argparse.Namespace) -> int:
    from ..outputs.files import output_dir, write_run
    from ..studies.identify import EXPERIMENT, identify, summary_lines, write_identified

    sc = load(args, (EXPERIMENT,))
    out = output_dir(args.out, "identify_", sc.name)
    bar = progress(args, f"identify {sc.name}")
    try:
        ident, res = identify(sc, progress=bar)
    finally:
        bar.close()
    write_run(res, out / "experiment")
    pj, py = write_identified(ident, sc, out)
    for line in summary_lines(ident):
        print(line)
    print(f"-> {pj}, {py}, {out / 'experiment'}")
    return EXIT_OK
