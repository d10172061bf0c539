"""Recordings of a single drive axis: reading and validating them.

A recording is one run of one axis sampled at a constant rate: the time, the motor encoder's
position, the drive's command and the gain from command to force (or torque), and optionally a load
encoder's position, the reference, the controller's gains and input pulses. Three layouts are read,
each refused in one line (:class:`~actuator_bench.errors.InputFileError`, exit status 2 in the CLI)
when something is missing, of the wrong length, not finite, not on a uniform increasing time base,
in an unknown unit, or when the file is empty or not of its suffix's type. Nothing is ignored: an
unknown variable, column or metadata key is refused too.

``.mat`` (the EMPS benchmark's layout, MATLAB v5, read with :func:`scipy.io.loadmat`)
    ``t`` [s], ``qm`` (motor position, load side) [m], ``qg`` (reference) [m], ``vir`` (the drive's
    command) [V]: column vectors of one length; ``kp`` [1/s], ``kv`` [V/(m/s)], ``gtau`` [N/V]:
    scalars; optional ``pulses_N``: a vector of input pulses, in volts despite its name, added to the
    command after its saturation. The axis is prismatic: units ``m``.

``.csv``
    ``# key: value`` comment lines first (``units`` and ``command_gain`` required; ``command_unit``,
    ``kp``, ``kv`` optional), then a header naming the columns, then one row per sample::

        # units: m
        # command_gain: 35.15
        # command_unit: V
        # kp: 160.18
        # kv: 243.45
        time,position,command,reference
        0.000,7.45e-06,2.5386,1.0782e-04
        0.001,1.43e-05,2.6248,1.2172e-04

    Columns: ``time`` [s], ``position`` (motor encoder, in ``units``), ``command`` (in
    ``command_unit``) required; ``load_position`` (in ``units``), ``reference`` (in ``units``),
    ``pulses`` (in ``command_unit``, added after the saturation) optional, in any order. Other comment
    lines (not of the form ``# word: value``) are free text.

``.npz`` (:func:`numpy.savez`)
    Arrays ``time``, ``position``, ``command`` and optionally ``load_position``, ``reference``,
    ``pulses``, as for the CSV columns; scalars ``command_gain`` and optionally ``kp``, ``kv``;
    strings (0-d arrays) ``units`` and optionally ``command_unit``.

Units: ``units`` is the position's, ``m`` (a prismatic axis: forces in N, inertia in kg) or ``rad``
(a rotary axis: torques in N*m, inertia in kg*m^2); force = ``command_gain`` * ``command``, so
``command_gain`` is in N (or N*m) per ``command_unit``. Time in seconds.

Example
-------
>>> import numpy as np, tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> t = np.arange(5) * 1e-3
>>> np.savez(d / "r.npz", time=t, position=0.1 * t, command=np.ones(5), command_gain=2.0, units="m")
>>> rec = load_recording(d / "r.npz")
>>> rec.units, rec.sample_period, float(rec.force[0]), rec.quantity_units()["inertia"]
('m', 0.001, 2.0, 'kg')
"""

from __future__ import annotations

import math
import re
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputFileError

#: position unit -> the axis kind and the units of what is identified on it
UNITS: dict[str, dict[str, str]] = {
    "m": {"axis": "prismatic", "position": "m", "velocity": "m/s", "acceleration": "m/s^2", "force": "N",
          "inertia": "kg", "viscous": "N*s/m", "coulomb": "N", "offset": "N"},
    "rad": {"axis": "rotary", "position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2", "force": "N*m",
            "inertia": "kg*m^2", "viscous": "N*m*s/rad", "coulomb": "N*m", "offset": "N*m"},
}
#: largest relative deviation of one time step from the mean step for the time base to count as uniform
#: (loose enough for the EMPS file, whose time is stored in single precision)
MAX_STEP_DEVIATION = 1e-3
#: fewest samples of a recording (a time base needs at least this many to be checked for uniformity)
MIN_SAMPLES = 3
#: the suffixes read, and the layout each one is
LAYOUTS = {".mat": "emps-mat", ".csv": "csv", ".npz": "npz"}

MAT_EXPECTED = ("the EMPS .mat layout: t, qm, qg, vir (vectors of one length), kp, kv, gtau (scalars), optional "
                "pulses_N (docs/identification_emps.md)")
CSV_EXPECTED = ("a recording CSV: '# units: m|rad' and '# command_gain: G' lines, then the header "
                "time,position,command[,load_position][,reference][,pulses] (docs/identification_emps.md)")
NPZ_EXPECTED = ("a recording .npz: arrays time, position, command [, load_position, reference, pulses], "
                "command_gain, units [, command_unit, kp, kv] (docs/identification_emps.md)")

