"""The built-in problems' compiled constraint assembly against the reference.

The reference: ``problem.model``, ``model_error``, ``problem.features``, ``Barrier.row`` (with
the barrier's margin) and ``ControlLyapunovFunction.row`` (with the CLF smoothing), the Python
path of lbsc_fmi/control/lbsc.py. The kernels (lbsc_fmi/problems/{ccc,acc}/_ckernel.c) follow
the same arithmetic; the issue's tolerance is 1e-12 relative (plus a tiny absolute part for
values near 0). States are drawn in and outside every branch: the human driver's
optimal-velocity ramp and its ends (exactly at B_st and B_go too), the force saturation, v4
within the CLF smoothing band of v_d. Also: ``model_errors`` (the record's vectorized pass)
against the per-row ``model_error``, and the parameter checks.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lbsc_fmi.binding import load_problem
from lbsc_fmi.control.affine import ControlAffineProblem
from lbsc_fmi.control.constraints import ErrorBound
from lbsc_fmi.control.kernel import StepKernel, load_extension, step_kernel_of
from lbsc_fmi.control.problem import model_error, model_errors
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.problems.acc.plant import ACC_OUTPUTS
from lbsc_fmi.problems.ccc.plant import OUTPUTS

pytestmark = pytest.mark.numerics

REL, ABS = 1e-12, 1e-12
CI = {name: OUTPUTS.index(name) for name in OUTPUTS}
AI = {name: ACC_OUTPUTS.index(name) for name in ACC_OUTPUTS}


def _design_parameters(problem: Any, scenario: Any) -> tuple[float, list[float], float]:
    """c_delta, margins (one per barrier) and smoothing as the lbsc controller takes them."""
    design = scenario.design
    margins = dict(design.barrier_margins)
    return (
        design.gp.c_delta,
        [float(margins.get(b.name, 0.0)) for b in problem.barriers],
        float(design.clf_smoothing or 0.0),
    )


@pytest.fixture(scope="module")
def ccc() -> tuple[Any, Any]:
    binding = load_problem("ccc")
    scenario = binding.load_scenario()
    return binding.control_problem(scenario), scenario


@pytest.fixture(scope="module")
def ccc_drag(ccc: tuple[Any, Any]) -> Any:
    """The paper's scenario with nonzero believed resistances and a car length, so every
    term of the human-driver law and the resistance is exercised."""
    _, scenario = ccc
    nominal = dataclasses.replace(scenario.nominal, f0=120.0, f1=9.5, f2=0.45)
    plant = dataclasses.replace(scenario.plant, car_length=4.5)
    return load_problem("ccc").control_problem(
        dataclasses.replace(scenario, nominal=nominal, plant=plant)
    )


@pytest.fixture(scope="module")
def acc() -> tuple[Any, Any]:
    binding = load_problem("acc")
    scenario = binding.load_scenario()
    return binding.control_problem(scenario), scenario


def _reference(
    problem: Any, y: np.ndarray, bound: ErrorBound, margins: list[float], smoothing: float
) -> tuple[list[float], list[float], list[float]]:
    model, x = problem.model(y), problem.state(y)
    rows = [b.row(x, model, bound, m) for b, m in zip(problem.barriers, margins, strict=True)]
    rows.append(problem.clf.row(x, model, bound, smoothing))
    return [r.A[0] for r in rows], [r.b for r in rows], [r.value for r in rows]


def _check_rows(
    problem: Any,
    y: np.ndarray,
    mu: list[float],
    sigma: list[float],
    params: tuple[float, list[float], float],
) -> None:
    c_delta, margins, smoothing = params
    kernel = problem.step_kernel(c_delta, margins, smoothing)
    assert kernel is not None
    kernel.at(y)
    A, b, values = kernel.rows(mu, sigma)
    ref_A, ref_b, ref_values = _reference(
        problem, y, ErrorBound(mu, sigma, c_delta), margins, smoothing
    )
    assert len(A) == len(b) == len(values) == len(problem.barriers) + 1
    assert list(A) == pytest.approx(ref_A, rel=REL, abs=ABS)
    assert list(b) == pytest.approx(ref_b, rel=REL, abs=ABS)
    assert list(values) == pytest.approx(ref_values, rel=REL, abs=ABS)


def _check_learning(problem: Any, y: np.ndarray, t: float, u: float) -> None:
    kernel = problem.step_kernel(0.0, [0.0] * len(problem.barriers), 0.0)
    kernel.at(y)
    errors, features = kernel.learning_data(t, u)
    ref = model_error(problem, problem.model(y), y, np.array([u]))
    assert list(errors) == pytest.approx(ref.tolist(), rel=REL, abs=ABS)
    assert [list(f) for f in features] == [f.tolist() for f in problem.features(t, y)]
    # u_applied as the controller holds it (an (m,) array) gives the same
    assert kernel.learning_data(t, np.array([u])) == (errors, features)


# -- CCC ---------------------------------------------------------------------------------


def _ccc_y(
    problem: Any, gap: float, p3: float, v2: float, v3: float, dv4: float, rest: list[float]
) -> np.ndarray:
    """Outputs with the given headway gap of car 3 to car 2, speeds and v4 = v_d + dv4."""
    y = np.array(rest[: len(OUTPUTS)], dtype=float)
    length = problem._ov[4]
    y[CI["p3"]], y[CI["p2"]] = p3, p3 + length + gap
    y[CI["v2"]], y[CI["v3"]] = v2, v3
    y[CI["v4"]] = problem.desired_velocity + dv4
    return y


_gap = st.one_of(st.floats(0.0, 130.0), st.sampled_from([0.0, 25.0, 100.0, 24.999, 100.001]))
_dv4 = st.one_of(st.floats(-0.5, 0.5), st.floats(-25.0, 25.0), st.just(0.0))
_rest = st.lists(st.floats(-200.0, 200.0), min_size=len(OUTPUTS), max_size=len(OUTPUTS))
_mu = st.floats(-5.0, 5.0)
_sigma = st.floats(0.0, 5.0)


@settings(max_examples=300, deadline=None)
@given(
    _gap,
    st.integers(-500, 500),
    st.floats(0.0, 40.0),
    st.floats(0.0, 40.0),
    _dv4,
    _rest,
    st.lists(_mu, min_size=2, max_size=2),
    st.lists(_sigma, min_size=2, max_size=2),
)
def test_ccc_rows_match_the_reference(
    ccc: tuple[Any, Any], ccc_drag: Any, gap: float, p3: int, v2: float, v3: float,
    dv4: float, rest: list[float], mu: list[float], sigma: list[float],
) -> None:  # fmt: skip
    problem, scenario = ccc
    params = _design_parameters(problem, scenario)
    assert params[1] == [0.0, 6.4] and params[2] == 0.2  # the paper design's margin, smoothing
    for p in (problem, ccc_drag):
        y = _ccc_y(p, gap, float(p3), v2, v3, dv4, rest)
        _check_rows(p, y, mu, sigma, params)  # learning (LBSC)
        _check_rows(p, y, [0.0, 0.0], [0.0, 0.0], (0.0, [0.0, 0.0], 0.0))  # CBF-CLF-QP
        _check_learning(p, y, float(p3) / 7.0, 300.0 * v2 - 4000.0)


@pytest.mark.parametrize("gap", [10.0, 25.0, 60.0, 100.0, 120.0])
@pytest.mark.parametrize("dv", [0.0, 1.0, -1.0, 8.0, -8.0])  # v2 - v3: 8 m/s saturates
def test_ccc_model_in_every_branch(ccc_drag: Any, gap: float, dv: float) -> None:
    problem = ccc_drag
    y = _ccc_y(problem, gap, 40.0, 20.0 + dv, 20.0, 0.1, [1.5] * len(OUTPUTS))
    model = problem.model(y)
    kernel = problem.step_kernel(3.0, [0.0, 6.4], 0.2)
    kernel.at(y)
    f, g, B, jac = kernel.model_parts()
    assert list(f) == pytest.approx(model.f.tolist(), rel=REL, abs=ABS)
    assert [list(r) for r in g] == model.g.tolist()
    assert [list(r) for r in B] == model.B.tolist()
    np.testing.assert_allclose(np.array(jac), model.f_jacobian, rtol=REL, atol=ABS)
    # the closed form of the ramp's slope term: -k_b s inside (unsaturated), 0 outside
    raw_in_ramp = 25.0 < gap < 100.0 and abs(dv) < 8.0
    expected = -problem._kb * problem._ov[3] if raw_in_ramp else 0.0
    assert jac[1][0] == pytest.approx(expected, rel=REL)
    _check_rows(problem, y, [0.3, -0.2], [0.5, 0.1], (3.0, [0.0, 6.4], 0.2))


# -- ACC ---------------------------------------------------------------------------------


def _acc_y(v: float, z: float, z_dot: float, rest: list[float]) -> np.ndarray:
    y = np.array(rest[: len(ACC_OUTPUTS)], dtype=float)
    y[AI["v"]], y[AI["z"]], y[AI["z_dot"]] = v, z, z_dot
    return y


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(st.floats(-0.4, 0.4), st.floats(-24.0, 20.0)),
    st.floats(0.0, 150.0),
    st.floats(-20.0, 20.0),
    st.lists(st.floats(-200.0, 200.0), min_size=6, max_size=6),
    _mu,
    _sigma,
    st.floats(0.0, 2.0),
    st.floats(0.0, 1.0),
)
def test_acc_rows_match_the_reference(
    acc: tuple[Any, Any], dv: float, z: float, z_dot: float, rest: list[float], mu: float,
    sigma: float, margin: float, smoothing: float,
) -> None:  # fmt: skip
    problem, scenario = acc
    y = _acc_y(problem.desired_speed + dv, z, z_dot, rest)
    params = _design_parameters(problem, scenario)
    _check_rows(problem, y, [mu], [sigma], params)  # the scenario's design (lbsc)
    _check_rows(problem, y, [mu], [sigma], (params[0], [margin], smoothing))  # margin, band
    _check_rows(problem, y, [0.0], [0.0], (0.0, [0.0], 0.0))  # CBF-CLF-QP
    _check_learning(problem, y, z / 3.0, 2000.0 * z_dot)


def test_acc_model_parts(acc: tuple[Any, Any]) -> None:
    problem, _ = acc
    y = _acc_y(21.0, 40.0, -3.0, [1.0, 2.0, 3.0, 0.4, 5.0, 6.0])
    model = problem.model(y)
    kernel = problem.step_kernel(3.0, [0.0], 0.0)
    kernel.at(y)
    f, g, B, jac = kernel.model_parts()
    assert list(f) == pytest.approx(model.f.tolist(), rel=REL, abs=ABS)
    assert [list(r) for r in g] == model.g.tolist()
    assert [list(r) for r in B] == model.B.tolist()
    np.testing.assert_allclose(np.array(jac), model.f_jacobian, rtol=REL, atol=ABS)
    # closed form: the lead's bounded acceleration makes the barrier row stricter by
    # |dh/dv0| a_max = |v0 - v| / (c_d g) a_max
    _, b, _ = kernel.rows([0.0], [0.0])
    problem_bound = float(problem.disturbance_bound[0])
    problem.disturbance_bound[0] = 0.0
    try:
        no_lead = problem.step_kernel(3.0, [0.0], 0.0)
    finally:
        problem.disturbance_bound[0] = problem_bound
    no_lead.at(y)
    _, b0, _ = no_lead.rows([0.0], [0.0])
    assert b[0] - b0[0] == pytest.approx(3.0 / problem.brake * problem_bound, rel=1e-12)
    assert b[1] == b0[1]  # the CLF does not depend on v0


# -- inputs the kernels take -------------------------------------------------------------


def test_kernel_inputs(acc: tuple[Any, Any]) -> None:
    problem, _ = acc
    kernel: StepKernel = problem.step_kernel(3.0, [0.0], 0.0)
    with pytest.raises(RuntimeError, match="at"):
        kernel.rows([0.0], [0.0])
    y = _acc_y(21.0, 40.0, -3.0, [1.0, 2.0, 3.0, 0.4, 5.0, 6.0])
    kernel.at(y)
    expected = kernel.rows([0.1], [0.2])
    wide = np.zeros(12)
    wide[::2] = y
    for same in (y.tolist(), wide[::2], tuple(y)):  # a list, a strided view, a tuple
        kernel.at(same)
        assert kernel.rows((0.1,), np.array([0.2])) == expected
    with pytest.raises(ValueError, match="y: expected 6 values"):
        kernel.at(np.zeros(5))
    with pytest.raises(TypeError, match="float64"):
        kernel.at(np.zeros(6, dtype=np.float32))
    with pytest.raises(ValueError, match="mu: expected 1 values"):
        kernel.rows([0.0, 0.0], [0.0])


# -- parameter checks --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("c_delta", "margins", "smoothing", "match"),
    [
        (-1.0, [0.0, 0.0], 0.0, "c_delta"),
        (math.nan, [0.0, 0.0], 0.0, "c_delta"),
        (3.0, [0.0], 0.0, "margins: expected 2"),
        (3.0, [0.0, -0.1], 0.0, r"margins\[h2\]"),
        (3.0, [0.0, math.inf], 0.0, r"margins\[h2\]"),
        (3.0, "ab", 0.0, "margins"),
        (3.0, [0.0, 0.0], -0.2, "smoothing"),
        (3.0, [0.0, 0.0], math.inf, "smoothing"),
        (True, [0.0, 0.0], 0.0, "c_delta"),
    ],
)
def test_bad_kernel_parameters(
    ccc: tuple[Any, Any], c_delta: Any, margins: Any, smoothing: Any, match: str
) -> None:
    problem, _ = ccc
    with pytest.raises(ConfigError, match=match):
        problem.step_kernel(c_delta, margins, smoothing)


def test_bad_problem_parameters(ccc: tuple[Any, Any], acc: tuple[Any, Any]) -> None:
    _, scenario = ccc
    broken: Any = load_problem("ccc").control_problem(scenario)
    broken.mass = math.nan
    with pytest.raises(ConfigError, match="step_kernel: mass: must be finite and > 0"):
        broken.step_kernel(3.0, [0.0, 0.0], 0.0)
    broken = load_problem("acc").control_problem(acc[1])
    broken.brake = 0.0
    with pytest.raises(ConfigError, match="step_kernel: brake"):
        broken.step_kernel(3.0, [0.0], 0.0)
    with pytest.raises(ConfigError, match=r"margins: expected 1 \(one per barrier \['h'\]\)"):
        acc[0].step_kernel(3.0, [0.0, 0.0], 0.0)


def test_the_c_types_check_their_own_input(ccc: tuple[Any, Any]) -> None:
    module = importlib.import_module("lbsc_fmi.problems.ccc._ckernel")
    with pytest.raises(TypeError):
        module.CccKernel(mass=1.0)  # every parameter is required
    problem, _ = ccc
    kernel = problem.step_kernel(3.0, [0.0, 0.0], 0.0)
    assert type(kernel).__name__ == "CccKernel"


def test_no_kernel_when_the_extension_is_not_built(
    ccc: tuple[Any, Any], acc: tuple[Any, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert load_extension("lbsc_fmi.problems.ccc._no_such_module") is None
    monkeypatch.setattr("lbsc_fmi.control.kernel.load_extension", lambda name: None)
    assert ccc[0].step_kernel(3.0, [0.0, 6.4], 0.2) is None
    assert acc[0].step_kernel(3.0, [0.0], 0.0) is None
    with pytest.raises(ConfigError, match="c_delta"):  # checked all the same
        ccc[0].step_kernel(-3.0, [0.0, 6.4], 0.2)


def test_a_generic_problem_has_no_kernel() -> None:
    assert ControlAffineProblem().step_kernel(3.0, [], 0.0) is None
    assert step_kernel_of(object(), 3.0, [], 0.0) is None


# -- model_errors: the record's vectorized pass -------------------------------------------


class _RowsOnly:
    """A problem without model_error_batch: model_errors loops over model_error."""

    def __init__(self, problem: Any) -> None:
        self._problem = problem

    def __getattr__(self, name: str) -> Any:
        if name == "model_error_batch":
            raise AttributeError(name)
        return getattr(self._problem, name)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40))
def test_model_errors_match_model_error(
    ccc: tuple[Any, Any], ccc_drag: Any, acc: tuple[Any, Any], seed: int, n: int
) -> None:
    rng = np.random.default_rng(seed)
    for problem, n_y in ((ccc[0], len(OUTPUTS)), (ccc_drag, len(OUTPUTS)), (acc[0], 6)):
        Y = rng.uniform(-60.0, 60.0, size=(n, n_y))
        if n_y == len(OUTPUTS):  # headways over every branch of the human-driver law
            Y[:, CI["p2"]] = Y[:, CI["p3"]] + rng.uniform(0.0, 130.0, size=n)
        U = rng.uniform(-5000.0, 5000.0, size=(n, 1))
        rows = np.array(
            [model_error(problem, problem.model(y), y, u) for y, u in zip(Y, U, strict=True)]
        )
        batch = model_errors(problem, Y, U)
        assert batch.shape == (n, len(problem.channel_names))
        np.testing.assert_allclose(batch, rows, rtol=REL, atol=ABS)
        np.testing.assert_allclose(model_errors(_RowsOnly(problem), Y, U), rows, rtol=0, atol=0)


def test_model_errors_closed_form(ccc: tuple[Any, Any]) -> None:
    problem, _ = ccc
    Y = np.full((3, len(OUTPUTS)), 10.0)
    Y[:, CI["a4"]] = [0.5, -1.0, 2.0]
    U = np.array([[1650.0], [0.0], [-3300.0]])
    # car4: a4 - (u / M - f_roll g) with the paper's nominal (no drag terms)
    expected = np.array([0.5, -1.0, 2.0]) - U[:, 0] / problem.mass + problem._rolling
    np.testing.assert_allclose(model_errors(problem, Y, U)[:, 0], expected, rtol=1e-14)


def test_model_errors_bad_shapes(ccc: tuple[Any, Any]) -> None:
    problem, _ = ccc
    with pytest.raises(ConfigError, match="Y: expected an"):
        model_errors(problem, np.zeros(21), np.zeros((1, 1)))
    with pytest.raises(ConfigError, match="U: expected an"):
        model_errors(problem, np.zeros((2, 21)), np.zeros((3, 1)))
