"""The reference: its section (one frozen dataclass per ``reference.kind``) and the trajectory theta_d(t)
with its exact derivatives (no differentiation noise), evaluated once for every control instant, vectorised.

``reference.kind: table`` reads theta_d from a CSV file (:func:`load_table`): linear interpolation
between its samples, held at the first value before the first sample and at the last after the last;
omega_d is the interpolant's slope (that of the segment ``[t_i, t_i+1)`` holding t; 0 outside the
table) and alpha_d is 0 (the interpolant's second derivative between knots: its impulses at the knots
are not represented). A relative ``reference.file`` is relative to the scenario file's directory
(:func:`actuator_bench.config.scenario.load_scenario` resolves it; one given with ``--set`` is relative
to the working directory).

Example
-------
>>> import numpy as np
>>> th, om, al = reference_arrays(SineReference(amplitude=1.0, frequency=0.5), np.array([1.0]))
>>> round(float(th[0]), 12), round(float(om[0]), 12)
(0.0, -3.14159265359)
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..fields import param

# ---- the reference section of a scenario (reference.kind chooses the dataclass)


@dataclass(frozen=True)
class SineReference:
    """theta_d = offset + amplitude * sin(2*pi*frequency*t + phase)."""

    kind: str = param("sine", "-", "reference kind", choices=("sine",))
    amplitude: float = param(2.0, "rad", "amplitude")
    frequency: float = param(0.1, "Hz", "frequency", gt=0)
    offset: float = param(0.0, "rad", "offset")
    phase: float = param(0.0, "rad", "phase at t = 0")


@dataclass(frozen=True)
class StepReference:
    """theta_d = offset + amplitude * (t >= time)."""

    kind: str = param("step", "-", "reference kind", choices=("step",))
    amplitude: float = param(1.0, "rad", "step height")
    time: float = param(0.0, "s", "time of the step", ge=0)
    offset: float = param(0.0, "rad", "value before the step")


@dataclass(frozen=True)
class RampReference:
    """theta_d = offset + slope * max(t - start, 0)."""

    kind: str = param("ramp", "-", "reference kind", choices=("ramp",))
    slope: float = param(0.5, "rad/s", "ramp rate")
    start: float = param(0.0, "s", "time the ramp starts", ge=0)
    offset: float = param(0.0, "rad", "value before the ramp")


@dataclass(frozen=True)
class ChirpReference:
    """Linear chirp: theta_d = offset + amplitude * sin(2*pi*(f0*t + (f1-f0)*t^2/(2*sweep_time))), t <= sweep_time."""

    kind: str = param("chirp", "-", "reference kind", choices=("chirp",))
    amplitude: float = param(1.0, "rad", "amplitude")
    f0: float = param(0.05, "Hz", "start frequency", ge=0)
    f1: float = param(1.0, "Hz", "end frequency", ge=0)
    sweep_time: float = param(20.0, "s", "time over which the frequency goes from f0 to f1 (<= 1e154 s: its square is a "
                              "finite double)", gt=0, le=1e154)
    offset: float = param(0.0, "rad", "offset")


@dataclass(frozen=True)
class TableReference:
    """theta_d = linear interpolation of the ``time,position`` table of ``file`` (held outside it; module docstring)."""

    kind: str = param("table", "-", "reference kind", choices=("table",))
    file: str = param("", "-", "CSV file: a header line 'time,position', then one row per sample: time [s] "
                      "(strictly increasing), position [rad, or m on a prismatic axis]; '#' lines are comments; a "
                      "relative path is relative to the scenario file")


Reference = SineReference | StepReference | RampReference | ChirpReference | TableReference
REFERENCE_KINDS: dict[str, type] = {"sine": SineReference, "step": StepReference,
                                    "ramp": RampReference, "chirp": ChirpReference, "table": TableReference}

#: fewest rows a reference table may have (one segment)
TABLE_MIN_ROWS = 2
#: largest reference table file [bytes]
TABLE_MAX_BYTES = 200_000_000


def _refuse(path: str, expected: str) -> ScenarioError:
    return ScenarioError("reference.file", path, expected)


@functools.lru_cache(maxsize=8)
def _read_table(path: str, mtime_ns: int, size: int) -> tuple[np.ndarray, np.ndarray]:
    if size > TABLE_MAX_BYTES:
        raise _refuse(path, f"a reference table of at most {TABLE_MAX_BYTES} bytes (this one has {size})")
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise _refuse(path, "a UTF-8 text CSV file (it is not UTF-8: a binary file?)") from None
    except OSError as exc:
        raise _refuse(path, f"a readable CSV file ({exc.strerror or exc})") from None
    lines = [(i + 1, ln.strip()) for i, ln in enumerate(text.splitlines())]
    lines = [(i, ln) for i, ln in lines if ln and not ln.startswith("#")]
    if not lines or [c.strip() for c in lines[0][1].split(",")] != ["time", "position"]:
        got = lines[0][1][:60] if lines else "no header"
        raise _refuse(path, f"a CSV whose first line is the header 'time,position' (got {got!r})")
    rows = lines[1:]
    if len(rows) < TABLE_MIN_ROWS:
        raise _refuse(path, f"a table of at least {TABLE_MIN_ROWS} rows (it has {len(rows)})")
    t = np.empty(len(rows))
    q = np.empty(len(rows))
    for j, (line_no, ln) in enumerate(rows):
        cells = ln.split(",")
        try:
            if len(cells) != 2:
                raise ValueError
            t[j], q[j] = float(cells[0]), float(cells[1])
        except ValueError:
            raise _refuse(path, f"two numbers 'time,position' on every row (line {line_no}: {ln[:60]!r})") from None
        if not (math.isfinite(t[j]) and math.isfinite(q[j])):
            raise _refuse(path, f"finite numbers (line {line_no}: {ln[:60]!r} holds NaN or inf)")
    steps = np.diff(t)
    if not np.all(steps > 0):
        j = int(np.argmax(~(steps > 0)))
        raise _refuse(path, f"strictly increasing times (line {rows[j + 1][0]}: t = {t[j + 1]:.9g} s after {t[j]:.9g} s)")
    t.setflags(write=False)
    q.setflags(write=False)
    return t, q


def load_table(path: str) -> tuple[np.ndarray, np.ndarray]:
    """The (time [s], position [rad or m]) columns of reference table ``path`` (read-only arrays).

    Refused, one :class:`~actuator_bench.errors.ScenarioError` naming ``reference.file``: no file, not
    UTF-8 text, a first line that is not ``time,position``, fewer than :data:`TABLE_MIN_ROWS` rows, a row
    that is not two numbers, NaN or inf, times that are not strictly increasing. Cached by the file's
    path, modification time and size.
    """
    if not path:
        raise _refuse(path, "the path of a CSV file of 'time,position' rows (reference.kind: table needs reference.file)")
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        raise _refuse(path, "an existing CSV file of 'time,position' rows (no such file)") from None
    if not Path(path).is_file():
        raise _refuse(path, "a regular CSV file of 'time,position' rows")
    return _read_table(path, st.st_mtime_ns, st.st_size)


def table_arrays(t_table: np.ndarray, q_table: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta_d = ``numpy.interp`` of the table (held outside it), omega_d = the slope of the segment
    ``[t_i, t_i+1)`` holding t (0 outside), alpha_d = 0, at times ``t`` [s].

    >>> th, om, al = table_arrays(np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0, 0.0]), np.array([-1.0, 0.5, 1.0, 4.0]))
    >>> th.tolist(), om.tolist(), al.tolist()
    ([0.0, 1.0, 2.0, 0.0], [0.0, 2.0, -1.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    """
    t = np.asarray(t, dtype=float)
    th = np.interp(t, t_table, q_table)
    slopes = np.diff(q_table) / np.diff(t_table)
    i = np.searchsorted(t_table, t, side="right") - 1
    inside = (i >= 0) & (i < slopes.size)
    om = np.where(inside, slopes[np.clip(i, 0, slopes.size - 1)], 0.0)
    return th, om, np.zeros_like(t)


