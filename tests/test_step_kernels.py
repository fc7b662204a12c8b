"""The built-in problems' compiled constraint assembly against the reference.

The reference: ``problem.model``, ``model_error``, ``problem.features``, ``Barrier.row`` (with
the barrier's margin) and ``ControlLyapunovFunction.row`` (with the CLF smoothing), the Python
path of lbsc_fmi/control/lbsc.py. The kernels (lbsc_fmi/problems/{ccc,acc}/_ckernel.c) follow
the same arithmetic; the issue's tolerance is 1e-12 relative (plus a tiny absolute part for
values near 0). States are drawn in and outside every branch: the human driver's
optimal-velocity ramp and its ends (exactly at B_st and B_go too), the force saturation, v4
within the CLF smoothing band of v_d. Also: ``model_errors`` (the record's vectorized pass)
against the per-row ``model_error``, and the parameter checks. The plain C kernels
(lbsc_fmi/problems/{ccc,acc}/kernel.c, the contract lbsc_fmi/problems/problem_kernel.h) the
types wrap: their flat constant vector (``constants()``, ``CONSTANT_NAMES``), that they compile
without Python, and that, driven from C alone, they give the types' bits.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lbsc_fmi.problems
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


# -- the plain C kernels: the constant vector, Python-free, driven from C ------------------

PROBLEMS_DIR = Path(lbsc_fmi.problems.__file__).parent
CC = shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc)")


def _problem(name: str, ccc: tuple[Any, Any], acc: tuple[Any, Any]) -> Any:
    return {"ccc": ccc, "acc": acc}[name][0]


def _module(name: str) -> Any:
    return importlib.import_module(f"lbsc_fmi.problems.{name}._ckernel")


def _keywords(names: tuple[str, ...], constants: tuple[float, ...]) -> dict[str, Any]:
    """The constructor's keywords from the flat vector: its flattening undone (``margin:h`` ->
    margins, ``drag[1]`` -> drag's item 1, ``indices[p2]`` -> an int of indices, n_outputs)."""
    keywords: dict[str, Any] = {}
    for name, value in zip(names, constants, strict=True):
        if name.startswith("margin:"):
            keywords.setdefault("margins", []).append(value)
        elif name.startswith("indices["):
            assert value == int(value)
            keywords.setdefault("indices", []).append(int(value))
        elif name == "n_outputs":
            assert value == int(value)
            keywords[name] = int(value)
        elif "[" in name:
            base, item = name[:-1].split("[")
            assert int(item) == len(keywords.setdefault(base, []))
            keywords[base].append(value)
        else:
            keywords[name] = value
    tuples = ("drag", "acc_bounds", "optimal_velocity")  # the constructors' tuple keywords
    return {k: tuple(v) if k in tuples else v for k, v in keywords.items()}


@pytest.mark.parametrize("name", ["ccc", "acc"])
def test_the_constant_vector(name: str, ccc: tuple[Any, Any], acc: tuple[Any, Any]) -> None:
    problem, module = _problem(name, ccc, acc), _module(name)
    names = module.CONSTANT_NAMES
    barriers = [b.name for b in problem.barriers]
    kernel = problem.step_kernel(2.5, [0.25 * (i + 1) for i in range(len(barriers))], 0.125)
    constants = kernel.constants()
    assert isinstance(names, tuple) and all(isinstance(n, str) for n in names)
    assert isinstance(constants, tuple) and all(isinstance(c, float) for c in constants)
    assert len(constants) == len(names) == len(set(names))
    # c_delta, smoothing, one margin per barrier, then the problem's own constants
    assert names[: 2 + len(barriers)] == (
        "c_delta",
        "smoothing",
        *(f"margin:{b}" for b in barriers),
    )
    assert constants[: 2 + len(barriers)] == (
        2.5,
        0.125,
        *(0.25 * (i + 1) for i in range(len(barriers))),
    )
    by_name = dict(zip(names, constants, strict=True))
    assert by_name["mass"] == problem.mass and by_name["alpha1"] == problem.barriers[0].alpha1
    n_outputs = len(OUTPUTS if name == "ccc" else ACC_OUTPUTS)
    assert by_name["n_outputs"] == n_outputs
    indices = [int(v) for n, v in by_name.items() if n.startswith("indices[")]
    assert indices == list(importlib.import_module(f"lbsc_fmi.problems.{name}.problem")._KERNEL_IDX)
    # the vector is the constructor's keywords flattened: rebuilt from it, the same vector
    keywords = _keywords(names, constants)
    assert getattr(module, type(kernel).__name__)(**keywords).constants() == constants
    # ... and a keyword changed changes its entry only
    changed = type(kernel)(**{**keywords, "alpha1": keywords["alpha1"] + 0.5}).constants()
    assert [n for n, a, b in zip(names, constants, changed, strict=True) if a != b] == ["alpha1"]
    assert changed[names.index("alpha1")] == keywords["alpha1"] + 0.5
    drag = type(kernel)(**{**keywords, "drag": (1.0, *keywords["drag"][1:])}).constants()
    assert [n for n, a, b in zip(names, constants, drag, strict=True) if a != b] == (
        ["drag[0]"] if keywords["drag"][0] != 1.0 else []
    )
    # every number the kernel is built from is checked, the message naming its keyword
    for position, constant in enumerate(names):
        if constant.startswith("indices[") or constant == "n_outputs":
            continue
        flat = list(constants)
        flat[position] = math.nan
        base = "margins" if constant.startswith("margin:") else constant.split("[")[0]
        with pytest.raises(ValueError, match=rf"^{base}"):
            type(kernel)(**_keywords(names, tuple(flat)))


