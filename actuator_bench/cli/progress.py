"""The one progress reporter of the long commands (``run``, ``compare``, ``sweep``, ``suite``, ``identify``,
``check``, ``probe``): a bar with the elapsed time and an ETA on a terminal, a short line at a modest
interval off it (CI logs, notebooks, ``2> file``), nothing with ``--quiet``.

A :class:`Progress` is a ``progress(done, total)`` callback (the signature every loop of the package
reports through: :data:`actuator_bench.runs.runner.ProgressFn`); ``done`` and ``total`` are in any unit of
work proportional to wall time (control steps, substeps, chunks). A command made of several parts
hands each part :meth:`Progress.part`, which maps the part's own ``(done, total)`` into the
command's. Everything goes to ``stream`` (stderr by default): stdout, where the commands print
their results, never sees it.

* **On a terminal** (``stream.isatty()``): a bar redrawn in place at most every
  :data:`TTY_REFRESH` s, from :data:`TTY_DELAY` s after the start (a short command shows none),
  ended by a newline at :meth:`Progress.close`.
* **Off a terminal**: one line ``actuator-bench: LABEL: 42% after 31 s, ETA 43 s`` each time
  ``interval`` seconds have passed since the start or the last line (default
  :data:`DEFAULT_INTERVAL`, or the environment variable :data:`ENV`: seconds, or ``off``); no line
  at 100 % and none at :meth:`Progress.close` (the command's own output says it ended).

The ETA is :func:`eta`: the work left at the rate measured since the first report (the set-up before
the first report, e.g. building the model, is not counted in the rate).

Example
-------
>>> import io
>>> clock = iter([0.0, 1.0, 11.0, 31.0]).__next__       # a fake clock [s]: the start, then each report
>>> out = io.StringIO()
>>> p = Progress("run x", stream=out, interval=10.0, clock=clock)
>>> p(100, 1000); p(600, 1000); p(900, 1000)             # 50 units/s from t = 1 s, then 40 units/s
>>> print(out.getvalue(), end="")
actuator-bench: run x: 60% after 11 s, ETA 8 s
actuator-bench: run x: 90% after 31 s, ETA 4 s
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import time
from collections.abc import Callable
from typing import IO, Any, Literal

from ..errors import ScenarioError

#: environment variable: seconds between two progress lines off a terminal, or ``off`` (no lines)
ENV = "ACTUATOR_BENCH_PROGRESS"
#: seconds between two progress lines off a terminal (when :data:`ENV` is not set)
DEFAULT_INTERVAL = 10.0
#: seconds after the start before the bar shows on a terminal
TTY_DELAY = 2.0
#: least seconds between two redraws of the bar on a terminal
TTY_REFRESH = 0.2
#: characters of the bar (fewer, down to MIN_BAR_WIDTH, on a narrow terminal)
BAR_WIDTH = 30
MIN_BAR_WIDTH = 10


def interval_from_env(environ: Any = None) -> float | None:
    """The seconds between progress lines off a terminal that :data:`ENV` asks for (None: ``off``);
    :data:`DEFAULT_INTERVAL` when unset or empty. Anything else is refused (one line, exit 2 in the CLI).

    >>> interval_from_env({}), interval_from_env({ENV: "2.5"}), interval_from_env({ENV: "off"})
    (10.0, 2.5, None)
    """
    env = os.environ if environ is None else environ
    text = str(env.get(ENV, "")).strip()
    if not text:
        return DEFAULT_INTERVAL
    if text.lower() == "off":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ScenarioError(ENV, text, "seconds > 0 between two progress lines off a terminal, or off")
    return value


def eta(done: float, total: float, t_first: float, done_first: float, now: float) -> float | None:
    """Seconds left [s] at the rate measured since the first report: ``(total - done) / rate`` with
    ``rate = (done - done_first) / (now - t_first)`` [units/s]; None while no rate is measured (no
    time or no work since the first report).

    >>> eta(done=30, total=100, t_first=2.0, done_first=10, now=12.0)   # 2 units/s, 70 left
    35.0
    >>> eta(10, 100, 2.0, 10, 2.0) is None
    True
    """
    dt, dd = now - t_first, done - done_first
    if not (dt > 0 and dd > 0):
        return None
    return max(0.0, total - done) * dt / dd


def duration_text(seconds: float) -> str:
    """``seconds`` [s] for a person: ``7 s``, ``2 min 05 s``, ``1 h 02 min``.

    >>> duration_text(6.6), duration_text(125), duration_text(3725)
    ('7 s', '2 min 05 s', '1 h 02 min')
    """
    s = int(round(seconds))
    if s < 120:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """A ``progress(done, total)`` callback that shows how far a command is (module docstring).

    Parameters
    ----------
    label : str
        What runs, e.g. ``"compare paper_simulation"``.
    stream : file-like, optional
        Where to write (default: ``sys.stderr`` at construction).
    quiet : bool
        Write nothing (``--quiet``).
    interval : float or None, optional
        Seconds [s] between two lines off a terminal; None: none. Default :func:`interval_from_env`.
    delay : float
        Seconds [s] after the start before the bar shows on a terminal.
    clock : callable
        Monotonic seconds [s] (a fake clock in tests).
    """

    def __init__(self, label: str, *, stream: IO[str] | None = None, quiet: bool = False,
                 interval: float | None | Literal["env"] = "env", delay: float = TTY_DELAY,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = interval_from_env() if interval == "env" else interval
        self.delay = delay
        self.clock = clock
        self.t0 = clock()
        self.detail = ""            # the part running now (e.g. the variant), shown after the label
        self._first: tuple[float, float] | None = None   # (time, done) of the first report: the rate's origin
        self._last = self.t0        # time of the last line or redraw
        self._width = 0             # characters of the bar drawn last (to blank a longer one)
        self.lines = 0              # lines written off a terminal
        self.shown = False          # the bar is drawn on a terminal

    def __call__(self, done: float, total: float) -> None:
        if self.quiet:
            return
        now = self.clock()
        if self._first is None:
            self._first = (now, done)
        if self.tty:
            if now - self.t0 < self.delay or (now - self._last < TTY_REFRESH and done < total):
                return
            self._last = now
            self._draw(done, total, now)
        elif self.interval is not None and done < total and now - self._last >= self.interval:
            self._last = now
            self.stream.write(f"actuator-bench: {self.text(done, total, now)}\n")
            self.stream.flush()
            self.lines += 1

    def text(self, done: float, total: float, now: float) -> str:
        """``LABEL (DETAIL): P% after ELAPSED, ETA LEFT`` (the off-terminal line, without the prefix)."""
        frac = min(1.0, done / total) if total > 0 else 1.0
        what = f"{self.label} ({self.detail})" if self.detail else self.label
        return f"{what}: {int(100 * frac)}% after {duration_text(now - self.t0)}, ETA {self._eta_text(done, total, now)}"

    def _eta_text(self, done: float, total: float, now: float) -> str:
        assert self._first is not None
        left = eta(done, total, self._first[0], self._first[1], now)
        return "?" if left is None else duration_text(left)

    def _draw(self, done: float, total: float, now: float) -> None:
        frac = min(1.0, done / total) if total > 0 else 1.0
        what = f"{self.label} ({self.detail})" if self.detail else self.label
        tail = f" {frac * 100:5.1f}% {duration_text(now - self.t0)}, ETA {self._eta_text(done, total, now)}"
        # one line on the terminal (a wrapped line is never redrawn): the bar shrinks first, then the label
        room = shutil.get_terminal_size((120, 24)).columns - 1 - len(tail) - 3
        width = max(MIN_BAR_WIDTH, min(BAR_WIDTH, room - len(what)))
        if len(what) > room - width:
            what = what[:max(0, room - width - 3)] + "..."
        line = f"{what} [{'#' * int(width * frac):<{width}}]{tail}"
        self.stream.write("\r" + line + " " * max(0, self._width - len(line)))
        self.stream.flush()
        self._width = len(line)
        self.shown = True

    def part(self, base: float, total: float, scale: float = 1.0, detail: str = "") -> Callable[[float, float], None]:
        """The callback of one part of the command: its ``(k, n)`` is reported as ``base + scale*k``
        of ``total`` (the part's own ``n`` is not used); ``detail`` names it while it runs."""
        def report(k: float, n: float) -> None:
            self.detail = detail
            self(base + scale * k, total)
        return report

    def close(self) -> None:
        """End the bar's line on a terminal (nothing off it)."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False
