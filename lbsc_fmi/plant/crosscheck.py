"""The cross-check case of a plant FMU, fmi-cross-check style (``fmus/<Model>/<Model>_*``).

``<Model>_in.csv`` (the inputs, in the FMU's input order) and ``<Model>_ref.opt`` (the
experiment) define the case; ``<Model>_ref.csv`` is the result of the model's independent
Python model, not of the FMU: time and the states (and derived outputs) every 0.5 s. Each
problem's reference module regenerates its file (``python -m lbsc_fmi.problems.<name>.reference``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.util import read_csv
from numpy.typing import NDArray

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.plant.reference_base import ReferenceResult

__all__ = ["REFERENCE_EVERY", "CrosscheckCase", "case_file", "input_rule", "read_opt"]

FloatArray = NDArray[np.float64]

REFERENCE_EVERY = 25  # communication steps between reference rows (0.5 s)


def case_file(model: str, suffix: str) -> Path:
    """``fmus/<model>/<model><suffix>``, e.g. ``case_file("ACCPlant", "_in.csv")``."""
    return fmu_sources_dir() / model / f"{model}{suffix}"


def read_opt(path: Path) -> dict[str, float]:
    options = {}
    for line in path.read_text().splitlines():
        if line.strip():
            key, value = line.split(",")
            options[key.strip()] = float(value)
    return options


def input_rule(table: np.ndarray, t: float, names: Sequence[str]) -> FloatArray:
    """The values of the inputs ``names`` fmpy applies over the communication step that starts
    at t.

    As fmpy's ``Input.interpolate(..., after_event=True)`` does (see fmus/README.md): the first
    row before (and at) the first time, the last row after the last time; at a jump (two rows
    with the same time, matched with math.isclose) the later row; elsewhere linear
    interpolation between the rows around t, at the master's floating-point t = k*h.
    """
    times = table["time"]
    values = np.array([table[name] for name in names])
    i0 = int(np.searchsorted(times, t))  # first row with time >= t
    if i0 == 0:
        return values[:, 0]
    if i0 == len(times):
        return values[:, -1]
    if math.isclose(t, times[i0]) and i0 + 1 < len(times) and times[i0 + 1] == times[i0]:
        while i0 + 1 < len(times) and times[i0 + 1] == times[i0]:
            i0 += 1
        return values[:, i0]
    t0, t1 = times[i0 - 1], times[i0]
    w0 = (t1 - t) / (t1 - t0)
    result: FloatArray = w0 * values[:, i0 - 1] + (1 - w0) * values[:, i0]
    return result


@dataclass(frozen=True)
class CrosscheckCase:
    """A model's case: its FMU inputs in the CSV's order, the columns of its reference file
    and ``simulate(inputs, h)``, its independent model fed with inputs held over each step."""

    model: str
    input_names: tuple[str, ...]
    columns: tuple[str, ...]
    simulate: Callable[[FloatArray, float], ReferenceResult]

    def held_inputs(self) -> tuple[float, FloatArray]:
        """(communication step h, inputs held over each step): row k is what fmpy's
        ``simulate_fmu`` applies from ``<model>_in.csv`` before ``doStep(k*h, h)``."""
        opt = read_opt(case_file(self.model, "_ref.opt"))
        table = read_csv(case_file(self.model, "_in.csv"))
        h = opt["OutputInterval"]  # fmpy's co-simulation communication step
        n = round((opt["StopTime"] - opt["StartTime"]) / h)
        return h, np.array([input_rule(table, k * h, self.input_names) for k in range(n)])

    def reference_table(self) -> FloatArray:
        """(rows, 1 + len(columns)): time and the columns every REFERENCE_EVERY steps."""
        h, inputs = self.held_inputs()
        ref = self.simulate(inputs, h)
        rows = np.arange(0, len(inputs) + 1, REFERENCE_EVERY)
        cols = np.array([ref.names.index(c) for c in self.columns])
        return np.column_stack([ref.time[rows], ref.outputs[np.ix_(rows, cols)]])

    def write_reference(self, path: Path | None = None) -> Path:
        """Write the reference table to ``path`` (default: the case's ``<model>_ref.csv``)."""
        path = path or case_file(self.model, "_ref.csv")
        lines = ["time," + ",".join(self.columns)]
        lines += [
            ",".join(f"{v:.12g}" if i == 0 else f"{v:.15g}" for i, v in enumerate(row))
            for row in self.reference_table()
        ]
        atomic_write_text(path, "\n".join(lines) + "\n")
        return path
