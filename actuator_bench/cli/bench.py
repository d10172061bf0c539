"""``actuator-bench bench``: speed of runs and sweeps against bare MuJoCo (the measurement:
:func:`actuator_bench.studies.bench.bench`); ratios printed as a table or ``--json``."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..control.kinds.eq42 import PAPER_SMOOTH_KIND
from . import options
from .exits import EXIT_OK


def register(sub: Any) -> None:
    sp = options.command(sub, "bench", handle, "speed against bare MuJoCo (single run and sweep)",
                         description="Speed of runs and sweeps against bare MuJoCo, measured in one process "
                                     "(ratios: machines are noisy).",
                         own_unrecognized=True)
    sp.add_argument("--json", action="store_true", help="print the figures as JSON")
    sp.add_argument("--repeat", type=int, default=5, help="repeats, each a timed run and its bare replay (at least 1)")
    sp.add_argument("--kind", default=None, help="controller.kind (default: the scenario's)")
    sp.add_argument("--sweep-n", type=int, default=64, help="variants of the sweep benchmark (0: skip)")
    sp.add_argument("--sweep-kind", default=PAPER_SMOOTH_KIND.name, help="controller.kind of the sweep variants")
    sp.add_argument("--sweep-duration", type=float, default=5.0, help="simulated seconds per sweep variant")
    options.set_option(sp, "scenario override of the run and sweep benchmarks (repeatable), e.g. plant.motors.drive=voltage")


def handle(args: argparse.Namespace) -> int:
    if args.repeat < 1:
        args.parser.error(f"--repeat: expected an integer >= 1, got {args.repeat}")
    if args.sweep_n < 0 or not args.sweep_duration > 0:
        args.parser.error(f"--sweep-n: expected >= 0 and --sweep-duration > 0 s, got {args.sweep_n}, {args.sweep_duration}")
    from ..studies.bench import bench  # imports mujoco: only when asked for

    out = bench(repeat=args.repeat, kind=args.kind, sweep_n=args.sweep_n, sweep_kind=args.sweep_kind,
                sweep_duration=args.sweep_duration, overrides=args.overrides)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:>28}: {v:.4g}" if isinstance(v, float) else f"{k:>28}: {v}")
    return EXIT_OK
