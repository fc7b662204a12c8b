"""Cross-check of the plant FMUs against independent references (fmi-cross-check style).

``fmus/<Model>/<Model>_in.csv`` (inputs) and ``<Model>_ref.opt`` (experiment) are each model's
cross-check case; ``<Model>_ref.csv`` is produced by an independent Python model of the plant
(``lbsc_fmi.problems.<name>.reference``). The FMU's result must match it within 1e-6 m and
1e-7 m/s. The rule by which fmpy applies the CSV inputs to a co-simulation FMU is written down
in ``fmus/README.md``, implemented by lbsc_fmi.plant.crosscheck to feed the reference models,
and checked here against what the FMU received.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv
from plant_cases import ACC, CCC, PlantCase

from lbsc_fmi.plant.build import fmu_path
from lbsc_fmi.plant.crosscheck import CrosscheckCase, case_file, input_rule, read_opt
from lbsc_fmi.problems.acc.reference import CROSSCHECK as ACC_CROSSCHECK
from lbsc_fmi.problems.ccc.plant import INPUTS, PlantParameters
from lbsc_fmi.problems.ccc.reference import CROSSCHECK as CCC_CROSSCHECK

P = PlantParameters()

# Tolerances against the reference (absolute, per unit).
TOLERANCES = {"m": 1e-6, "m/s": 1e-7, "m/s2": 1e-6, "N": 1e-3}


@dataclass(frozen=True)
class Case:
    plant: PlantCase
    crosscheck: CrosscheckCase  # how the reference model is fed and its file written

    @property
    def model(self) -> str:
        return self.plant.model

    def file(self, suffix: str) -> Path:
        return case_file(self.model, suffix)

    def __str__(self) -> str:
        return self.model


CASES = (
    Case(CCC, CCC_CROSSCHECK),
    Case(ACC, ACC_CROSSCHECK),
)
each_case = pytest.mark.parametrize("case", CASES, ids=str)


def simulate(case: Case, fmi_version: int) -> np.ndarray:
    opt = read_opt(case.file("_ref.opt"))
    return simulate_fmu(
        str(fmu_path(fmi_version, case.model)),
        fmi_type="CoSimulation",
        input=read_csv(case.file("_in.csv")),
        start_time=opt["StartTime"],
        stop_time=opt["StopTime"],
        step_size=opt["StepSize"],
        relative_tolerance=opt["RelTol"],
        output_interval=opt["OutputInterval"],
        output=[*case.plant.outputs, *case.plant.inputs],
    )


_RESULTS: dict[str, np.ndarray] = {}


def fmi2_result(case: Case) -> np.ndarray:
    """The FMI 2.0 run of the case (once per model)."""
    if case.model not in _RESULTS:
        _RESULTS[case.model] = simulate(case, 2)
    return _RESULTS[case.model]


@pytest.fixture
def result(case: Case) -> np.ndarray:
    return fmi2_result(case)


@each_case
def test_case_files_are_well_formed(case: Case) -> None:
    assert case.file("_in.csv").stat().st_size < 100_000
    header = case.file("_in.csv").read_text().splitlines()[0]
    assert header == "time," + ",".join(case.plant.inputs)
    table = read_csv(case.file("_in.csv"))
    assert read_opt(case.file("_ref.opt")) == {
        "StartTime": 0.0,
        "StopTime": 100.0,
        "StepSize": 0.02,
        "RelTol": 1e-6,
        "OutputInterval": 0.02,
    }
    t = table["time"]
    assert t[0] == 0.0 and t[-1] == 100.0
    assert np.all(np.diff(t) >= 0.0)
    # Jumps are duplicate pairs, never triples, and every row lies on the 0.1 s grid.
    assert not np.any((np.diff(t)[:-1] == 0) & (np.diff(t)[1:] == 0))
    assert np.allclose(np.round(t * 10.0) / 10.0, t, rtol=0, atol=1e-9)
    for name in case.plant.inputs:
        assert np.all(np.isfinite(table[name]))


def test_ccc_case_signals() -> None:
    table = read_csv(CASES[0].file("_in.csv"))
    assert np.all((table["u4"] > P.u_min) & (table["u4"] < P.u_max))

    def at(name: str, time: float) -> float:
        return float(input_rule(table, time, INPUTS)[INPUTS.index(name)])

    for time, a1 in [(0, 0.5), (3.98, 0.5), (4, 0), (20, 2), (25, 0), (40, -2.5), (44, 0)]:
        assert at("a1_cmd", time) == a1, time
    for time, f in [(0, 0.015), (9.98, 0.015), (10, 0.025), (45, 0.035), (75, 0.02), (99, 0.02)]:
        assert at("f_roll", time) == f, time
    assert at("g_dtheta", 69.98) == 0.0
    for time in (70.1, 85.0, 99.9):
        assert at("g_dtheta", time) == pytest.approx(2.5 * math.sin(0.5 * time), abs=1e-10)


@each_case
def test_inputs_reach_the_fmu_as_documented(case: Case, result: np.ndarray) -> None:
    """The inputs recorded after the step ending at t_(k+1) are those applied from t_k: what
    the reference model is fed (row 0, at t = 0, the first CSV row)."""
    times = result["time"]
    assert len(times) == 5001
    np.testing.assert_allclose(times, np.arange(5001) * 0.02, rtol=0, atol=1e-12)
    applied = np.array([result[name] for name in case.plant.inputs]).T
    _, held = case.crosscheck.held_inputs()
    np.testing.assert_array_equal(applied, np.vstack([held[:1], held]))


def test_ccc_scenario_is_the_intended_one() -> None:
    result = fmi2_result(CASES[0])
    t = result["time"]

    def v1(time: float) -> float:
        return float(result["v1"][round(time / 0.02)])

    # The lead's commanded profile is followed exactly (no saturation before 70 s).
    for time, expected in [(0, 18), (4, 20), (20, 20), (25, 30), (40, 30), (44, 20), (70, 20)]:
        assert v1(time) == pytest.approx(expected, abs=1e-9), time
    # Car 4 stays between cars 3 and 5 under its open-loop force profile.
    assert np.all((result["headway"] > 25.0) & (result["headway"] < 100.0))
    gap45 = result["p4"] - result["p5"]
    assert np.all((gap45 > 25.0) & (gap45 < 100.0))
    assert t[-1] == pytest.approx(100.0, abs=1e-12)


def test_acc_scenario_is_the_intended_one() -> None:
    result = fmi2_result(CASES[1])
    u_min, u_max = ACC.parameters.u_min, ACC.parameters.u_max

    def at(name: str, time: float) -> float:
        return float(result[name][round(time / 0.02)])

    # The force saturates at the start and in both bursts, and follows F_w in between.
    for time, force in [(0.5, u_max), (41.0, u_max), (70.5, u_min), (71.0, u_min)]:
        assert at("F", time) == force, time
    inside = (result["F_w"] > u_min) & (result["F_w"] < u_max)
    assert 0.5 < np.mean(inside) < 1.0
    np.testing.assert_array_equal(result["F"][inside], result["F_w"][inside])
    # The lead's speed jumps at 80 s; the follower stays behind it and keeps moving.
    assert at("v_lead", 80.0) == 10.0 and at("v_lead", 80.02) == 15.0
    assert np.all((result["z"] > 0.0) & (result["z"] < 150.0)) and np.all(result["v"] > 0.0)


@each_case
def test_fmi3_gives_the_same_result(case: Case, result: np.ndarray) -> None:
    other = simulate(case, 3)
    for name in case.plant.outputs:
        np.testing.assert_array_equal(other[name], result[name])


def compare_with_reference(case: Case, result: np.ndarray, reference: np.ndarray) -> list[str]:
    """Assert the FMU result matches a reference table at the reference's times (the
    reference may hold every n-th row); return the compared columns."""
    rows = np.searchsorted(result["time"], reference["time"] - 1e-9)
    assert len(reference) >= 2 and np.all(rows < len(result))
    np.testing.assert_allclose(result["time"][rows], reference["time"], rtol=0, atol=1e-9)
    compared = []
    for name in reference.dtype.names:
        if name == "time" or name not in case.plant.outputs:
            continue
        tolerance = TOLERANCES[case.plant.units[name]]
        np.testing.assert_allclose(
            result[name][rows], reference[name], rtol=0, atol=tolerance, err_msg=name
        )
        compared.append(name)
    assert set(case.plant.states) <= set(compared)
    return compared


@each_case
def test_comparison_detects_a_deviation(case: Case, result: np.ndarray) -> None:
    """The comparator itself: a copy passes, a 1e-5 m error in one position fails."""
    names = ["time", *case.plant.outputs]
    reference = np.array(
        list(zip(*(result[n] for n in names), strict=True)),
        dtype=[(n, np.float64) for n in names],
    )
    assert len(compare_with_reference(case, result, reference)) == len(case.plant.outputs)
    position = case.plant.states[min(2, len(case.plant.states) - 1)]
    reference[position][2500] += 1e-5
    with pytest.raises(AssertionError, match=position):
        compare_with_reference(case, result, reference)


@each_case
def test_matches_the_independent_reference(case: Case, result: np.ndarray) -> None:
    """The committed reference (independent SciPy model), every 0.5 s over 100 s."""
    reference = read_csv(case.file("_ref.csv"))
    assert len(reference) == 201
    compare_with_reference(case, result, reference)


@each_case
def test_reference_file_is_what_the_reference_model_gives(case: Case) -> None:
    """The committed <Model>_ref.csv is reproducible from the independent model."""
    committed = read_csv(case.file("_ref.csv"))
    fresh = case.crosscheck.reference_table()
    assert fresh.shape == (len(committed), len(committed.dtype.names))
    for j, name in enumerate(committed.dtype.names):
        np.testing.assert_allclose(
            fresh[:, j], committed[name], rtol=1e-13, atol=1e-12, err_msg=name
        )