def _staged(name: str, folder: Path) -> Path:
    """The problem's kernel.c, kernel.h, problem_kernel.h and kernel_checks.h alone in
    ``folder``, as the native controller FMU's build stages them
    (lbsc_fmi/export/native_build.py)."""
    for path in (PROBLEMS_DIR / name / "kernel.c", PROBLEMS_DIR / name / "kernel.h",
                 PROBLEMS_DIR / "problem_kernel.h", PROBLEMS_DIR / "kernel_checks.h"):  # fmt: skip
        shutil.copyfile(path, folder / path.name)
    return folder / "kernel.c"


@needs_cc
@pytest.mark.parametrize("name", ["ccc", "acc"])
def test_the_kernel_compiles_without_python(name: str, tmp_path: Path) -> None:
    # no Python include path, nothing but the three files: the kernel is Python-free C99
    source = _staged(name, tmp_path)
    done = subprocess.run(
        [CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", source.name, "-o", "kernel.o"],
        cwd=tmp_path, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "kernel.o").stat().st_size > 0


_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "kernel.h"
/* records from stdin (constants, n_y, y, mu, sigma, t, u): init's return and message, then
   rows, learning_data and model_parts as hex floats */
int main(void) {
    const lbsc_problem_ops *ops = &OPS;
    int nq = ops->n_channels, nb = ops->n_barriers + 1, n = ops->n_state, i, j, ny;
    printf("%s %d %d %d %d %d\n", ops->name, ops->n_outputs, n, nq, ops->n_barriers,
           ops->n_constants);
    for (j = 0; j < nq; j++) printf("%d%c", ops->feature_dims[j], j + 1 < nq ? ' ' : '\n');
    for (i = 0; i < ops->n_constants; i++) printf("%s\n", ops->constant_names[i]);
    double c[64], y[64], mu[8], sigma[8], t, u, out[256], feats[8 * LBSC_MAX_FEATURES];
    while (scanf("%lf", &c[0]) == 1) {
        for (i = 1; i < ops->n_constants; i++) if (scanf("%lf", &c[i]) != 1) return 2;
        if (scanf("%d", &ny) != 1) return 2;
        for (i = 0; i < ny; i++) if (scanf("%lf", &y[i]) != 1) return 2;
        for (j = 0; j < nq; j++) if (scanf("%lf", &mu[j]) != 1) return 2;
        for (j = 0; j < nq; j++) if (scanf("%lf", &sigma[j]) != 1) return 2;
        if (scanf("%lf %lf", &t, &u) != 2) return 2;
        void *k = calloc(1, ops->size);
        char err[256] = "";
        int rc = ops->init(k, c, err, sizeof err);
        printf("%d %s\n", rc, err);
        if (rc == 0) {
            int m = 0;
            ops->at(k, y);
            ops->rows(k, mu, sigma, out, out + nb, out + 2 * nb);
            m = 3 * nb;
            ops->learning_data(k, t, u, out + m, feats);
            m += nq;
            for (j = 0; j < nq; j++)
                for (i = 0; i < ops->feature_dims[j]; i++) out[m++] = feats[j * LBSC_MAX_FEATURES + i];
            ops->model_parts(k, out + m, out + m + n, out + m + 2 * n, out + m + 2 * n + n * nq);
            m += 2 * n + n * nq + n * n;
            for (i = 0; i < m; i++) printf("%a%c", out[i], i + 1 < m ? ' ' : '\n');
        }
        free(k);
    }
    return 0;
}
"""


def _flat(*parts: Any) -> list[float]:
    out: list[float] = []
    for part in parts:
        if isinstance(part, (tuple, list)):
            out.extend(_flat(*part))
        else:
            out.append(float(part))
    return out


@needs_cc
@pytest.mark.parametrize("name", ["ccc", "acc"])
def test_the_plain_kernel_from_c_gives_the_types_bits(
    name: str, ccc: tuple[Any, Any], acc: tuple[Any, Any], tmp_path: Path
) -> None:
    """The kernel as the native controller runs it (ops only, no Python): its description
    matches the problem, and init with constants() then at, rows, learning_data, model_parts
    give the Python type's results to the bit; init's failure names the constant."""
    problem, module = _problem(name, ccc, acc), _module(name)
    _staged(name, tmp_path)
    (tmp_path / "driver.c").write_text(_DRIVER)
    binary = tmp_path / "driver"
    subprocess.run(
        [CC, "-std=c99", "-Wall", "-Wextra", "-Werror", f"-DOPS=lbsc_{name}_ops",
         "-ffp-contract=off", "-O2", "driver.c", "kernel.c", "-o", str(binary), "-lm"],
        cwd=tmp_path, check=True,
    )  # fmt: skip
    rng = np.random.default_rng(7)
    n_outputs = len(OUTPUTS if name == "ccc" else ACC_OUTPUTS)
    q = len(problem.channel_names)
    kernel = problem.step_kernel(3.0, [0.5] * len(problem.barriers), 0.2)
    constants = kernel.constants()
    records, expected = [], []
    for _ in range(50):
        y = rng.uniform(-40.0, 40.0, n_outputs)
        if name == "ccc":  # over the human-driver law's branches
            y[CI["p2"]] = y[CI["p3"]] + problem._ov[4] + rng.uniform(0.0, 130.0)
        mu, sigma = rng.uniform(-3.0, 3.0, q), rng.uniform(0.0, 3.0, q)
        t, u = float(rng.uniform(0.0, 50.0)), float(rng.uniform(-4000.0, 4000.0))
        kernel.at(y)
        errors, features = kernel.learning_data(t, u)
        expected.append(_flat(kernel.rows(mu, sigma), errors, features, kernel.model_parts()))
        records.append([*constants, n_outputs, *y, *mu, *sigma, t, u])
    bad = list(constants)
    bad[module.CONSTANT_NAMES.index("mass")] = -1.0
    records.append([*bad, n_outputs, *y, *mu, *sigma, t, u])
    stdin = "\n".join(" ".join(v.hex() if isinstance(v, float) else str(v) for v in r)
                      for r in records)  # fmt: skip
    lines = subprocess.run(
        [str(binary)], input=stdin, capture_output=True, text=True, check=True
    ).stdout.splitlines()
    head, dims, names = lines[0].split(), lines[1].split(), tuple(lines[2 : 2 + len(constants)])
    assert head == [name, str(n_outputs), "4", str(q), str(len(problem.barriers)),
                    str(len(constants))]  # fmt: skip
    assert [int(d) for d in dims] == [len(f) for f in problem.features(0.0, y)]
    assert names == module.CONSTANT_NAMES
    body = lines[2 + len(constants) :]
    for i, want in enumerate(expected):
        assert body[2 * i] == "0 "
        assert [float.fromhex(v) for v in body[2 * i + 1].split()] == want  # the same bits
    failed = body[2 * len(expected)].split(" ", 1)
    assert int(failed[0]) == 1 + module.CONSTANT_NAMES.index("mass")
    assert failed[1] == "mass: must be finite and > 0, got -1.0"
