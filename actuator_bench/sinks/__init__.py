"""Sinks that read a run's traces: the live rerun stream (:mod:`.rerun_sink`) and the paper's figures
as PNG (:mod:`.figures`).

Both only read what the runner records; neither changes a run. Importing this package is cheap:
rerun is imported by :mod:`.rerun_sink` and matplotlib by :mod:`.figures`, each on first use.

Example
-------
>>> from actuator_bench.sinks import parse_rerun_modes
>>> sorted(parse_rerun_modes("save,serve"))
['save', 'serve']
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "RerunSink", "RerunModeError", "RerunDisplayError", "RerunConnectError", "RERUN_MODES",
    "check_rerun_modes", "parse_rerun_modes", "hold_servers", "write_figures",
]

#: live/recording modes of :class:`RerunSink` (``off`` is the absence of a sink)
RERUN_MODES: tuple[str, ...] = ("save", "spawn", "serve", "connect")


def parse_rerun_modes(spec: str | None) -> frozenset[str]:
    """``"off"``/``""``/None -> empty set; ``"save,spawn"`` or ``"save+spawn"`` -> {"save", "spawn"}.

    Raises ``ValueError`` naming the unknown mode.
    """
    if spec is None:
        return frozenset()
    parts = [p.strip() for p in spec.replace("+", ",").split(",") if p.strip()]
    modes = frozenset(p for p in parts if p != "off")
    unknown = sorted(modes - set(RERUN_MODES))
    if unknown:
        raise ValueError(f"--rerun: expected off or a combination of {', '.join(RERUN_MODES)}, got {spec!r}")
    if "off" in parts and modes:
        raise ValueError(f"--rerun: 'off' cannot be combined with other modes, got {spec!r}")
    return modes


def __getattr__(name: str) -> Any:  # lazy: keep `import actuator_bench.sinks` free of rerun/matplotlib
    if name in ("RerunSink", "RerunModeError", "RerunDisplayError", "RerunConnectError",
                "check_rerun_modes", "hold_servers"):
        from . import rerun_sink
        return getattr(rerun_sink, name)
    if name == "write_figures":
        from .figures import write_figures
        return write_figures
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