ANY_EXPECTED = "a .mat (EMPS layout), .csv or .npz recording (docs/identification_emps.md)"

_MAT_VECTORS = {"t": "time", "qm": "position", "qg": "reference", "vir": "command"}
_MAT_SCALARS = {"kp": "kp", "kv": "kv", "gtau": "command_gain"}
_MAT_OPTIONAL = {"pulses_N": "pulses"}
_COLUMNS_REQUIRED = ("time", "position", "command")
_COLUMNS_OPTIONAL = ("load_position", "reference", "pulses")
_META_REQUIRED = ("units", "command_gain")
_META_OPTIONAL = ("command_unit", "kp", "kv")
_META_LINE = re.compile(r"#\s*([A-Za-z_][A-Za-z0-9_]*)\s*:(.*)$")


@dataclass(frozen=True, eq=False)
class Recording:
    """One validated recording of a single axis (units: see :data:`UNITS`; time in s).

    ``position``, ``load_position`` and ``reference`` are in ``units`` (m or rad); ``command`` and
    ``pulses`` in ``command_unit``; ``command_gain`` in N (or N*m) per ``command_unit``; ``kp`` [1/s]
    and ``kv`` [``command_unit``/(``units``/s)] are the controller's gains when the file has them.
    """

    path: str
    layout: str
    units: str
    time: np.ndarray
    position: np.ndarray
    command: np.ndarray
    command_gain: float
    command_unit: str = "V"
    load_position: np.ndarray | None = None
    reference: np.ndarray | None = None
    pulses: np.ndarray | None = None
    kp: float | None = None
    kv: float | None = None

    @property
    def samples(self) -> int:
        """Number of samples."""
        return int(self.time.size)

    @property
    def sample_period(self) -> float:
        """Mean time step [s]: (last time - first time) / (samples - 1)."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def force(self) -> np.ndarray:
        """The drive's force (or torque) command_gain * command [N or N*m]."""
        return self.command_gain * self.command

    def quantity_units(self) -> dict[str, str]:
        """Units of the axis's quantities (``force``, ``inertia``, ``viscous``, ...) for this recording."""
        return dict(UNITS[self.units])

    def window(self, start: int, stop: int) -> Recording:
        """The samples ``start:stop`` as a recording of their own (same metadata)."""
        def cut(x: np.ndarray | None) -> np.ndarray | None:
            return None if x is None else x[start:stop]

        out = replace(self, time=self.time[start:stop], position=self.position[start:stop],
                      command=self.command[start:stop], load_position=cut(self.load_position),
                      reference=cut(self.reference), pulses=cut(self.pulses))
        return _validated(out, "the window of a recording")


# ---------------------------------------------------------------------------------------------------
# the readers


