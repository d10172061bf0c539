"""The files a run, a compare and a sweep write: checked first, streamed, written atomically.

* **Where.** :func:`output_dir` validates ``--out`` (or the default ``runs/<name>``) before anything
  is simulated: an empty path, an existing file, a path under a file or a directory that cannot be
  written is refused (:class:`~actuator_bench.errors.ScenarioError`, one line, exit 2), and a
  scenario name that is not a plain file name (``../x``, ``a/b``, ``/abs``) never names a directory
  outside the output root.
* **Reuse.** A directory used again never mixes two runs: before a run starts, every file and
  directory the command writes there is removed (:data:`RUN_OUTPUTS`, :data:`COMPARE_OUTPUTS`,
  :data:`SWEEP_OUTPUTS`; ``identify``'s :data:`IDENTIFY_OUTPUTS` once its results are computed, just
  before they are written), foreign files are left alone, and the names removed are returned so
  the command can say so in one line.
* **Atomic.** Every file is written under a temporary name in its directory (``.NAME.tmp-*``),
  flushed to disk (fsync) and renamed over ``NAME`` (:func:`atomic_path`), so a crash never leaves
  a truncated file under a valid name.
* **Streamed.** :class:`RunFiles` stores a run's traces while it runs, one ``.npy`` file per trace in
  ``DIR/.traces.partial/`` appended a block at a time (memory does not grow with the duration),
  and assembles ``traces.npz`` from them at the end (an uncompressed zip of the same ``.npy`` files,
  copied 1 MiB at a time; the partial files are then removed). ``np.load("traces.npz")`` reads one
  trace at a time; :func:`open_traces` memory-maps them.

Example
-------
>>> import tempfile, pathlib, numpy as np
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> write_npz(d / "t.npz", {"u": np.arange(3.0)})
>>> open_traces(d / "t.npz")["u"].tolist()
[0.0, 1.0, 2.0]
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import tempfile
import zipfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, Protocol

import numpy as np

from ..errors import ScenarioError

#: the partial trace files of a run (removed once traces.npz is complete)
PARTIAL_DIR = ".traces.partial"
#: what ``run`` writes into its directory (files and directories)
RUN_OUTPUTS = ("scenario.yaml", "traces.npz", "metrics.json", "recording.rrd", "figures", PARTIAL_DIR)
#: what ``compare`` writes besides one run directory per variant
COMPARE_OUTPUTS = ("compare.json", "figures")
#: what ``sweep`` writes
SWEEP_OUTPUTS = ("sweep.csv", "sweep.png", "summary.json")
#: what ``identify`` writes (``experiment/``: its own experiment's run, not written by ``identify --data``)
IDENTIFY_OUTPUTS = ("identified.json", "nominal.yaml", "experiment")

_SAFE_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")
_NAME_MAX = 255   # bytes of one path component on the usual file systems (the safe names are ASCII)
_COPY = 1 << 20
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)   # fixed member timestamps: the same run gives the same bytes


class _Result(Protocol):
    scenario: Any
    traces: Mapping[str, Any]
    metrics: dict[str, Any]


def human_bytes(n: float) -> str:
    """``1.23 GB`` (powers of 1000)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(n) < 1000:
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"


# ----------------------------------------------------------------------------------- where

def output_dir(out: str | None, default_prefix: str, name: str, root: str = "runs") -> Path:
    """The output directory of a command: ``out`` (``--out``) or ``root/<default_prefix><name>``.

    Checked before any simulation (ScenarioError): ``out`` not empty; the default needs ``name`` to
    be a plain file name (letters, digits, ``_ . + -``, not starting with ``.``); the directory (or
    the nearest existing parent) must be a writable directory, tested by creating and removing a
    file in it. The directory itself is created when the command first writes.
    """
    if out is not None:
        if out.strip() == "":
            raise ScenarioError("--out", out, "a directory path (not empty)")
        path = Path(out)
    else:
        if not _SAFE_NAME.match(name) or name in (".", ".."):
            raise ScenarioError("name", name, f"a plain file name (letters, digits, _ . + -, not starting with '.') "
                                f"to name the default output directory {root}/{default_prefix}<name>; or give --out")
        if len(default_prefix) + len(name) > _NAME_MAX:
            raise ScenarioError("name", name if len(name) <= 60 else f"{name[:40]}... ({len(name)} characters)",
                                f"at most {_NAME_MAX - len(default_prefix)} characters to name the default output "
                                f"directory {root}/{default_prefix}<name>; or give --out")
        path = Path(root) / f"{default_prefix}{name}"
    ensure_writable_dir(path, "--out" if out is not None else "name")
    return path


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def ensure_writable_dir(path: Path, key: str = "--out", create: bool = False) -> None:
    """Check that directory ``path`` can be written (it, or the nearest existing parent, is a
    directory in which a file can be created and removed), creating it only with ``create``
    (ScenarioError otherwise)."""
    if path.exists() and not path.is_dir():
        raise ScenarioError(key, str(path), "a directory (this is an existing file)")
    base = _existing_ancestor(path)
    if not base.is_dir():
        raise ScenarioError(key, str(path), f"a directory path ({base} is a file)")
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=base)
        os.close(fd)
        os.unlink(probe)
        if create:
            path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(key, str(path), f"a writable directory ({exc.strerror or exc})") from None


