"""The FMU against the independent SciPy model on the paper scenario's inputs, 100 s."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv

from lbsc_fmi.plant.build import fmu_path
from lbsc_fmi.plant.crosscheck import case_file, input_rule
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.problems.ccc import paper_scenario
from lbsc_fmi.problems.ccc.inputs import exogenous_inputs
from lbsc_fmi.problems.ccc.plant import INPUTS, OUTPUTS
from lbsc_fmi.problems.ccc.reference import simulate_reference

SCENARIO = paper_scenario()


@pytest.fixture(scope="module")
def inputs() -> np.ndarray:
    """The paper scenario's exogenous inputs; u4 from the cross-check case (a force profile
    that keeps car 4 in traffic) plus a 2-s burst beyond the bound to exercise saturation."""
    exo = exogenous_inputs(SCENARIO)
    table = read_csv(case_file("CCCPlant", "_in.csv"))
    t = exo.time[:-1]
    u4 = np.array([input_rule(table, tk, ("u4",))[0] for tk in t])
    u4[(t >= 50.0) & (t < 52.0)] += 6000.0
    return np.column_stack([u4, exo.values])


@pytest.fixture(scope="module")
def reference(inputs):
    return simulate_reference(SCENARIO.plant, inputs, SCENARIO.control_period)


def _run_fmu(version: int, inputs: np.ndarray) -> np.ndarray:
    with FmuSlave(fmu_path(version)) as slave:
        slave.initialize(SCENARIO.plant.start_values())
        u, y = slave.inputs(INPUTS), slave.outputs(OUTPUTS)
        rows = []
        for row in inputs:
            u.values[:] = row
            u.write()
            rows.append(y.read().copy())
            slave.step(SCENARIO.control_period)
        rows.append(y.read().copy())
    return np.array(rows)


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_matches_independent_model(version, inputs, reference):
    fmu = _run_fmu(version, inputs)
    assert fmu.shape == reference.outputs.shape
    i = {name: j for j, name in enumerate(OUTPUTS)}
    positions = [i[f"p{c}"] for c in range(1, 6)]
    velocities = [i[f"v{c}"] for c in range(1, 6)]
    assert np.max(np.abs(fmu[:, positions] - reference.outputs[:, positions])) <= 1e-6
    assert np.max(np.abs(fmu[:, velocities] - reference.outputs[:, velocities])) <= 1e-7
    # the burst really saturated car 4, and the lead followed its command
    assert np.max(fmu[:, i["F4"]]) == pytest.approx(SCENARIO.plant.u_max)
    assert fmu[round(30.0 / 0.02), i["v1"]] == pytest.approx(30.0, abs=1e-9)


def test_reference_is_sensitive_to_the_model(inputs, reference):
    """The comparison can fail: a 1 % heavier plant moves the cars by far more than 1e-6 m."""
    heavier = simulate_reference(
        SCENARIO.plant.replace(M=1666.5), inputs[:1000], SCENARIO.control_period
    )
    assert np.max(np.abs(heavier.outputs[:, :5] - reference.outputs[:1001, :5])) > 1e-3
