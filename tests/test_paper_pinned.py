"""The paper scenario's four-controller comparison, pinned: the trajectories recorded before the
problem binding (commit 02b757d) must come out bit for bit the same.

``data/paper_compare_pinned.json`` holds, per controller and record column (compute times
excepted: they are measurements), the SHA-256 of the column's float64 bytes and the values at
11 sample rows (to say where a difference is when there is one).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from lbsc_fmi.binding import TIMING_COLUMNS
from lbsc_fmi.experiments import compare
from lbsc_fmi.problems.ccc import paper_scenario

PINNED = json.loads((Path(__file__).parent / "data" / "paper_compare_pinned.json").read_text())


@pytest.fixture(scope="module")
def runs():
    # the reference core, bit for bit; the compiled core agrees with it within the issue's
    # tolerances (tests/test_core_agreement.py), not to the bit (its GP's exp and sums
    # round differently in the last place)
    return compare(paper_scenario(), core="reference")


@pytest.mark.parametrize("controller", sorted(PINNED))
def test_paper_trajectories_are_unchanged(runs, controller):
    pinned = PINNED[controller]
    trajectory = runs[controller][0].trajectory
    assert trajectory.n == pinned["steps"]
    columns = [c for c in trajectory.columns if c not in TIMING_COLUMNS]
    assert columns == list(pinned["columns"])  # same columns, same order
    rows = pinned["sample_rows"]
    for name in columns:
        values = np.ascontiguousarray(trajectory[name], dtype=np.float64)
        np.testing.assert_allclose(
            values[rows], pinned["columns"][name]["samples"], rtol=1e-12, atol=0.0, err_msg=name
        )
        digest = hashlib.sha256(values.tobytes()).hexdigest()[:24]
        assert digest == pinned["columns"][name]["sha256"], f"{controller}: column {name} changed"
