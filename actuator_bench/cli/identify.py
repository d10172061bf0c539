"""``actuator-bench identify``: estimate a drive's parameters, in one of two modes (exactly one).

``identify SCENARIO``
    run an identification experiment on the scenario's plant and estimate friction, backlash and
    inertias from the measurements (:mod:`actuator_bench.studies.identify`); ``identified.json``,
    ``nominal.yaml``, ``experiment/``.
``identify --data FILE --out DIR``
    identify a rigid axis (inertia, Coulomb and viscous friction, offset) from a recording of a real
    drive (the EMPS ``.mat`` layout, or the CSV / ``.npz`` schema of
    :mod:`actuator_bench.studies.recording`) with the EMPS benchmark's IDIM-LS or ``idim_lag``
    (:func:`actuator_bench.studies.idim.identify_from_recording`); ``identified.json``, ``nominal.yaml``.

An option of one mode given in the other is refused (one line naming it, exit 2), as are both modes
or neither. Everything is computed before anything in ``DIR`` is touched; then what an earlier
``identify`` wrote there is replaced (one line says what), other files are left alone.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from . import options
from .common import load, note, progress
from .exits import EXIT_OK

#: ``--friction``'s choices: the friction models of :data:`actuator_bench.studies.idim.FRICTION_MODELS` (written
#: out here so that building the parser does not import scipy; a test holds the two equal)
FRICTION_CHOICES = ("symmetric", "asymmetric")
#: ``--estimator``'s choices: :data:`actuator_bench.studies.idim.ESTIMATORS`
ESTIMATOR_CHOICES = ("idim_ls", "idim_lag")
#: the options of each mode (dest, as written), refused in the other
SCENARIO_ONLY = (("overrides", "--set"), ("nominal", "--nominal"))
DATA_ONLY = (("friction", "--friction"), ("estimator", "--estimator"))


def register(sub: Any) -> None:
    sp = options.command(sub, "identify", handle,
                         "estimate friction, backlash and inertias: from an experiment on a scenario's plant "
                         "(SCENARIO), or a rigid axis's inertia, friction and offset from a recording (--data FILE); "
                         "identified.json + nominal.yaml", check=check)
    options.scenario(sp, required=False, help="run identify's own experiment on this scenario's plant (or give "
                                              "--data instead): ")
    sp.add_argument("--data", default=None, metavar="FILE",
                    help="identify from a recording instead of an experiment: the EMPS .mat layout, or a .csv / .npz "
                         "recording (docs/identification_emps.md); needs --out")
    sp.add_argument("--friction", default=None, choices=FRICTION_CHOICES,
                    help="with --data: the friction model (default symmetric: M, Fv, Fc, offset; asymmetric adds "
                         "Fv+, Fc+, Fv-, Fc-)")
    sp.add_argument("--estimator", default=None, choices=ESTIMATOR_CHOICES,
                    help="with --data: the estimator of the top-level answer (default idim_ls, the EMPS benchmark's "
                         "IDIM-LS; idim_lag estimates the force-motion alignment); both are in identified.json")
    options.out(sp, "output directory (SCENARIO: default runs/identify_<scenario name>; required with --data); what "
                    "an earlier identify wrote there is replaced")
    options.quiet(sp)


def check(args: argparse.Namespace) -> None:
    """Exactly one of SCENARIO and ``--data``; no option of the other mode; ``--out`` with ``--data``
    (each refusal: one line, exit 2, before any file is read)."""
    error = args.parser.error
    if args.scenario is not None and args.data is not None:
        error(f"SCENARIO ({args.scenario!r}) and --data ({args.data!r}) are mutually exclusive: give exactly one "
              "(SCENARIO: identify's own experiment on its plant; --data FILE: identification from a recording)")
    if args.scenario is None and args.data is None:
        error("give exactly one of SCENARIO (identify's own experiment on its plant) and --data FILE "
              "(identification from a recording)")
    if args.data is not None:
        if not args.data.strip():
            error(f"--data: expected the path of a recording file, got {args.data!r}")
        for dest, flag in SCENARIO_ONLY:
            if getattr(args, dest):
                error(f"{flag} applies to SCENARIO (the experiment's scenario), not to --data FILE (a recording "
                      "holds its own plant)")
        if args.out is None:
            error("--out DIR is required with --data (the directory for identified.json and nominal.yaml)")
    else:
        for dest, flag in DATA_ONLY:
            if getattr(args, dest) is not None:
                error(f"{flag} applies to --data FILE (identification from a recording), not to SCENARIO")


def handle(args: argparse.Namespace) -> int:
    return _from_recording(args) if args.data is not None else _from_experiment(args)


def _from_experiment(args: argparse.Namespace) -> int:
    from ..outputs.files import IDENTIFY_OUTPUTS, clear_outputs, output_dir, replaced_line, write_run
    from ..studies.identified import summary_lines, write_identified
    from ..studies.identify import EXPERIMENT, identify

    sc = load(args, (EXPERIMENT,))
    out = output_dir(args.out, "identify_", sc.name)
    bar = progress(args, f"identify {sc.name}")
    try:
        ident, res = identify(sc, progress=bar)
    finally:
        bar.close()
    note(replaced_line(out, clear_outputs(out, IDENTIFY_OUTPUTS)))   # computed: now replace an earlier identify
    write_run(res, out / "experiment")
    pj, py = write_identified(ident, sc, out)
    for line in summary_lines(ident):
        print(line)
    print(f"-> {pj}, {py}, {out / 'experiment'}")
    return EXIT_OK


def _from_recording(args: argparse.Namespace) -> int:
    from ..outputs.files import output_dir, replaced_line
    from ..studies.idim import identify_from_recording, summary_lines

    out = output_dir(args.out, "identify_", "")   # --out is given (check): validated, not created
    bar = progress(args, f"identify {Path(args.data).name}")

    def replacing(removed: list[str]) -> None:   # everything computed; the earlier outputs go now
        bar.close()
        note(replaced_line(out, removed))

    try:
        doc = identify_from_recording(args.data, args.friction or FRICTION_CHOICES[0], out,
                                      args.estimator or ESTIMATOR_CHOICES[0], progress=bar, replacing=replacing)
    finally:
        bar.close()
    for line in summary_lines(doc):
        print(line)
    print(f"-> {out / 'identified.json'}, {out / 'nominal.yaml'}")
    return EXIT_OK