# ---- the reference at run time


def reference_arrays(ref: Reference, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta_d [rad], omega_d [rad/s], alpha_d [rad/s^2] at times ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    if isinstance(ref, SineReference):
        w = 2.0 * np.pi * ref.frequency
        ph = w * t + ref.phase
        return (ref.offset + ref.amplitude * np.sin(ph), ref.amplitude * w * np.cos(ph),
                -ref.amplitude * w * w * np.sin(ph))
    if isinstance(ref, StepReference):
        th = ref.offset + ref.amplitude * (t >= ref.time)
        return th, np.zeros_like(t), np.zeros_like(t)
    if isinstance(ref, RampReference):
        on = t >= ref.start
        return ref.offset + ref.slope * np.where(on, t - ref.start, 0.0), np.where(on, ref.slope, 0.0), np.zeros_like(t)
    if isinstance(ref, ChirpReference):
        T = ref.sweep_time
        tc = np.minimum(t, T)
        k = (ref.f1 - ref.f0) / T
        # phase phi(t) = 2 pi (f0 t + k t^2 / 2) up to T, then continues at f1
        phi = np.where(t <= T, 2 * np.pi * (ref.f0 * tc + 0.5 * k * tc ** 2),
                       2 * np.pi * (ref.f0 * T + 0.5 * k * T ** 2 + ref.f1 * (t - T)))
        dphi = np.where(t <= T, 2 * np.pi * (ref.f0 + k * tc), 2 * np.pi * ref.f1)
        ddphi = np.where(t <= T, 2 * np.pi * k, 0.0)
        A = ref.amplitude
        return (ref.offset + A * np.sin(phi), A * np.cos(phi) * dphi,
                -A * np.sin(phi) * dphi ** 2 + A * np.cos(phi) * ddphi)
    if isinstance(ref, TableReference):
        return table_arrays(*load_table(ref.file), t)
    raise TypeError(f"reference: unsupported kind {type(ref).__name__}")
