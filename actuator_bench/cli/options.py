"""The options several commands share, defined once, and what they need before a command runs.

Each command's module (:mod:`.run`, :mod:`.sweep`, ...) makes its sub-parser with :func:`command`
(which registers its handler: ``set_defaults(func=...)``) and adds the groups it takes:
:func:`scenario` (SCENARIO, ``--set``, ``--nominal``), :func:`out`, :func:`live` (``--rerun``,
``--rerun-url``, ``--figures``), :func:`quiet` (``-q/--quiet``: the commands that report progress).
:func:`prepare` then runs the command's own check of its options' combination (``check``: e.g.
``identify``'s two modes) and reads what those groups need from outside the command line (the
progress interval, the ``--nominal`` file) before the handler runs.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from ..config.scenario import builtin_names
from .progress import interval_from_env

#: a command's handler: the parsed arguments -> its exit status (:mod:`.exits`)
Handler = Callable[[argparse.Namespace], int]
#: a command's check of its options' combination, run first by :func:`prepare` (refuses by ``args.parser.error``)
Check = Callable[[argparse.Namespace], None]


def command(sub: Any, name: str, func: Handler, help: str, *, stops_at_step: bool = False,
            check: Check | None = None, **kwargs: Any) -> argparse.ArgumentParser:
    """Add the sub-command ``name`` to ``sub`` (the ``add_subparsers`` action) with its handler.

    ``stops_at_step``: SIGINT/SIGTERM stop the command at its next control step and it writes what it
    has (``args._stop``); otherwise a signal stops it at once. In the handler, ``args.parser`` is the
    sub-parser (``args.parser.error(message)``: a one-line usage error, exit 2). ``check``: the
    command's refusal of a combination of options, before any file is read (:func:`prepare`).
    """
    sp = sub.add_parser(name, help=help, **kwargs)
    sp.set_defaults(func=func, parser=sp, stops_at_step=stops_at_step, reports_progress=False, nominal=None,
                    check=check)
    return sp


def set_option(sp: argparse.ArgumentParser,
               help: str = "override a scenario key (dotted, YAML-parsed value); repeatable") -> None:
    """``--set KEY=VALUE`` (repeatable) into ``args.overrides``."""
    sp.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help)


def scenario(sp: argparse.ArgumentParser, required: bool = True, help: str = "") -> None:
    """SCENARIO (a YAML file or a built-in name), ``--set``, ``--nominal FILE``; ``required=False``: SCENARIO
    may be left out (``args.scenario`` None; the command says what replaces it, ``help`` is prepended)."""
    names = f"a YAML file or a built-in name ({', '.join(builtin_names())})"
    if required:
        sp.add_argument("scenario", help=f"{help}{names}")
    else:
        sp.add_argument("scenario", nargs="?", default=None, help=f"{help}{names}")
    set_option(sp)
    sp.add_argument("--nominal", default=None, metavar="FILE",
                    help="a YAML file with a nominal: section (e.g. identify's nominal.yaml), applied as "
                         "nominal.* overrides before --set")


def out(sp: argparse.ArgumentParser, help: str) -> None:
    """``--out DIR``: the output directory (``help`` says its default)."""
    sp.add_argument("--out", default=None, help=help)


def json_flag(sp: argparse.ArgumentParser, help: str = "print the full result as JSON") -> None:
    sp.add_argument("--json", action="store_true", help=help)


def live(sp: argparse.ArgumentParser) -> None:
    """``--rerun MODE``, ``--rerun-url URL``, ``--figures`` (run and compare; checked by :mod:`.live`)."""
    sp.add_argument("--rerun", default="off", metavar="MODE",
                    help="off | save | spawn | serve | connect; combine with commas, e.g. save,spawn "
                         "(save writes DIR/recording.rrd)")
    sp.add_argument("--rerun-url", default=None, metavar="URL",
                    help="with --rerun connect: the viewer's gRPC URL (default rerun+http://127.0.0.1:9876/proxy)")
    sp.add_argument("--figures", action="store_true", help="also write the paper's figures into DIR/figures/")


def quiet(sp: argparse.ArgumentParser) -> None:
    """``-q/--quiet``, for a command that reports its progress (:mod:`.progress`)."""
    sp.add_argument("-q", "--quiet", action="store_true",
                    help="no progress (the bar with ETA on a terminal, a line every 10 s on stderr off it)")
    sp.set_defaults(reports_progress=True)


def prepare(args: argparse.Namespace) -> None:
    """Before the handler runs (a refusal here is bad input, exit 2, before anything ran): the
    command's ``check`` of its options' combination, the progress interval off a terminal
    (``ACTUATOR_BENCH_PROGRESS``: a bad value is refused) and the ``--nominal`` file turned into
    ``nominal.*`` overrides ahead of ``--set`` (a ``--set`` of the same key wins)."""
    if args.check is not None:
        args.check(args)
    if args.reports_progress:
        args._progress_interval = interval_from_env()
    if args.nominal is not None:
        from ..config.overrides import nominal_overrides

        given = {a.split("=", 1)[0].strip() for a in args.overrides}   # a --set of the same key wins
        args.overrides = [a for a in nominal_overrides(args.nominal) if a.split("=", 1)[0] not in given] \
            + list(args.overrides)
