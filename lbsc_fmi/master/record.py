"""The per-step record of a co-simulation run: named columns over a preallocated array.

Written as CSV with ``time`` first (readable by ``fmpy.util.read_csv``), atomically: the file
appears complete or not at all.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.errors import ConfigError

__all__ = ["Trajectory"]

FloatArray = NDArray[np.float64]


class Trajectory:
    """``rows`` rows of ``columns``; ``n`` of them are filled (a run may stop early)."""

    def __init__(self, columns: Sequence[str], rows: int) -> None:
        if not columns or columns[0] != "time":
            raise ConfigError("columns: the first column must be 'time'")
        if len(set(columns)) != len(columns):
            raise ConfigError(f"columns: names must be unique, got {list(columns)}")
        self.columns = tuple(columns)
        self.index = {name: j for j, name in enumerate(self.columns)}
        self.data: FloatArray = np.full((rows, len(columns)), np.nan)
        self.n = 0

    def __getitem__(self, name: str) -> FloatArray:
        """The filled part of one column (a view)."""
        try:
            return self.data[: self.n, self.index[name]]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None

    def to_csv(self, path: str | Path) -> Path:
        path = Path(path)
        header = ",".join(self.columns)
        lines = [header]
        lines.extend(",".join(repr(float(v)) for v in row) for row in self.data[: self.n])
        atomic_write_text(path, "\n".join(lines) + "\n")
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> Trajectory:
        path = Path(path)
        with path.open(encoding="utf-8") as fh:
            columns = fh.readline().strip().split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        traj = cls(columns, len(data))
        traj.data[:] = data
        traj.n = len(data)
        return traj
