"""The ``actuator-bench`` parser: ``--version`` and one sub-parser per command, each made by the
command's module (:func:`register`), which registers its handler with ``set_defaults(func=...)``."""

from __future__ import annotations

from . import analyze, bench, check, compare, figures, identify, probe, replay, reproduce, run, suite, sweep, tune
from .argparsing import ArgumentParser

#: the commands' modules, in the order ``--help`` lists them
COMMANDS = (run, compare, figures, sweep, suite, tune, analyze, bench, check, identify, replay, probe, reproduce)


def _version() -> str:
    """The installed distribution's version: built from ``actuator_bench.__version__`` (the one source,
    which pyproject.toml reads), so the two agree (tested)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("actuator-bench")
    except PackageNotFoundError:   # pragma: no cover - a checkout run without `pip install -e .`
        return "(not installed: no version metadata; see actuator_bench.__version__)"


def build_parser() -> ArgumentParser:
    """The parser of the whole command line (a usage error: one line, exit 2)."""
    p = ArgumentParser(prog="actuator-bench", description="MuJoCo testbench for friction- and backlash-compensating control.")
    p.add_argument("--version", action="version", version=f"actuator-bench {_version()}",
                   help="print the package version and exit")
    sub = p.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    for module in COMMANDS:
        module.register(sub)
    return p