def clear_outputs(directory: Path, names: Iterable[str]) -> list[str]:
    """Remove ``names`` (files or directories) and their temporary files (``.NAME.tmp-*``) from
    ``directory``; other files are left alone. Returns what was removed (sorted)."""
    removed = []
    for name in names:
        p = directory / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
            removed.append(name + "/")
        elif p.exists() or p.is_symlink():
            p.unlink()
            removed.append(name)
        for tmp in directory.glob(f".{glob_escape(name)}.tmp-*"):
            tmp.unlink()
            removed.append(tmp.name)
    return sorted(removed)


def glob_escape(name: str) -> str:
    return re.sub(r"([*?\[])", r"[\1]", name)


def clear_compare(directory: Path, variant_names: Iterable[str]) -> list[str]:
    """:func:`clear_outputs` of a compare directory: ``compare.json``, ``figures/`` and, in each
    subdirectory named after a controller variant, what a run writes (the subdirectory goes if it
    is then empty)."""
    removed = clear_outputs(directory, COMPARE_OUTPUTS)
    for v in variant_names:
        sub = directory / v
        if sub.is_dir() and not sub.is_symlink():
            removed += [f"{v}/{x}" for x in clear_outputs(sub, RUN_OUTPUTS)]
            try:
                sub.rmdir()
            except OSError:
                pass   # foreign files in it: kept, with the directory
    return sorted(removed)


def replaced_line(directory: Path, removed: Sequence[str]) -> str:
    """The one line that says what a command replaced (empty when nothing)."""
    if not removed:
        return ""
    shown = ", ".join(removed[:8]) + (f" and {len(removed) - 8} more" if len(removed) > 8 else "")
    return f"replacing the earlier outputs in {directory}: {shown}"


# ----------------------------------------------------------------------------------- atomic

@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); on success it is fsynced and renamed
    over ``path``, on an exception removed."""
    path = Path(path)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.tmp-", suffix=path.suffix, dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())    # the mode an ordinary open() would give (mkstemp's is 0600)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def jsonable(d: Mapping[str, Any]) -> dict[str, Any]:
    """Metrics as JSON values: non-finite floats -> null, numpy scalars -> Python numbers."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, np.integer)):
            v = v.item()
        out[k] = None if isinstance(v, float) and not np.isfinite(v) else v
    return out


def write_json(path: Path, doc: Mapping[str, Any]) -> None:
    atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=True) + "\n")


# ----------------------------------------------------------------------------------- npy/npz

_HEADER = 128   # bytes of the .npy header written by this module (v1.0, space-padded, 64-aligned)


def _npy_header(shape: tuple[int, ...]) -> bytes:
    d = "{'descr': '<f8', 'fortran_order': False, 'shape': " + repr(tuple(shape)) + ", }"
    body = d.ljust(_HEADER - 10 - 1) + "\n"
    if len(body) != _HEADER - 10:   # pragma: no cover - shapes of more than ~60 digits
        raise ValueError(f"shape {shape} too long for a {_HEADER}-byte header")
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(body)) + body.encode("latin1")


class NpyColumn:
    """A float64 trace stored in a file at a byte offset, read on demand: ``len(x)``, ``x[a:b]``,
    ``x[i]``, ``np.asarray(x)`` (reads all of it)."""

    def __init__(self, path: Path, offset: int, n: int, writer: BinaryIO | None = None) -> None:
        self.path, self.offset, self.n = Path(path), offset, n
        self._writer = writer

    def __len__(self) -> int:
        return self.n

    @property
    def shape(self) -> tuple[int]:
        return (self.n,)

    dtype = np.dtype(np.float64)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, slice):
            lo, hi, step = key.indices(self.n)
            if step != 1:
                return self[lo:hi][::step]
            return self._read(lo, max(0, hi - lo))
        if isinstance(key, (int, np.integer)):
            i = int(key) + (self.n if key < 0 else 0)
            if not 0 <= i < self.n:
                raise IndexError(key)
            return float(self._read(i, 1)[0])
        return np.asarray(self)[key]

    def _read(self, lo: int, count: int) -> np.ndarray:
        if self._writer is not None:
            self._writer.flush()
        if count == 0:
            return np.empty(0)
        return np.fromfile(self.path, dtype="<f8", count=count, offset=self.offset + 8 * lo)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        a = self._read(0, self.n)
        return a if dtype is None else a.astype(dtype)

    def __repr__(self) -> str:
        return f"NpyColumn({str(self.path)!r}, n={self.n})"


