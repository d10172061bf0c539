"""The one place where what a command did becomes the process's exit status.

====  ==========================================================================================
0     success (``--help`` and ``--version`` too)
2     bad input: one line on stderr naming key, value and what is allowed (a usage error of the
      parser, a :class:`~actuator_bench.errors.ScenarioError`, a missing or unreadable file, no C
      compiler for the native callbacks), or a plug-in controller that cannot be loaded or built,
      or fails while running (one line naming it; what was recorded is still written), or a
      ``--rerun`` mode that could not work / a recording that failed (the run is written)
3     the simulation diverged (one line saying when and where; what was recorded is still written)
130   stopped by SIGINT (Ctrl-C), 143 by SIGTERM: 128 + the signal. ``run``, ``compare``,
      ``sweep`` and ``reproduce`` (``stops_at_step``) stop at the next control step (``reproduce``:
      within a few thousand physics steps) and write what they have (one line says so; they return
      ``stop.exit_status``); the other commands stop at once (one line)
====  ==========================================================================================

A command's handler (``args.func``) returns 0, 2 or 3 for what it ran (it writes the line that says
why) or ``stop.exit_status``; what it raises is mapped here, in :func:`exit_status`.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence

from ..errors import NativeBuildError, ScenarioError, SimulationDiverged
from ..runs.stop import StopRequest, raise_on_signals
from .options import prepare

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3


class UsageExit(SystemExit):
    """What the parser's ``error`` raises (:class:`~actuator_bench.cli.argparsing.ArgumentParser`; status 2,
    the one line already written); a command that finds a bad combination of options after parsing
    ends the same way (``args.parser.error(...)``)."""


def exit_status(parser: argparse.ArgumentParser, argv: Sequence[str], stop: StopRequest) -> int:
    """Parse ``argv``, run the command it names and return the exit status (see the module's table).

    ``stop`` is set by SIGINT/SIGTERM from before the parsing (:func:`~actuator_bench.runs.stop.stop_on_signals`):
    a command that stops at a control step reads it as ``args._stop``; for the others a signal (or
    one received while the command started) raises at once and becomes the one line and 128 + signal.
    """
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:   # argparse: --help (0) or one line of bad usage (2); returned, not raised
        return _usage_status(exc)
    if args.stops_at_step:
        # SIGINT/SIGTERM only set a flag: the loops stop at the next control step and the command
        # writes what it has (no KeyboardInterrupt inside MuJoCo or mujoco.batch's threads)
        args._stop = stop
        return _run(args)
    try:   # the other commands stop at once: one line, 128 + the signal
        with raise_on_signals(stop):
            return _run(args)
    except KeyboardInterrupt as exc:
        return _interrupted(exc)


def _run(args: argparse.Namespace) -> int:
    try:
        prepare(args)
        return _recorded(args, args.func(args))
    except UsageExit as exc:   # a bad combination of options the command found after parsing: one line written
        return _usage_status(exc)
    except NativeBuildError as exc:
        sys.stderr.write(f"{exc}\n")
        return EXIT_BAD_INPUT
    except ScenarioError as exc:
        sys.stderr.write(f"actuator-bench: error: {exc}\n")
        return EXIT_BAD_INPUT
    except FileNotFoundError as exc:
        sys.stderr.write(f"actuator-bench: error: {exc}\n")
        return EXIT_BAD_INPUT
    except SimulationDiverged as exc:  # pragma: no cover - run handles it; probes should not diverge
        sys.stderr.write(f"actuator-bench: {exc}\n")
        return EXIT_DIVERGED
    except OSError as exc:
        sys.stderr.write(f"actuator-bench: error: {exc.filename or ''}: {exc.strerror or exc}\n")
        return EXIT_BAD_INPUT


def _usage_status(exc: SystemExit) -> int:
    return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT


def _recorded(args: argparse.Namespace, status: int) -> int:
    """Exit 2 after a run whose requested rerun mode could not work or whose recording failed
    (the run's outputs are written; the reason was printed as one line; :mod:`.live`)."""
    failed = getattr(args, "_rerun_error", None) or any(s.error for s in getattr(args, "_sinks", []))
    return EXIT_BAD_INPUT if status == EXIT_OK and failed else status


def _interrupted(exc: KeyboardInterrupt) -> int:
    signum = getattr(exc, "signum", signal.SIGINT)
    sys.stderr.write(f"actuator-bench: stopped by {signal.Signals(signum).name}\n")
    return 128 + signum
