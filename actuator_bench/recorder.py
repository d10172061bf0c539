"""Preallocated trace storage: one row per control period, one column per signal (SI units).

Sinks (``traces.npz``, metrics, figures, rerun) only read from a :class:`Recorder`.

Example
-------
>>> r = Recorder(("time", "u"), 3)
>>> r.append((0.0, 1.0)); r.append((0.001, 2.0))
>>> r.arrays()["u"].tolist(), len(r)
([1.0, 2.0], 2)
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


class Recorder:
    """A preallocated (n_samples x n_columns) float64 table filled row by row.

    Rows are staged in a short Python list (appending a tuple costs ~50 ns, assigning it to a numpy
    row ~2 us) and flushed into the table every ``stage`` rows or on :meth:`flush`; memory stays
    bounded by the table.
    """

    def __init__(self, columns: Sequence[str], n_samples: int, stage: int = 256) -> None:
        if len(set(columns)) != len(columns):
            raise ValueError(f"duplicate trace names in {list(columns)}")
        self.columns = tuple(columns)
        self.index = {c: i for i, c in enumerate(self.columns)}
        self.buf = np.full((n_samples, len(self.columns)), np.nan)
        self.n = 0          # rows in the table
        self._stage: list[Sequence[float]] = []
        self._stage_max = stage

    def append(self, row: Sequence[float]) -> None:
        """Store one sample (values in ``columns`` order)."""
        st = self._stage
        st.append(row)
        if len(st) >= self._stage_max:
            self.flush()

    def flush(self) -> None:
        """Move staged rows into the table."""
        st = self._stage
        if st:
            k = len(st)
            self.buf[self.n:self.n + k] = st
            self.n += k
            st.clear()

    def __len__(self) -> int:
        return self.n + len(self._stage)

    def arrays(self) -> dict[str, np.ndarray]:
        """Recorded samples so far, one contiguous 1-D array per trace."""
        self.flush()
        return {c: np.ascontiguousarray(self.buf[: self.n, i]) for i, c in enumerate(self.columns)}
