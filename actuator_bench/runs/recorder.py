"""The record of a run: rows staged per control step, turned into traces a block at a time, stored.

The control-step loop stages one row per control step (a tuple: the plant's truth, the sensors'
readings, the command, the controller's signals; floats for one run, (nsim,) arrays for a batch).
Every ``block`` rows :meth:`Recorder.flush` turns the staged rows into arrays, derives the other
traces from them (:func:`derive_traces`, the one place where traces are derived), keeps every
``every``-th row and hands the block to a :class:`TraceStore` (in memory, :class:`MemoryStore`, or
streamed to disk, :class:`actuator_bench.outputs.files.RunFiles`) and to the live observers, in chunks
of exactly ``chunk_rows`` rows. Memory is bounded by the block, whatever the duration.

When ``every`` > 1 the columns the metrics use (:data:`actuator_bench.judge.metrics.METRIC_TRACES`) are kept
at every control step too, in a second store, so metrics see every control step.

Example
-------
>>> import numpy as np
>>> store = MemoryStore(3)
>>> store.open(("x", "x2"), 3)
>>> rec = Recorder(("x",), store, derive=lambda cols, blk: {"x": cols["x"], "x2": 2 * cols["x"]})
>>> rec.stage.extend([(1.0,), (2.0,)]); rec.flush(Block(0, 2))
>>> store.traces()["x2"].tolist(), store.rows
([2.0, 4.0], 2)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import chain
from typing import Any, Protocol

import numpy as np

from ..control.laws import nonlinear_transmitted_torque

#: traces every run writes, in order (SI units, torques on the output shaft); the controller's
#: signals and any other recorded column follow, then ``w_true``
TRACE_COLUMNS: tuple[str, ...] = (
    "time",                # [s] t_k
    "theta_ref",           # [rad] theta_d
    "omega_ref",           # [rad/s] d theta_d / dt
    "alpha_ref",           # [rad/s^2] d^2 theta_d / dt^2
    "theta_load",          # [rad] theta_s, true load angle
    "omega_load",          # [rad/s] true load velocity
    "theta_reducer",       # [rad] N*theta_e, true reducer output (gear side of the backlash)
    "omega_reducer",       # [rad/s]
    "theta_motor",         # [rad] theta_e, true motor angle (motor shaft)
    "delta_theta",         # [rad] theta_s - N*theta_e of eq (3)
    "delta_omega",         # [rad/s] its rate
    "theta_load_meas",     # [rad] load encoder reading
    "theta_motor_meas",    # [rad] motor encoder reading (motor shaft)
    "omega_load_est",      # [rad/s] load velocity from the encoder by differentiation (+ filter)
    "error",               # [rad] e = theta_s - theta_d (true)
    "error_meas",          # [rad] e as the controller saw it (measured)
    "u_command",           # [N*m] the controller's output-shaft torque
    "u",                   # [N*m] applied by the motors after their limits, output-referred
    "friction_true",       # [N*m] F of eq (2) as the physics applied it
    "torque_transmitted",  # [N*m] C of eq (3), the backlash constraint force (paper's sign)
)

#: the sensor readings of a row (between the plant's state and the command)
MEASURED: tuple[str, ...] = ("theta_load_meas", "theta_motor_meas", "omega_load_est")

#: default control steps per block: the per-block work (array conversion, derivation, writes) then
#: costs less per step than with 256 or 4096 (measured by instruction counts of the loop)
BLOCK_ROWS = 1024
_chain = chain.from_iterable


@dataclass
class Block:
    """The control steps ``first .. first + n - 1`` of a run: their times [s] and reference
    (theta_d [rad], omega_d [rad/s], alpha_d [rad/s^2]); (n,) arrays for one run, (n, nsim) for a batch."""

    first: int
    n: int
    time: Any = None
    theta_ref: Any = None
    omega_ref: Any = None
    alpha_ref: Any = None


def derive_traces(rec: Mapping[str, np.ndarray], blk: Block, gear: Any, stiffness: Any) -> dict[str, np.ndarray]:
    """Every trace of a block (:data:`TRACE_COLUMNS`, then the other recorded columns, then
    ``w_true``) from its recorded columns (the plant's state and forces, the sensors' readings,
    ``u_command``, the controller's signals) and its time and reference.

    Elementwise IEEE operations only, the same whatever the block, so a trace does not depend on
    how the run was cut into blocks. ``gear`` [-] and ``stiffness`` K [N*m/rad]: floats, or (nsim,)
    arrays for a batch.
    """
    th_r, dth = rec["theta_reducer"], rec["delta_theta"]
    th_load = th_r + dth
    out = {
        "time": blk.time, "theta_ref": blk.theta_ref, "omega_ref": blk.omega_ref, "alpha_ref": blk.alpha_ref,
        "theta_load": th_load, "omega_load": rec["omega_reducer"] + rec["delta_omega"],
        "theta_reducer": th_r, "omega_reducer": rec["omega_reducer"], "theta_motor": gear * th_r,
        "delta_theta": dth, "delta_omega": rec["delta_omega"], "theta_load_meas": rec["theta_load_meas"],
        "theta_motor_meas": rec["theta_motor_meas"], "omega_load_est": rec["omega_load_est"],
        "error": th_load - blk.theta_ref, "error_meas": rec["theta_load_meas"] - blk.theta_ref,
        "u_command": rec["u_command"], "u": rec["u"], "friction_true": rec["friction_true"],
        "torque_transmitted": rec["torque_transmitted"],
    }
    for c, v in rec.items():       # the controller's signals, and whatever else a plant or sensor records
        out.setdefault(c, v)
    # w of eq (3) as the physics produced it: the nonlinear part C - K*dtheta
    out["w_true"] = nonlinear_transmitted_torque(rec["torque_transmitted"], dth, stiffness)
    return out


def trace_names(recorded: Sequence[str]) -> tuple[str, ...]:
    """The trace columns :func:`derive_traces` gives for rows of the ``recorded`` columns, in order."""
    return TRACE_COLUMNS + tuple(c for c in recorded if c not in TRACE_COLUMNS) + ("w_true",)


class TraceStore(Protocol):
    """Where the blocks of traces go (memory, or files on disk)."""

    def open(self, columns: Sequence[str], rows: int, shape: tuple[int, ...] = ()) -> None:
        """Get ready for at most ``rows`` rows of ``columns`` (each value of a row of ``shape``)."""
        ...

    def append(self, block: Mapping[str, np.ndarray]) -> None:
        """Store the next rows (every opened column, (m, *shape) arrays)."""
        ...

    @property
    def rows(self) -> int:
        """Rows stored so far."""
        ...

    def add_columns(self, columns: Mapping[str, np.ndarray]) -> None:
        """Add whole traces known only at the end (``rows`` values each)."""
        ...

    def traces(self) -> Mapping[str, Any]:
        """The stored traces, one per column: arrays, or lazy columns sliceable like arrays (``x[a:b]``)."""
        ...


class MemoryStore:
    """Traces in preallocated arrays, ``(capacity, *shape)`` each (``capacity`` rows at most)."""

    def __init__(self, capacity: int, columns: Sequence[str] | None = None) -> None:
        self.capacity = capacity
        self.keep = None if columns is None else tuple(columns)
        self._arrays: dict[str, np.ndarray] = {}
        self._rows = 0

    def open(self, columns: Sequence[str], rows: int, shape: tuple[int, ...] = ()) -> None:
        cols = [c for c in columns if self.keep is None or c in self.keep]
        n = min(rows, self.capacity)
        self._arrays = {c: np.full((n, *shape), np.nan) for c in cols}
        self._rows = 0

    def append(self, block: Mapping[str, np.ndarray]) -> None:
        m = 0
        for c, a in self._arrays.items():
            v = block[c]
            m = v.shape[0]
            a[self._rows:self._rows + m] = v
        self._rows += m

    @property
    def rows(self) -> int:
        return self._rows

    def add_columns(self, columns: Mapping[str, np.ndarray]) -> None:
        for c, v in columns.items():
            if self.keep is None or c in self.keep:
                self._arrays[c] = np.ascontiguousarray(v[:self._rows], dtype=np.float64)

    def traces(self) -> dict[str, np.ndarray]:
        return {c: a[:self._rows] for c, a in self._arrays.items()}


class Recorder:
    """Staged rows -> derived traces -> store (+ a full-rate store of the metric columns) -> observers.

    ``columns`` names the values of a staged row; ``derive(recorded columns, block)`` gives every
    trace of a block (see :func:`derive_traces`); ``store`` gets every ``every``-th row (the rows of
    control steps 0, every, 2*every, ...); ``metric_store`` (when ``every`` > 1) every row of the
    ``metric_columns``. ``observers`` get ``chunk(rows, first_row)`` blocks of exactly ``chunk_rows``
    stored rows (the last one may be shorter), columns in :attr:`names` order.
    """

    def __init__(self, columns: Sequence[str], store: TraceStore, *,
                 derive: Callable[[dict[str, np.ndarray], Block], dict[str, np.ndarray]],
                 every: int = 1, metric_store: TraceStore | None = None, observers: Sequence[Any] = (),
                 chunk_rows: int = 1000, block: int = BLOCK_ROWS) -> None:
        if len(set(columns)) != len(columns):
            raise ValueError(f"duplicate trace names in {list(columns)}")
        if every < 1 or chunk_rows < 1 or block < 1:
            raise ValueError("Recorder: every, chunk_rows and block must be >= 1")
        self.columns = tuple(columns)
        self.names = trace_names(self.columns)
        self.stage: list[tuple[Any, ...]] = []
        self.store = store
        self.metric_store = metric_store if every > 1 else None
        self.derive = derive
        self.every = every
        self.block = block
        self.observers = list(observers)
        self.chunk_rows = chunk_rows
        self._pending: list[np.ndarray] = []
        self._pending_rows = 0
        self._sent = 0
        self.steps = 0        # control steps recorded (before decimation)

    def flush(self, blk: Block) -> None:
        """Turn the staged rows (control steps ``blk.first``, ...) into traces and store them."""
        st = self.stage
        if not st:
            return
        m = len(st)
        if isinstance(st[0][0], np.ndarray):       # a batch: (m, ncols, nsim)
            rows = np.array(st, dtype=np.float64)
        else:   # one run, rows of scalars: the same float64 values as np.array(st), in fewer instructions
            rows = np.fromiter(_chain(st), dtype=np.float64, count=m * len(st[0])).reshape(m, len(st[0]))
        st.clear()
        rec = {c: rows[:, i] for i, c in enumerate(self.columns)}
        sub = Block(blk.first, m, *(None if a is None else a[:m] for a in (blk.time, blk.theta_ref, blk.omega_ref,
                                                                          blk.alpha_ref)))
        full = self.derive(rec, sub)
        self.steps += m
        if self.metric_store is not None:
            self.metric_store.append(full)
        if self.every > 1:
            i0 = (-blk.first) % self.every
            full = {c: v[i0::self.every] for c, v in full.items()}
        self.store.append(full)
        if self.observers:
            n_rows = next(iter(full.values())).shape[0]
            if n_rows:
                self._pending.append(np.column_stack([full[c] for c in self.names]))
                self._pending_rows += n_rows
                self._emit(final=False)

    def finish(self) -> None:
        """Hand the observers the rows still pending."""
        self._emit(final=True)

    def _emit(self, final: bool) -> None:
        while self._pending_rows >= self.chunk_rows or (final and self._pending_rows):
            rows = self._pending[0] if len(self._pending) == 1 else np.concatenate(self._pending)
            k = min(self.chunk_rows, rows.shape[0])
            chunk, rest = rows[:k], rows[k:]
            self._pending = [rest] if rest.shape[0] else []
            self._pending_rows = rest.shape[0]
            for obs in self.observers:
                obs.chunk(chunk, self._sent)
            self._sent += k
