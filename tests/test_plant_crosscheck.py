"""Cross-check of the plant FMU against an independent reference (fmi-cross-check style).

``fmus/CCCPlant/CCCPlant_in.csv`` (inputs) and ``CCCPlant_ref.opt`` (experiment) are the
cross-check case; ``CCCPlant_ref.csv`` is produced by an independent Python model of the plant.
When it exists, the FMU's result must match it within 1e-6 m and 1e-7 m/s. The rule by which
fmpy applies the CSV inputs to a co-simulation FMU is written down in ``fmus/README.md`` and
checked here against what the FMU actually received.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv

from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.plant.build import fmu_path
from lbsc_fmi.plant.crosscheck import input_rule, read_opt, reference_table
from lbsc_fmi.plant.parameters import INPUTS, OUTPUTS, PlantParameters

CASE = fmu_sources_dir() / "CCCPlant"
IN_CSV = CASE / "CCCPlant_in.csv"
REF_OPT = CASE / "CCCPlant_ref.opt"
REF_CSV = CASE / "CCCPlant_ref.csv"
P = PlantParameters()

# Tolerances against the reference (absolute, per unit).
TOLERANCES = {"p": 1e-6, "headway": 1e-6, "v": 1e-7, "a": 1e-6, "F": 1e-3}


def simulate(fmi_version: int) -> np.ndarray:
    opt = read_opt()
    return simulate_fmu(
        str(fmu_path(fmi_version)),
        fmi_type="CoSimulation",
        input=read_csv(IN_CSV),
        start_time=opt["StartTime"],
        stop_time=opt["StopTime"],
        step_size=opt["StepSize"],
        relative_tolerance=opt["RelTol"],
        output_interval=opt["OutputInterval"],
        output=[*OUTPUTS, *INPUTS],
    )


@pytest.fixture(scope="module")
def result() -> np.ndarray:
    return simulate(2)


def test_case_files_are_well_formed() -> None:
    assert IN_CSV.stat().st_size < 100_000
    assert IN_CSV.read_text().splitlines()[0] == "time," + ",".join(INPUTS)
    table = read_csv(IN_CSV)
    opt = read_opt()
    assert opt == {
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
    for name in INPUTS:
        assert np.all(np.isfinite(table[name]))
    assert np.all((table["u4"] > P.u_min) & (table["u4"] < P.u_max))

    def at(name: str, time: float) -> float:
        return float(input_rule(table, time)[INPUTS.index(name)])

    for time, a1 in [(0, 0.5), (3.98, 0.5), (4, 0), (20, 2), (25, 0), (40, -2.5), (44, 0)]:
        assert at("a1_cmd", time) == a1, time
    for time, f in [(0, 0.015), (9.98, 0.015), (10, 0.025), (45, 0.035), (75, 0.02), (99, 0.02)]:
        assert at("f_roll", time) == f, time
    assert at("g_dtheta", 69.98) == 0.0
    for time in (70.1, 85.0, 99.9):
        assert at("g_dtheta", time) == pytest.approx(2.5 * math.sin(0.5 * time), abs=1e-10)


def test_inputs_reach_the_fmu_as_documented(result: np.ndarray) -> None:
    """The inputs recorded after the step ending at t_(k+1) are the rule's value at t_k."""
    table = read_csv(IN_CSV)
    times = result["time"]
    assert len(times) == 5001
    np.testing.assert_allclose(times, np.arange(5001) * 0.02, rtol=0, atol=1e-12)
    applied = np.array([result[name] for name in INPUTS])
    expected = np.array([input_rule(table, 0.0)] + [input_rule(table, t) for t in times[:-1]]).T
    np.testing.assert_array_equal(applied, expected)


def test_scenario_is_the_intended_one(result: np.ndarray) -> None:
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


def test_fmi3_gives_the_same_result(result: np.ndarray) -> None:
    other = simulate(3)
    for name in OUTPUTS:
        np.testing.assert_array_equal(other[name], result[name])


def compare_with_reference(result: np.ndarray, reference: np.ndarray) -> list[str]:
    """Assert the FMU result matches a reference table at the reference's times (the
    reference may hold every n-th row); return the compared columns."""
    rows = np.searchsorted(result["time"], reference["time"] - 1e-9)
    assert len(reference) >= 2 and np.all(rows < len(result))
    np.testing.assert_allclose(result["time"][rows], reference["time"], rtol=0, atol=1e-9)
    compared = []
    for name in reference.dtype.names:
        if name == "time" or name not in OUTPUTS:
            continue
        kind = "headway" if name == "headway" else name[0]
        np.testing.assert_allclose(
            result[name][rows], reference[name], rtol=0, atol=TOLERANCES[kind], err_msg=name
        )
        compared.append(name)
    assert {f"p{i}" for i in range(1, 6)} | {f"v{i}" for i in range(1, 6)} <= set(compared)
    return compared


def test_comparison_detects_a_deviation(result: np.ndarray) -> None:
    """The comparator itself: a copy passes, a 1e-5 m error in one position fails."""
    names = ["time", *OUTPUTS]
    reference = np.array(
        list(zip(*(result[n] for n in names), strict=True)),
        dtype=[(n, np.float64) for n in names],
    )
    assert len(compare_with_reference(result, reference)) == len(OUTPUTS)
    reference["p3"][2500] += 1e-5
    with pytest.raises(AssertionError, match="p3"):
        compare_with_reference(result, reference)


def test_matches_the_independent_reference(result: np.ndarray) -> None:
    """The committed reference (independent SciPy model), every 0.5 s over 100 s."""
    reference = read_csv(REF_CSV)
    assert len(reference) == 201
    compare_with_reference(result, reference)


def test_reference_file_is_what_the_reference_model_gives() -> None:
    """The committed CCCPlant_ref.csv is reproducible from the independent model."""
    committed = read_csv(REF_CSV)
    fresh = reference_table()
    assert fresh.shape == (len(committed), len(committed.dtype.names))
    for j, name in enumerate(committed.dtype.names):
        np.testing.assert_allclose(
            fresh[:, j], committed[name], rtol=1e-13, atol=1e-12, err_msg=name
        )
