"""What the commands' handlers share: loading the scenario, the progress reporter, refusing a
``--set`` without effect, the batched commands' executor flags, and the lines a stopped command writes."""

from __future__ import annotations

import argparse
import sys

from ..config.scenario import Scenario, load_scenario
from ..errors import ScenarioError
from ..runs.stop import StopRequest
from .progress import TTY_DELAY, Progress


def progress(args: argparse.Namespace, label: str, delay: float = TTY_DELAY) -> Progress:
    """The command's progress reporter (``--quiet``: silent; the interval off a terminal was read
    from the environment when the command started: :func:`.options.prepare`)."""
    return Progress(label, quiet=args.quiet, interval=args._progress_interval, delay=delay)


def load(args: argparse.Namespace, kinds: tuple[str, ...] | None = None) -> Scenario:
    """The scenario of ``args.scenario`` with ``args.overrides``, validated (``kinds``: the
    controller kinds whose keys ``--set`` may name; None: the scenario's own)."""
    return load_scenario(args.scenario, args.overrides, kinds)


def refuse_sets(args: argparse.Namespace, allowed: tuple[str, ...] | None, refused: tuple[str, ...], why: str) -> None:
    """Refuse a ``--set`` that would have no effect on this command: a key under none of the
    ``allowed`` prefixes (None: any), or under one of the ``refused`` ones."""
    def under(key: str, prefixes: tuple[str, ...]) -> bool:
        return any(key == p or key.startswith(p + ".") for p in prefixes)

    for a in args.overrides:
        key = a.split("=", 1)[0].strip()
        if (allowed is not None and not under(key, allowed)) or under(key, refused):
            raise ScenarioError("--set", a, why)


def note(line: str) -> None:
    """Print ``line`` (e.g. which earlier outputs are replaced) on stdout, if there is one."""
    if line:
        print(line, flush=True)


def stop_line(stop: StopRequest, what: str) -> None:
    """The one line of a command stopped by a signal."""
    sys.stderr.write(f"actuator-bench: stopped by {stop.signal_name}: {what}\n")


def not_started(stop: StopRequest, what: str) -> bool:
    """True (and the one line said) when a stop came before ``what`` started: nothing was simulated,
    nothing of an earlier run removed."""
    if stop.requested:
        stop_line(stop, f"before {what} started; nothing simulated, nothing written")
    return stop.requested


def executor_flags(args: argparse.Namespace, what: str) -> int:
    """Check ``--executor``/``--scheduler``/``--chunk``/``--threads`` of a batched command (``what``: its name
    in the refusals) and return the chunk size (simulations per Dask task; 64 unless given)."""
    if args.executor == "dask":
        if args.scheduler is None:
            raise ScenarioError("--scheduler", None, "the address of a Dask scheduler with --executor dask, e.g. tcp://127.0.0.1:8786")
        if args.threads is not None:
            raise ScenarioError("--threads", args.threads,
                                "no --threads with --executor dask (each worker's batch uses its own CPUs)")
    else:
        for flag, value in (("--scheduler", args.scheduler), ("--chunk", args.chunk)):
            if value is not None:
                raise ScenarioError(flag, value, f"--executor dask (a local {what} has no scheduler and no chunks)")
    chunk = 64 if args.chunk is None else args.chunk
    if chunk < 1:
        raise ScenarioError("--chunk", args.chunk, "an integer >= 1")
    if args.threads is not None and args.threads < 1:
        raise ScenarioError("--threads", args.threads, "an integer >= 1")
    return int(chunk)
