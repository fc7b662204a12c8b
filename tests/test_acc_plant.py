"""The adaptive-cruise-control plant FMU (ACCPlant) against its contract and an independent
SciPy model.

What holds for every plant FMU (fmpy validate, layout, model exchange vs co-simulation,
dependencies, FMU state, Discard, libcosim, cross-check, directional derivatives) is tested
for ACCPlant by the parametrized tests in test_plant_fmu.py, test_plant_libcosim.py,
test_plant_crosscheck.py and test_jacobian.py; here is what is particular to it.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from plant_cases import ACC, VERSIONS, Plant, remove_unzipped

from lbsc_fmi.plant.build import fmu_path
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.problems.acc.plant import (
    ACC_INPUTS,
    ACC_OUTPUTS,
    ACC_STATES,
    MODEL,
    AccPlantParameters,
)
from lbsc_fmi.problems.acc.reference import simulate_acc_reference

P = AccPlantParameters()
H = 0.02
each_version = pytest.mark.parametrize("version", VERSIONS)


@pytest.fixture(scope="module", autouse=True)
def _cleanup() -> object:
    yield
    remove_unzipped()


def equations(x: np.ndarray, u: dict[str, float], p: AccPlantParameters = P) -> np.ndarray:
    """Independent numpy statement: (a, z_dot, F) at state (p, v, z) and inputs."""
    v = x[1]
    force = min(max(u["F_w"], -p.c_d * p.m * p.g), p.c_a * p.m * p.g)
    return np.array([(force - p.f0 - p.f1 * v - p.f2 * v * v) / p.m, u["v_lead"] - v, force])


# ------------------------------------------------------------------------------------------
# The Python side of the contract
# ------------------------------------------------------------------------------------------


def test_parameters_are_the_fmu_parameters_with_their_units() -> None:
    md = read_model_description(str(fmu_path(2, MODEL)))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    fields = dataclasses.fields(AccPlantParameters)
    assert [f.name for f in fields] == list(params)
    for f in fields:
        assert f.metadata["unit"] == params[f.name].unit, f.name
        assert float(params[f.name].start) == getattr(P, f.name), f.name
    names = [v.name for v in md.modelVariables]
    assert [n for n in names if n in ACC_INPUTS] == list(ACC_INPUTS)
    assert [n for n in names if n in ACC_OUTPUTS] == list(ACC_OUTPUTS)
    assert ACC_OUTPUTS[:3] == ACC_STATES


def test_parameter_values_and_problems() -> None:
    assert P.start_values() == {f.name: getattr(P, f.name) for f in dataclasses.fields(P)}
    assert (P.m, P.g, P.f0, P.f1, P.f2, P.c_a, P.c_d) == (1650.0, 9.81, 0.1, 5.0, 0.25, 0.3, 0.3)
    assert (P.p_init, P.v_init, P.z_init, P.internal_step) == (0.0, 20.0, 100.0, 1e-3)
    assert P.u_max == pytest.approx(4855.95) and P.u_min == pytest.approx(-4855.95)
    assert P.replace(c_d=0.5).u_min == pytest.approx(-0.5 * 1650 * 9.81)
    assert P.problems() == []
    bad = P.replace(m=0.0, f1=-1.0, z_init=math.nan, internal_step=-1e-3)
    problems = " ".join(bad.problems())
    for name in ("m must be > 0", "f1 must be >= 0", "z_init must be finite", "internal_step"):
        assert name in problems
    with pytest.raises(dataclasses.FrozenInstanceError):
        P.m = 1.0  # type: ignore[misc]


# ------------------------------------------------------------------------------------------
# Equations, saturation, feedthrough
# ------------------------------------------------------------------------------------------


@each_version
def test_equations_match_independent_statement(version: int) -> None:
    rng = np.random.default_rng(11)
    plant = Plant(fmu_path(version, MODEL), version, kind="me")
    plant.initialize()
    for _ in range(200):
        x = np.array([rng.uniform(-100, 1000), rng.uniform(-5, 40), rng.uniform(-10, 200)])
        u = {"F_w": float(rng.uniform(-9000, 9000)), "v_lead": float(rng.uniform(0, 35))}
        plant.set_states(list(x))
        plant.set(**u)
        got = np.array(plant.get("a", "z_dot", "F"))
        np.testing.assert_allclose(got, equations(x, u), rtol=1e-13, atol=1e-13)
        assert plant.derivatives() == [x[1], got[0], got[1]]
        assert plant.get("p", "v", "z") == list(x)
    plant.free()


@each_version
def test_saturation_feedthrough_and_parameters(version: int) -> None:
    plant = Plant(fmu_path(version, MODEL), version)
    plant.initialize(m=2000.0, c_a=0.25, v_init=15.0)
    plant.set(F_w=1e9)
    assert plant.get("F") == [0.25 * 2000.0 * P.g]
    plant.set(F_w=-1e9)
    assert plant.get("F") == [-P.c_d * 2000.0 * P.g]
    plant.set(F_w=1234.5, v_lead=17.0)  # no step needed: direct feedthrough
    assert plant.get("F", "z_dot") == [1234.5, 2.0]
    assert plant.get("a")[0] == pytest.approx((1234.5 - 0.1 - 5 * 15 - 0.25 * 225) / 2000.0)
    plant.step(0.0, H)
    with pytest.raises(FMICallException):
        plant.set(m=1000.0)
    assert "fixed" in plant.errors()
    plant.free()


# ------------------------------------------------------------------------------------------
# Against the independent SciPy model, 100 s
# ------------------------------------------------------------------------------------------


def v_lead_at(t: float) -> float:
    """A lead that speeds up, weaves, then brakes."""
    return max(
        13.89 + 0.15 * min(t, 40.0) + 1.5 * math.sin(0.4 * t) - 0.5 * max(0.0, t - 70.0), 5.0
    )


def command(t: float, v: float, z: float) -> float:
    """A headway law (z -> 1.8 v + 5 m) that saturates at the start, with two bursts beyond
    the force bounds."""
    if 30.0 <= t < 33.0:
        return 7000.0
    if 60.0 <= t < 62.0:
        return -9000.0
    drag = P.f0 + P.f1 * v + P.f2 * v * v
    return drag + P.m * (0.3 * (z - (1.8 * v + 5.0)) + 1.5 * (v_lead_at(t) - v))


@pytest.fixture(scope="module")
def run() -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """100 s of each FMU in closed loop; returns the inputs FMI 2.0 received, held over each
    step, and every version's outputs (the same inputs replayed into FMI 3.0)."""
    fmu: dict[int, np.ndarray] = {}
    inputs = np.empty((5000, 2))
    for version in VERSIONS:
        with FmuSlave(fmu_path(version, MODEL)) as slave:
            slave.initialize(P.start_values())
            u, y = slave.inputs(ACC_INPUTS), slave.outputs(ACC_OUTPUTS)
            rows = [y.read().copy()]
            for k in range(5000):
                if version == VERSIONS[0]:
                    _, v, z = rows[-1][:3]
                    inputs[k] = command(k * H, v, z), v_lead_at(k * H)
                u.values[:] = inputs[k]
                u.write()
                rows[-1] = y.read().copy()  # the outputs with the inputs of this step
                slave.step(H)
                rows.append(y.read().copy())
            assert slave.time == 100.0
        fmu[version] = np.array(rows)
    return inputs, fmu