def load_recording(path: str | Path) -> Recording:
    """Read and validate a recording (``.mat``, ``.csv`` or ``.npz``; the layouts of the module docstring).

    Raises :class:`~actuator_bench.errors.InputFileError` (one line naming the file and what is wrong)
    for a missing or empty file, an unknown suffix, content that is not of the suffix's type, a
    missing or unknown variable, wrong lengths, a non-finite value, a time base that is not strictly
    increasing and uniform, or an unknown unit.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    expected = {".mat": MAT_EXPECTED, ".csv": CSV_EXPECTED, ".npz": NPZ_EXPECTED}.get(suffix, ANY_EXPECTED)
    if not p.exists():   # first: a mistyped path is named as such, whatever its suffix
        raise InputFileError(p, "does not exist", expected)
    if suffix not in LAYOUTS:
        raise InputFileError(p, f"has the suffix {p.suffix or '(none)'!r}", ANY_EXPECTED)
    if not p.is_file():
        raise InputFileError(p, "is not a regular file", expected)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise InputFileError(p, f"cannot be read ({type(exc).__name__})", expected) from None
    if size == 0:
        raise InputFileError(p, "is empty", expected)
    reader = {".mat": _read_mat, ".csv": _read_csv, ".npz": _read_npz}[suffix]
    return _validated(reader(p), expected)


def _read_mat(p: Path) -> Recording:
    from scipy import io as sio

    try:
        raw = sio.loadmat(str(p), squeeze_me=False)
    except NotImplementedError:
        raise InputFileError(p, "is a MATLAB v7.3 (HDF5) file, which scipy.io.loadmat cannot read", MAT_EXPECTED) \
            from None
    except Exception as exc:   # scipy raises ValueError, TypeError, MatReadError, ... on a file that is not MAT
        raise InputFileError(p, f"is not a MATLAB v5 .mat file ({type(exc).__name__})", MAT_EXPECTED) from None
    names = {k for k in raw if not k.startswith("__")}
    known = set(_MAT_VECTORS) | set(_MAT_SCALARS) | set(_MAT_OPTIONAL)
    unknown = sorted(names - known)
    if unknown:
        raise InputFileError(p, f"has the variable(s) {', '.join(unknown)}, which the EMPS layout does not have",
                             MAT_EXPECTED)
    missing = [k for k in list(_MAT_VECTORS) + list(_MAT_SCALARS) if k not in names]
    if missing:
        raise InputFileError(p, f"has no variable {', '.join(missing)}", MAT_EXPECTED)
    fields: dict[str, Any] = {}
    for k, f in {**_MAT_VECTORS, **_MAT_OPTIONAL}.items():
        if k in names:
            fields[f] = _vector(p, k, raw[k], MAT_EXPECTED)
    for k, f in _MAT_SCALARS.items():
        fields[f] = _scalar(p, k, raw[k], MAT_EXPECTED)
    return Recording(path=str(p), layout="emps-mat", units="m", command_unit="V", **fields)


def _read_npz(p: Path) -> Recording:
    try:
        with np.load(p, allow_pickle=False) as z:
            raw = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, EOFError):
        raise InputFileError(p, "is not an .npz archive (truncated or corrupt)", NPZ_EXPECTED) from None
    except ValueError as exc:   # an object array (pickle refused) or a member that is not .npy
        raise InputFileError(p, f"holds something that is not a plain numeric or string array ({exc})",
                             NPZ_EXPECTED) from None
    except OSError as exc:
        raise InputFileError(p, f"cannot be read as an .npz archive ({type(exc).__name__})", NPZ_EXPECTED) from None
    known = set(_COLUMNS_REQUIRED) | set(_COLUMNS_OPTIONAL) | set(_META_REQUIRED) | set(_META_OPTIONAL)
    unknown = sorted(set(raw) - known)
    if unknown:
        raise InputFileError(p, f"has the array(s) {', '.join(unknown)}, which a recording does not have", NPZ_EXPECTED)
    missing = [k for k in _COLUMNS_REQUIRED + _META_REQUIRED if k not in raw]
    if missing:
        raise InputFileError(p, f"has no array {', '.join(missing)}", NPZ_EXPECTED)
    fields: dict[str, Any] = {}
    for k in _COLUMNS_REQUIRED + _COLUMNS_OPTIONAL:
        if k in raw:
            fields[k] = _vector(p, k, raw[k], NPZ_EXPECTED)
    for k in ("command_gain", "kp", "kv"):
        if k in raw:
            fields[k] = _scalar(p, k, raw[k], NPZ_EXPECTED)
    for k in ("units", "command_unit"):
        if k in raw:
            a = raw[k]
            if a.dtype.kind != "U" or a.size != 1:
                raise InputFileError(p, f"{k} is {_describe(a)}, not a string", NPZ_EXPECTED)
            fields[k] = str(a.reshape(()))
    return Recording(path=str(p), layout="npz", **fields)


def _read_csv(p: Path) -> Recording:
    data = p.read_bytes()
    if b"\x00" in data:
        raise InputFileError(p, "is binary (it holds NUL bytes), not CSV text", CSV_EXPECTED)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputFileError(p, "is not UTF-8 text", CSV_EXPECTED) from None
    meta: dict[str, str] = {}
    header: list[str] | None = None
    rows: list[list[float]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _META_LINE.match(s)
            if m is None:
                continue   # free text
            key, value = m.group(1), m.group(2).strip()
            if header is not None:
                raise InputFileError(p, f"line {lineno}: the metadata line '# {key}:' comes after the header",
                                     CSV_EXPECTED)
            if key not in _META_REQUIRED + _META_OPTIONAL:
                raise InputFileError(p, f"line {lineno}: unknown metadata key {key!r} (known: "
                                     f"{', '.join(_META_REQUIRED + _META_OPTIONAL)})", CSV_EXPECTED)
            if key in meta:
                raise InputFileError(p, f"line {lineno}: the metadata key {key!r} is given twice", CSV_EXPECTED)
            meta[key] = value
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header = cells
            known = _COLUMNS_REQUIRED + _COLUMNS_OPTIONAL
            unknown = [c for c in header if c not in known]
            if unknown:
                raise InputFileError(p, f"line {lineno}: unknown column(s) {', '.join(map(repr, unknown))} (known: "
                                     f"{', '.join(known)})", CSV_EXPECTED)
            dup = sorted({c for c in header if header.count(c) > 1})
            if dup:
                raise InputFileError(p, f"line {lineno}: the column(s) {', '.join(dup)} appear twice", CSV_EXPECTED)
            missing = [c for c in _COLUMNS_REQUIRED if c not in header]
            if missing:
                raise InputFileError(p, f"line {lineno}: the header has no column {', '.join(missing)}", CSV_EXPECTED)
            continue
        if len(cells) != len(header):
            raise InputFileError(p, f"line {lineno}: {len(cells)} values for the {len(header)} columns of the header",
                                 CSV_EXPECTED)
        row = []
        for name, cell in zip(header, cells):
            try:
                row.append(float(cell))
            except ValueError:
                shown = cell if len(cell) <= 40 else cell[:37] + "..."
                raise InputFileError(p, f"line {lineno}, column {name}: {shown!r} is not a number", CSV_EXPECTED) \
                    from None
        rows.append(row)
    if header is None:
        raise InputFileError(p, "has no header line (only comments or blank lines)", CSV_EXPECTED)
    missing_meta = [k for k in _META_REQUIRED if k not in meta]
    if missing_meta:
        raise InputFileError(p, f"has no '# {missing_meta[0]}: ...' line", CSV_EXPECTED)
    if not rows:
        raise InputFileError(p, "has a header but no data rows", CSV_EXPECTED)
    table = np.asarray(rows, dtype=float)
    fields: dict[str, Any] = {name: table[:, j] for j, name in enumerate(header)}
    for k in ("command_gain", "kp", "kv"):
        if k in meta:
            try:
                fields[k] = float(meta[k])
            except ValueError:
                raise InputFileError(p, f"'# {k}:' is {meta[k]!r}, not a number", CSV_EXPECTED) from None
    fields["units"] = meta["units"]
    if "command_unit" in meta:
        fields["command_unit"] = meta["command_unit"]
    return Recording(path=str(p), layout="csv", **fields)


# ---------------------------------------------------------------------------------------------------
# validation


def _describe(a: np.ndarray) -> str:
    return f"an array of shape {a.shape} and dtype {a.dtype}"


def _numeric(p: Path, name: str, value: Any, expected: str) -> np.ndarray:
    a = np.asarray(value)
    if a.dtype.kind not in "fiu":
        raise InputFileError(p, f"{name} is {_describe(a)}, not real numbers", expected)
    return a.astype(float)


def _vector(p: Path, name: str, value: Any, expected: str) -> np.ndarray:
    a = _numeric(p, name, value, expected)
    if a.ndim > 2 or (a.ndim == 2 and min(a.shape) != 1):
        raise InputFileError(p, f"{name} is {_describe(a)}, not a vector", expected)
    return a.reshape(-1)


def _scalar(p: Path, name: str, value: Any, expected: str) -> float:
    a = _numeric(p, name, value, expected)
    if a.size != 1:
        raise InputFileError(p, f"{name} is {_describe(a)}, not a scalar", expected)
    return float(a.reshape(()))


def _validated(rec: Recording, expected: str) -> Recording:
    """``rec`` if every field is consistent, else the one-line :class:`InputFileError` naming the first problem."""
    p = rec.path

    def refuse(problem: str) -> InputFileError:
        return InputFileError(p, problem, expected)

    if rec.units not in UNITS:
        raise refuse(f"units is {rec.units!r}: unknown (allowed: {', '.join(UNITS)})")
    if not rec.command_unit or not rec.command_unit.isprintable():
        raise refuse(f"command_unit is {rec.command_unit!r}: expected a non-empty unit name")
    for name in ("command_gain", "kp", "kv"):
        v = getattr(rec, name)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise refuse(f"{name} is {v!r}: expected a finite number > 0")
    n = rec.time.size
    if n < MIN_SAMPLES:
        raise refuse(f"has {n} sample(s): at least {MIN_SAMPLES} are needed")
    for name in ("time", "position", "command", "load_position", "reference", "pulses"):
        x = getattr(rec, name)
        if x is None:
            continue
        if x.size != n:
            raise refuse(f"{name} has {x.size} samples, time has {n}")
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise refuse(f"{name} is not finite at sample {int(bad[0])} (value {float(x[bad[0]])}; {bad.size} such samples)")
    dt = np.diff(rec.time)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = int(back[0])
        raise refuse(f"time is not strictly increasing at sample {i + 1} ({float(rec.time[i])!r} then "
                     f"{float(rec.time[i + 1])!r})")
    mean = (rec.time[-1] - rec.time[0]) / (n - 1)
    dev = np.abs(dt - mean) / mean
    worst = int(np.argmax(dev))
    if dev[worst] > MAX_STEP_DEVIATION:
        raise refuse(f"time is not uniformly sampled: the step at sample {worst + 1} is {float(dt[worst]):.6g} s, the mean "
                     f"step {float(mean):.6g} s (allowed deviation {MAX_STEP_DEVIATION:g} of it)")
    return rec
