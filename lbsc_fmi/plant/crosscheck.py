"""The FMU's cross-check case (fmi-cross-check style, ``fmus/CCCPlant/CCCPlant_*``).

``CCCPlant_in.csv`` and ``CCCPlant_ref.opt`` define the case; ``CCCPlant_ref.csv`` is the
result of the independent Python model (:mod:`lbsc_fmi.plant.reference`), not of the FMU, and
holds the states p1..p5, v1..v5 and the headway every 0.5 s. Regenerate it with
``python -m lbsc_fmi.plant.crosscheck``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from fmpy.util import read_csv
from numpy.typing import NDArray

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.plant.parameters import INPUTS, OUTPUTS, PlantParameters
from lbsc_fmi.plant.reference import simulate_reference

__all__ = [
    "REFERENCE_COLUMNS",
    "case_dir",
    "input_rule",
    "read_opt",
    "reference_table",
    "write_reference",
]

REFERENCE_COLUMNS = (*(f"p{i}" for i in range(1, 6)), *(f"v{i}" for i in range(1, 6)), "headway")
REFERENCE_EVERY = 25  # communication steps between reference rows (0.5 s)


def case_dir() -> Path:
    return fmu_sources_dir() / "CCCPlant"


def read_opt(path: Path | None = None) -> dict[str, float]:
    options = {}
    for line in (path or case_dir() / "CCCPlant_ref.opt").read_text().splitlines():
        if line.strip():
            key, value = line.split(",")
            options[key.strip()] = float(value)
    return options


def input_rule(table: np.ndarray, t: float) -> NDArray[np.float64]:
    """The input values fmpy applies over the communication step that starts at t.

    As fmpy's ``Input.interpolate(..., after_event=True)`` does (see fmus/README.md): the first
    row before (and at) the first time, the last row after the last time; at a jump (two rows
    with the same time, matched with math.isclose) the later row; elsewhere linear
    interpolation between the rows around t, at the master's floating-point t = k*h.
    """
    times = table["time"]
    values = np.array([table[name] for name in INPUTS])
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
    result: NDArray[np.float64] = w0 * values[:, i0 - 1] + (1 - w0) * values[:, i0]
    return result


def reference_table() -> NDArray[np.float64]:
    """(rows, 1 + len(REFERENCE_COLUMNS)): time and the states, every REFERENCE_EVERY steps."""
    opt = read_opt()
    table = read_csv(case_dir() / "CCCPlant_in.csv")
    h = opt["OutputInterval"]  # fmpy's co-simulation communication step
    n = round((opt["StopTime"] - opt["StartTime"]) / h)
    inputs = np.array([input_rule(table, k * h) for k in range(n)])
    ref = simulate_reference(PlantParameters(), inputs, h)
    rows = np.arange(0, n + 1, REFERENCE_EVERY)
    cols = np.array([OUTPUTS.index(c) for c in REFERENCE_COLUMNS])
    return np.column_stack([ref.time[rows], ref.outputs[np.ix_(rows, cols)]])


def write_reference(path: Path | None = None) -> Path:
    path = path or case_dir() / "CCCPlant_ref.csv"
    lines = ["time," + ",".join(REFERENCE_COLUMNS)]
    lines += [
        ",".join(f"{v:.12g}" if i == 0 else f"{v:.15g}" for i, v in enumerate(row))
        for row in reference_table()
    ]
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    print(write_reference())
