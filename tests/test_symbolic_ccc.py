"""The CCC benchmark written symbolically (lbsc_fmi/problems/ccc/symbolic.py) against the
hand-written CccProblem: the same believed model and derivatives in every branch of the
human-driver law, the same decisions on both cores, and its native FMU."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.export.controller import export_controller
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.problems.ccc.plant import OUTPUTS
from lbsc_fmi.problems.ccc.symbolic import symbolic_ccc_problem
from lbsc_fmi.record.schema import RecordSchema

CCC = load_problem("ccc")
SYMBOLIC_CCC = dataclasses.replace(CCC, control_problem=symbolic_ccc_problem)
SCENARIO = CCC.load_scenario()
HAND, DERIVED = CCC.control_problem(SCENARIO), symbolic_ccc_problem(SCENARIO)
OWN = [2, 3, 4, 5]  # the symbolic state (p2, v2, p3, v3, p4, v4) -> the hand-written one's


def _outputs(rng: np.random.Generator, gap: float, relative_speed: float) -> np.ndarray:
    y = initial_outputs(CCC, SCENARIO).copy()
    i = {name: OUTPUTS.index(name) for name in OUTPUTS}
    y[i["p3"]] = rng.uniform(100.0, 400.0)
    y[i["p2"]] = y[i["p3"]] + SCENARIO.plant.car_length + gap
    y[i["p4"]] = y[i["p3"]] - SCENARIO.plant.car_length - rng.uniform(20.0, 60.0)
    y[i["v3"]] = rng.uniform(5.0, 30.0)
    y[i["v2"]] = y[i["v3"]] + relative_speed
    y[i["v4"]] = rng.uniform(5.0, 30.0)
    for name in ("a2", "a3", "a4"):
        y[i[name]] = rng.uniform(-3.0, 3.0)
    return y


# every branch of the human-driver law (B_st 25 m, B_go 100 m): standing, the ramp, full
# speed, and the ramp with the acceleration saturated at either bound; whether car 3's
# acceleration then depends on the gap (the Jacobian's (v3, p3) entry)
BRANCHES = [
    (10.0, 0.0, False),
    (60.0, 0.5, True),
    (60.0, 40.0, False),
    (60.0, -40.0, False),
    (150.0, 0.0, False),
]


@pytest.mark.parametrize(("gap", "relative_speed", "on_ramp"), BRANCHES)
def test_the_symbolic_model_is_the_hand_written_one(
    gap: float, relative_speed: float, on_ramp: bool
) -> None:
    """Drift, input column, learned basis, derived Jacobian, barrier and CLF gradients of the
    symbolic model against CccProblem's closed forms, at random states in one branch."""
    rng = np.random.default_rng(int(gap * 100 + relative_speed))
    for _ in range(20):
        y = _outputs(rng, gap, relative_speed)
        hand = HAND.model(y)
        x = DERIVED.state(y)
        np.testing.assert_array_equal(x[OWN], HAND.state(y))
        derived = DERIVED.model(y)
        np.testing.assert_allclose(derived.f[OWN], hand.f, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(derived.g[OWN], hand.g, rtol=1e-15, atol=0)  # 1/m, 1 ulp
        np.testing.assert_array_equal(derived.B[OWN], hand.B)
        jacobian = DERIVED.f_jacobian(x)[np.ix_(OWN, OWN)]
        np.testing.assert_allclose(jacobian, hand.f_jacobian, rtol=1e-14, atol=1e-15)
        assert (hand.f_jacobian[1, 0] != 0.0) == on_ramp
        for mine, theirs in zip(DERIVED.barriers, HAND.barriers, strict=True):
            np.testing.assert_allclose(mine.h(x), theirs.h(x[OWN]), rtol=1e-14)
            np.testing.assert_allclose(mine.gradient(x)[OWN], theirs.gradient(x[OWN]), atol=0)
        np.testing.assert_allclose(DERIVED.clf.V(x), HAND.clf.V(x[OWN]), rtol=1e-14)
        np.testing.assert_allclose(DERIVED.clf.gradient(x)[OWN], HAND.clf.gradient(x[OWN]), atol=0)
        np.testing.assert_allclose(
            DERIVED.measured_derivative(y)[OWN], HAND.measured_derivative(y), atol=0
        )
        for mine, theirs in zip(DERIVED.features(3.0, y), HAND.features(3.0, y), strict=True):
            np.testing.assert_allclose(mine, theirs, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(DERIVED.measurement_noise, HAND.measurement_noise)


def _decisions(binding: Any, scenario: Any, controller: str, core: str) -> Any:
    run = run_episode(scenario, make_controller(controller, scenario, core=core), problem=binding)
    return run.trajectory


@pytest.mark.parametrize("controller", ["lbsc", "cbf-clf-qp"])
def test_the_symbolic_ccc_decides_as_the_built_in_one_on_the_compiled_core(
    controller: str,
) -> None:
    """The paper scenario, 100 s: the generated kernel's decisions and GP means within 1e-9
    of the hand-written kernel's (measured: equal, bit for bit, for LBSC with its refits)."""
    runs = [_decisions(b, SCENARIO, controller, "compiled") for b in (CCC, SYMBOLIC_CCC)]
    a, b = (np.asarray(r["u4"][: r.n], dtype=float) for r in runs)
    assert len(a) == len(b) == SCENARIO.n_steps and np.ptp(a) > 1000.0
    assert np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a))) < 1e-9
    if controller == "lbsc":
        for channel in ("mu_car4", "mu_car3"):
            np.testing.assert_allclose(runs[0][channel], runs[1][channel], rtol=1e-9, atol=1e-12)


@pytest.mark.numerics
def test_the_symbolic_ccc_decides_as_the_built_in_one_on_the_reference_core() -> None:
    """The reference core evaluates the symbolic model through NumPy (lambdified), in SymPy's
    order of operations: the learning-free CBF-CLF-QP over the paper scenario within 1e-9
    (measured 2.6e-13); LBSC over its first 20 s, before its GP refits carry the last bits'
    difference further, within 1e-9."""
    scenario = SCENARIO.replace(duration=20.0)
    for controller, case in (("cbf-clf-qp", SCENARIO), ("lbsc", scenario)):
        runs = [_decisions(b, case, controller, "reference") for b in (CCC, SYMBOLIC_CCC)]
        a, b = (np.asarray(r["u4"][: r.n], dtype=float) for r in runs)
        assert len(a) == case.n_steps and np.ptp(a) > 1000.0
        assert np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a))) < 1e-9, controller


def test_the_symbolic_ccc_exports_a_native_fmu_that_runs_as_the_master(tmp_path: Path) -> None:
    """Its native controller FMU (the generated kernel in C), stepped Gauss-Seidel with the
    plant FMU, decides as the native master on the symbolic problem, bit for bit, over 10 s
    with GP refits."""
    sys.path.insert(0, str(Path(__file__).parent))
    from test_export_controller import _gauss_seidel

    scenario = SCENARIO.replace(duration=10.0)
    path = export_controller(
        SYMBOLIC_CCC, "lbsc", tmp_path / "c.fmu", scenario=scenario, runtime="native"
    )
    native = run_episode(scenario, make_controller("lbsc", scenario), problem=SYMBOLIC_CCC)
    schema = RecordSchema.of(SYMBOLIC_CCC, SYMBOLIC_CCC.control_problem(scenario))
    expected = native.trajectory.data[: native.trajectory.n, schema.inputs]
    got = _gauss_seidel(SYMBOLIC_CCC, scenario, path, 2)
    assert np.ptp(expected) > 1000.0
    np.testing.assert_array_equal(got, expected)
