"""The paper scenario's five-controller comparison, pinned (tests/data/make_paper_pins.py wrote
the pins; README, "Reproducibility").

* The compiled core is pinned bit for bit: the SHA-256 of every record column (compute times
  excepted: they are measurements). Its results are the same bits on every x86-64 CPU
  (OpenBLAS kernel, NumPy SIMD level, glibc's FMA or non-FMA libm): no BLAS, no platform
  libm, no FMA contraction on its path. On another platform than the pins' (not x86-64, or
  other NumPy / FMPy versions) the bits are not claimed, and the run is held to the reference
  core's tolerances instead.
* The reference core (NumPy, SciPy, OpenBLAS: their last bits differ per CPU, and the GP
  refits amplify them) is held to the pinned values within per-column tolerances: ten times
  the largest difference measured under six CPU emulations when the pins were made.
* Both checks catch a real change: a one-line change of the model (the human drivers' gain
  k_p 2000 -> 2001 N s/m) fails them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import platform
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest

from lbsc_fmi.experiments import compare
from lbsc_fmi.master import TIMING_COLUMNS
from lbsc_fmi.numerics import DETERMINISTIC
from lbsc_fmi.problems.ccc import paper_scenario
from lbsc_fmi.settings import RunSettings

pytestmark = pytest.mark.numerics

PINS = json.loads((Path(__file__).parent / "data" / "paper_compare_pinned.json").read_text())
ROWS = PINS["rows"]
CONTROLLERS = sorted(PINS["controllers"])


def _bits_claimed() -> bool:
    """The compiled core's bits are claimed where the pins were made: x86-64, the same NumPy
    and FMPy (the master's elementwise NumPy and the FMI calls), the deterministic functions
    built."""
    made = PINS["platform"]
    return (
        DETERMINISTIC
        and platform.machine() == made["machine"]
        and np.__version__ == made["numpy"]
        and fmpy.__version__ == made["fmpy"]
    )


def _columns(trajectory: Any) -> dict[str, np.ndarray]:
    return {
        c: np.ascontiguousarray(trajectory[c], dtype=np.float64)
        for c in trajectory.columns
        if c not in TIMING_COLUMNS
    }


def bit_differences(pinned: dict[str, Any], columns: dict[str, np.ndarray]) -> list[str]:
    """The columns whose bits differ from the pins (their SHA-256)."""
    return [
        name
        for name, values in columns.items()
        if hashlib.sha256(values.tobytes()).hexdigest()[:24] != pinned["columns"][name]["sha256"]
    ]


def beyond_tolerance(pinned: dict[str, Any], columns: dict[str, np.ndarray]) -> list[str]:
    """The columns whose values at the pinned rows differ from the pins by more than their
    tolerance (NaN only where the pin is NaN), with the first such row."""
    out = []
    for name, values in columns.items():
        pin = pinned["columns"][name]
        want = np.array([math.nan if v is None else v for v in pin["samples"]])
        got = values[ROWS]
        nan_ok = np.isnan(want) & np.isnan(got)
        ok = nan_ok | (np.abs(got - want) <= pin["tolerance"])
        if not ok.all():
            i = int(np.argmin(ok))
            out.append(
                f"{name} at row {ROWS[i]}: {got[i]!r}, pinned {want[i]!r} "
                f"(tolerance {pin['tolerance']:.3g})"
            )
    return out


@pytest.fixture(scope="module")
def compiled_runs() -> dict[str, Any]:
    return compare(paper_scenario(), settings=RunSettings(core="compiled"))


@pytest.fixture(scope="module")
def reference_runs() -> dict[str, Any]:
    return compare(paper_scenario(), settings=RunSettings(core="reference"))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_compiled_core_gives_the_pinned_bits(compiled_runs, controller):
    pinned = PINS["controllers"][controller]
    columns = _columns(compiled_runs[controller][0].trajectory)
    assert len(next(iter(columns.values()))) == pinned["steps"]
    assert list(columns) == list(pinned["columns"])  # same columns, same order
    if not _bits_claimed():
        assert beyond_tolerance(pinned, columns) == []
        pytest.skip(f"bits pinned on {PINS['platform']}; held to the tolerances here")
    assert bit_differences(pinned, columns) == [], beyond_tolerance(pinned, columns)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_reference_core_stays_within_the_pinned_tolerances(reference_runs, controller):
    pinned = PINS["controllers"][controller]
    columns = _columns(reference_runs[controller][0].trajectory)
    assert list(columns) == list(pinned["columns"])
    assert beyond_tolerance(pinned, columns) == []


def test_a_one_line_model_change_fails_both_checks():
    """k_p of the human drivers 2000 -> 2001 N s/m (one line of paper.toml): LBSC's run
    changes bits and moves beyond the reference core's tolerances."""
    scenario = paper_scenario()
    changed = scenario.replace(plant=dataclasses.replace(scenario.plant, k_p=2001.0))
    run = compare(changed, settings=RunSettings(core="compiled"), controllers=["lbsc"])["lbsc"][0]
    columns = _columns(run.trajectory)
    pinned = PINS["controllers"]["lbsc"]
    assert {"p4", "u4", "h1"} <= set(bit_differences(pinned, columns))
    beyond = {entry.split(" ")[0] for entry in beyond_tolerance(pinned, columns)}
    assert {"p4", "h1", "V"} <= beyond, beyond
