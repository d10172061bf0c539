"""``actuator-bench replay SCENARIO --data FILE --out DIR [--nominal FILE]``: run a scenario in a recording's
closed loop and score the simulation against the measurement as the EMPS benchmark does
(:func:`actuator_bench.studies.replay.replay`): ``replay.json``, ``traces.csv``, ``reference.csv``,
``scenario.yaml``, ``replay.png``.

The recording, the scenario and the model file are checked before anything in DIR is touched; then what
an earlier replay wrote there is replaced (one line says what), other files are left alone.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..config.scenario import builtin_names
from . import options
from .common import note, progress
from .exits import EXIT_DIVERGED, EXIT_OK


def register(sub: Any) -> None:
    sp = options.command(sub, "replay", handle,
                         "run a scenario in a recording's closed loop (its reference, gains, pulses) and score it as the "
                         "EMPS benchmark does: replay.json, traces.csv, replay.png", check=check)
    sp.add_argument("scenario", help=f"a YAML file or a built-in name ({', '.join(builtin_names())}); its controller "
                                     "must be the recording's loop (kind emps)")
    options.set_option(sp)
    sp.add_argument("--data", required=True, metavar="FILE",
                    help="the recording: the EMPS .mat layout, or a .csv / .npz recording with a reference "
                         "(docs/identification_emps.md)")
    sp.add_argument("--nominal", dest="replay_model", default=None, metavar="FILE",
                    help="replay an identified model instead of the scenario's plant: identify --data's identified.json "
                         "(mass, friction, offset; the asymmetric model if identified so) or nominal.yaml (mass, Fc, "
                         "Fv; the scenario's offset)")
    options.out(sp, "output directory (required); what an earlier replay wrote there is replaced")
    options.quiet(sp)


def check(args: argparse.Namespace) -> None:
    """``--out`` is required and ``--data`` is a path (one line, exit 2, before any file is read)."""
    if not args.data.strip():
        args.parser.error(f"--data: expected the path of a recording file, got {args.data!r}")
    if args.out is None:
        args.parser.error("--out DIR is required (the directory for replay.json, traces.csv, replay.png)")


def handle(args: argparse.Namespace) -> int:
    from ..outputs.files import output_dir, replaced_line
    from ..studies.replay import replay, summary_lines

    out = output_dir(args.out, "replay_", "")
    bar = progress(args, f"replay {args.scenario}")

    def replacing(removed: list[str]) -> None:
        note(replaced_line(out, removed))

    try:
        doc = replay(args.scenario, args.data, out, nominal=args.replay_model, overrides=args.overrides, progress=bar,
                     replacing=replacing)
    finally:
        bar.close()
    for line in summary_lines(doc):
        print(line)
    print(f"-> {out / 'replay.json'}, {out / 'traces.csv'}, {out / 'replay.png'}")
    return EXIT_OK if doc["status"] == "ok" else EXIT_DIVERGED
