"""Preallocated trace storage: one row per control period, one column per signal (SI units).

Sinks (``traces.npz``, metrics, figures, rerun) only read from a :class:`Recorder`.

Example
-------
>>> r = Recorder(("time", "u"), 3)
>>> r.append((0.0, 1.0)); r.append((0.001, 2.0))
>>> r.arrays()["u"].tolist()
[1.0, 2.0]
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np


class Recorder:
    """A (n_samples x n_columns) float64 table filled row by row."""

    def __init__(self, columns: Sequence[str], n_samples: int) -> None:
        if len(set(columns)) != len(columns):
            raise ValueError(f"duplicate trace names in {list(columns)}")
        self.columns = tuple(columns)
        self.index = {c: i for i, c in enumerate(self.columns)}
        self.buf = np.full((n_samples, len(self.columns)), np.nan)
        self.n = 0

    def append(self, row: Sequence[float]) -> None:
        """Store one sample (values in ``columns`` order)."""
        self.buf[self.n] = row
        self.n += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """Recorded samples so far, one contiguous 1-D array per trace."""
        return {c: np.ascontiguousarray(self.buf[: self.n, i]) for i, c in enumerate(self.columns)}

    def save_npz(self, path: Path) -> None:
        """Write ``traces.npz`` (uncompressed, so the bytes depend only on the values)."""
        np.savez(path, **self.arrays())