@each_version
def test_fmu_matches_independent_model(
    run: tuple[np.ndarray, dict[int, np.ndarray]], version: int
) -> None:
    inputs, fmu = run
    reference = simulate_acc_reference(P, inputs, H).outputs
    assert fmu[version].shape == reference.shape == (5001, len(ACC_OUTPUTS))
    col = {name: j for j, name in enumerate(ACC_OUTPUTS)}
    for name, tolerance in [("p", 1e-6), ("z", 1e-6), ("v", 1e-7), ("z_dot", 1e-7)]:
        error = np.max(np.abs(fmu[version][:, col[name]] - reference[:, col[name]]))
        assert error <= tolerance, (name, error)
    np.testing.assert_allclose(fmu[version][:, col["a"]], reference[:, col["a"]], atol=1e-6)
    np.testing.assert_allclose(fmu[version][:, col["F"]], reference[:, col["F"]], atol=1e-6)
    # The run saturates the force at both bounds and the lead's speed varies.
    force = fmu[version][:, col["F"]]
    assert force.max() == P.u_max and force.min() == P.u_min
    assert np.ptp(inputs[:, 1]) > 5.0 and np.all(fmu[version][:, col["z"]] > 0.0)


def test_reference_is_sensitive_to_the_model(run: tuple[np.ndarray, dict[int, np.ndarray]]) -> None:
    """The comparison can fail: a 1 % heavier car moves by far more than 1e-6 m."""
    inputs, fmu = run
    heavier = simulate_acc_reference(P.replace(m=1666.5), inputs[:1000], H).outputs
    assert np.max(np.abs(heavier[:, 0] - fmu[2][:1001, 0])) > 1e-3


def test_fmu_file_declares_directional_derivatives(tmp_path: Path) -> None:
    for version in VERSIONS:
        with FmuSlave(fmu_path(version, MODEL)) as slave:
            assert slave.file.provides_directional_derivatives
            assert slave.file.model_identifier == ACC.model