class NpyDirStore:
    """A :class:`~actuator_bench.runs.recorder.TraceStore` of one ``NAME.npy`` file per trace in ``directory``,
    appended a block at a time; the header is sized for the capacity and rewritten with the rows
    stored by :meth:`close`."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self._files: dict[str, BinaryIO] = {}
        self._rows = 0

    def open(self, columns: Sequence[str], rows: int, shape: tuple[int, ...] = ()) -> None:
        if shape:
            raise ValueError("NpyDirStore: one value per row")
        self.directory.mkdir(parents=True, exist_ok=True)
        for c in columns:
            fh = open(self.directory / f"{c}.npy", "wb")   # noqa: SIM115 - closed by close()
            fh.write(_npy_header((rows,)))
            self._files[c] = fh
        self._rows = 0

    def append(self, block: Mapping[str, np.ndarray]) -> None:
        m = 0
        for c, fh in self._files.items():
            v = np.ascontiguousarray(block[c], dtype="<f8")
            m = v.shape[0]
            fh.write(v.data)
        self._rows += m

    @property
    def rows(self) -> int:
        return self._rows

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(self._files)

    def add_columns(self, columns: Mapping[str, np.ndarray]) -> None:
        for c, v in columns.items():
            a = np.ascontiguousarray(np.asarray(v)[:self._rows], dtype="<f8")
            fh = open(self.directory / f"{c}.npy", "wb")   # noqa: SIM115 - closed by close()
            fh.write(_npy_header((a.shape[0],)))
            fh.write(a.data)
            self._files[c] = fh

    def traces(self) -> dict[str, NpyColumn]:
        return {c: NpyColumn(self.directory / f"{c}.npy", _HEADER, self._rows, fh if not fh.closed else None)
                for c, fh in self._files.items()}

    def close(self) -> None:
        """Write each header with the rows stored, flush and close the files."""
        for fh in self._files.values():
            if fh.closed:
                continue
            fh.seek(0)
            fh.write(_npy_header((self._rows,)))
            fh.close()


def _zip_member(zf: zipfile.ZipFile, name: str, size: int) -> BinaryIO:
    zi = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
    zi.compress_type = zipfile.ZIP_STORED
    zi.file_size = size
    zi.external_attr = 0o644 << 16
    return zf.open(zi, "w", force_zip64=True)  # type: ignore[return-value]


def write_npz(path: Path, traces: Mapping[str, Any]) -> None:
    """Write ``traces`` (arrays, or :class:`NpyColumn` of a :class:`NpyDirStore` file) as an
    uncompressed ``.npz`` (what ``np.savez`` writes), atomically, copying 1 MiB at a time."""
    with atomic_path(Path(path)) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
        for name, col in traces.items():
            if isinstance(col, NpyColumn) and col.offset == _HEADER and col.path.stat().st_size == _HEADER + 8 * col.n:
                with col.path.open("rb") as src, _zip_member(zf, f"{name}.npy", _HEADER + 8 * col.n) as dst:
                    dst.write(_npy_header((col.n,)))
                    src.seek(_HEADER)
                    while chunk := src.read(_COPY):
                        dst.write(chunk)
            else:
                a = np.ascontiguousarray(np.asarray(col, dtype=np.float64))
                if a.ndim != 1:
                    raise ValueError(f"write_npz: {name} is not one-dimensional")
                with _zip_member(zf, f"{name}.npy", _HEADER + a.nbytes) as dst:
                    dst.write(_npy_header(a.shape))
                    dst.write(a.astype("<f8", copy=False).data)


def open_traces(path: Path | str) -> dict[str, np.memmap]:
    """The traces of an (uncompressed) ``traces.npz`` as read-only memory maps, without reading them.

    (``np.load`` of an ``.npz`` reads a whole trace at a time; this reads only the pages used.)
    """
    path = Path(path)
    out: dict[str, np.memmap] = {}
    with zipfile.ZipFile(path) as zf, path.open("rb") as fh:
        for zi in zf.infolist():
            if zi.compress_type != zipfile.ZIP_STORED or not zi.filename.endswith(".npy"):
                raise ValueError(f"{path}: {zi.filename} is not an uncompressed .npy member")
            fh.seek(zi.header_offset)
            local = fh.read(30)
            if local[:4] != b"PK\x03\x04":
                raise ValueError(f"{path}: bad zip header for {zi.filename}")
            name_len, extra_len = struct.unpack("<HH", local[26:30])
            fh.seek(zi.header_offset + 30 + name_len + extra_len)
            version = np.lib.format.read_magic(fh)
            read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            shape, fortran, dtype = read_header(fh)
            out[zi.filename[:-4]] = np.memmap(path, dtype=dtype, mode="r", offset=fh.tell(), shape=shape,
                                              order="F" if fortran else "C")
    return out


# ----------------------------------------------------------------------------------- run / compare

def record_disk_bytes(plan: Any) -> int:
    """Peak disk bytes of a planned run's record: the traces twice (the partial files and traces.npz
    while it is assembled) plus the full-rate metric columns when decimated."""
    return 2 * plan.rows * len(plan.traces) * 8 + (plan.steps * len(plan.metric_columns) * 8 if plan.every > 1 else 0)


def check_disk(directory: Path, plans: Sequence[Any]) -> None:
    """Refuse (ScenarioError naming sim.duration, with the estimated size) records that would not fit
    the free disk of ``directory`` together."""
    need = sum(record_disk_bytes(p) for p in plans)
    free = shutil.disk_usage(_existing_ancestor(Path(directory))).free
    if need > free:
        p = plans[0]
        sc = p.scenario
        raise ScenarioError("sim.duration", sc.sim.duration,
                            f"a record that fits the free disk: {p.rows} rows x {len(p.traces)} traces = "
                            f"{human_bytes(p.rows * len(p.traces) * 8)} per run, {human_bytes(need)} for {len(plans)} "
                            f"run(s) while traces.npz is assembled, {human_bytes(free)} free in {directory}; "
                            "shorten it or set record.every")


class RunFiles:
    """The output directory of one run: checked, cleared, streamed into, completed.

    Use: ``check_space(plan)`` and ``clear()`` before the run, ``stores(plan)`` for
    :func:`actuator_bench.runs.runner.run_plan`, ``write(result)`` after it (also after a divergence or an
    interruption: what was recorded).
    """

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self._store: NpyDirStore | None = None
        self._metric_store: NpyDirStore | None = None

    def check_space(self, plan: Any) -> None:
        """Refuse a record that would not fit the free disk (:func:`check_disk`)."""
        check_disk(self.directory, [plan])

    def clear(self) -> list[str]:
        """Remove what an earlier run wrote here (:data:`RUN_OUTPUTS`); returns the names removed."""
        return clear_outputs(self.directory, RUN_OUTPUTS)

    def stores(self, plan: Any) -> tuple[NpyDirStore, NpyDirStore | None]:
        """(trace store, full-rate metric store or None) streaming into ``DIR/.traces.partial/``."""
        part = self.directory / PARTIAL_DIR
        self._store = NpyDirStore(part / "traces")
        self._metric_store = NpyDirStore(part / "metrics") if plan.every > 1 else None
        return self._store, self._metric_store

    def write(self, result: _Result) -> None:
        """``scenario.yaml``, ``traces.npz`` (from the streamed files, or from the result's arrays)
        and, last, ``metrics.json``, each atomically; then the partial files go."""
        write_run(result, self.directory, store=self._store)
        for st in (self._store, self._metric_store):
            if st is not None:
                st.close()
        shutil.rmtree(self.directory / PARTIAL_DIR, ignore_errors=True)


def write_run(result: _Result, out: Path, store: NpyDirStore | None = None) -> None:
    """Write ``scenario.yaml``, ``traces.npz`` and, last, ``metrics.json`` into directory ``out``, atomically."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "scenario.yaml", result.scenario.to_yaml())
    if store is not None:
        store.close()
        traces: Mapping[str, Any] = {c: NpyColumn(store.directory / f"{c}.npy", _HEADER, store.rows) for c in store.columns}
    else:
        traces = result.traces
    write_npz(out / "traces.npz", traces)
    if store is not None:   # the run's lazy traces now read from traces.npz
        _repoint(result.traces, out / "traces.npz")
    write_json(out / "metrics.json", jsonable(result.metrics))


def _repoint(traces: Mapping[str, Any], npz: Path) -> None:
    maps = open_traces(npz)
    for name, col in traces.items():
        if isinstance(col, NpyColumn) and name in maps:
            col.path, col.offset, col._writer = npz, int(maps[name].offset), None
    del maps


def write_compare(out: Path, document: Mapping[str, Any], runs: Mapping[str, _Result] | None = None) -> Path:
    """``out/compare.json`` = ``document`` (see :func:`actuator_bench.runs.compare.compare_document`),
    atomically, and first, if given, each of ``runs``' directory ``out/NAME``; returns its path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, res in (runs or {}).items():
        write_run(res, out / name)
    path = out / "compare.json"
    write_json(path, document)
    return path
