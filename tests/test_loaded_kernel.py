"""LoadedKernel (lbsc_fmi.problems._loaded_kernel): a problem's step kernel compiled at run time
into a shared library exporting ``lbsc_problem_ops_of_library`` (problem_kernel.h's contract),
wrapped by one generic extension type with the built-in wrappers' methods.

The kernel here is a hand-written 1-D toy: x = y[0] (y[1]: the measured x'), f = -x, g = 1, one
learned channel with B = 1 and features (t, x), one barrier h = x - c0 of relative degree 1 and
the CLF V = x^2 / 2; constants (c_delta, smoothing, margin:h, alpha, rate, c0).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from lbsc_fmi.problems._loaded_kernel import SYMBOL, LoadedKernel

CC = shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc)")

PROBLEMS = Path(__file__).resolve().parents[1] / "lbsc_fmi" / "problems"

TOY = r"""
#include <math.h>
#include <stdio.h>
#include "problem_kernel.h"

typedef struct {
    double c_delta, smoothing, margin, alpha, rate, c0;
    double x, dx;
} toy_kernel;

static const int feature_dims[1] = {2};
static const char *const constant_names[6] = {"c_delta", "smoothing", "margin:h",
                                              "alpha", "rate", "c0"};

static int toy_init(void *kernel, const double *c, char *err, size_t err_len) {
    toy_kernel *k = kernel;
    if (!(c[3] > 0.0)) {
        snprintf(err, err_len, "alpha: expected a positive number, got %g", c[3]);
        return 4;
    }
    k->c_delta = c[0], k->smoothing = c[1], k->margin = c[2];
    k->alpha = c[3], k->rate = c[4], k->c0 = c[5];
    return 0;
}

static void toy_at(void *kernel, const double *y) {
    toy_kernel *k = kernel;
    k->x = y[0], k->dx = y[1];
}

static void toy_learning_data(const void *kernel, double t, double u, double *errors,
                              double *features) {
    const toy_kernel *k = kernel;
    errors[0] = k->dx - (-k->x + u);
    features[0] = t, features[1] = k->x;
}

static void toy_rows(const void *kernel, const double *mu, const double *sigma, double *A,
                     double *b, double *values) {
    const toy_kernel *k = kernel;
    double x = k->x, h = x - k->c0, V = 0.5 * x * x;
    A[0] = -1.0;
    b[0] = -(-x + (mu[0] - k->c_delta * sigma[0]) + k->alpha * h);
    values[0] = h;
    A[1] = x;
    b[1] = x * -x + (x * mu[0] + k->c_delta * fabs(x) * sigma[0]) + k->rate * V;
    values[1] = V;
}

static void toy_model_parts(const void *kernel, double *f, double *g, double *B, double *J) {
    const toy_kernel *k = kernel;
    f[0] = -k->x, g[0] = 1.0, B[0] = 1.0, J[0] = -1.0;
}

static const lbsc_problem_ops toy_ops = {
    "toy", sizeof(toy_kernel), 2, 1, 1, 1, feature_dims, 6, constant_names,
    toy_init, toy_at, toy_learning_data, toy_rows, toy_model_parts,
};

const lbsc_problem_ops *lbsc_problem_ops_of_library(void) { return &toy_ops; }
"""

NO_SYMBOL = "int lbsc_something_else(void) { return 0; }\n"

#: (c_delta, smoothing, margin:h, alpha, rate, c0)
CONSTANTS = (2.0, 0.1, 0.05, 3.0, 0.5, 0.25)


def compile_library(folder: Path, name: str, source: str) -> Path:
    c_file = folder / f"{name}.c"
    c_file.write_text(source)
    library = folder / f"lib{name}.so"
    command = [str(CC), "-std=c99", "-O2", "-shared", "-fPIC", "-I", str(PROBLEMS)]
    subprocess.run(
        [*command, str(c_file), "-o", str(library)],
        check=True,
        capture_output=True,
    )
    return library


@pytest.fixture(scope="module")
def toy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compile_library(tmp_path_factory.mktemp("toy"), "toy", TOY)


def expected_rows(
    x: float, mu: float, sigma: float, constants: tuple[float, ...] = CONSTANTS
) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    c_delta, _, _, alpha, rate, c0 = constants
    h, V = x - c0, 0.5 * x * x
    b_h = -(-x + (mu - c_delta * sigma) + alpha * h)
    b_V = x * -x + (x * mu + c_delta * abs(x) * sigma) + rate * V
    return (-1.0, x), (b_h, b_V), (h, V)


def test_attributes_and_constants(toy: Path) -> None:
    k = LoadedKernel(toy, CONSTANTS)
    assert k.name == "toy"
    assert k.constant_names == ("c_delta", "smoothing", "margin:h", "alpha", "rate", "c0")
    assert (k.n_outputs, k.n_state, k.n_channels, k.n_barriers) == (2, 1, 1, 1)
    assert k.constants() == CONSTANTS
    assert LoadedKernel(str(toy), np.array(CONSTANTS)).constants() == CONSTANTS
    with pytest.raises(AttributeError):
        k.n_state = 3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("y", "t", "u", "mu", "sigma"),
    [
        ((0.5, 0.25), 0.0, 0.125, 0.125, 0.25),
        ((-1.5, 2.0), 3.5, -0.75, -0.5, 1.0),
        ((0.3, -0.7), 1.1, 0.9, 0.37, 0.013),
        ((0.0, 0.0), 10.0, 0.0, 0.0, 0.0),
    ],
)
def test_step_methods_give_the_closed_form(
    toy: Path,
    y: tuple[float, float],
    t: float,
    u: float,
    mu: float,
    sigma: float,
) -> None:
    k = LoadedKernel(toy, CONSTANTS)
    x, dx = y
    assert k.at(np.array(y)) is None
    assert k.model_parts() == ((-x,), ((1.0,),), ((1.0,),), ((-1.0,),))
    errors, features = k.learning_data(t, u)
    assert errors == pytest.approx((dx - (-x + u),), abs=1e-15)
    assert features == ((t, x),)
    assert k.learning_data(t, np.array([u])) == (errors, features)
    a, b, values = k.rows([mu], np.array([sigma]))
    a_e, b_e, values_e = expected_rows(x, mu, sigma)
    assert a == a_e
    assert b == pytest.approx(b_e, abs=1e-15)
    assert values == pytest.approx(values_e, abs=1e-15)
    assert len(b) == len(values) == k.n_barriers + 1
    k.at(list(y))  # a sequence as well as a buffer
    assert k.rows((mu,), (sigma,)) == (a, b, values)


def test_dyadic_values_are_exact(toy: Path) -> None:
    k = LoadedKernel(toy, CONSTANTS)
    k.at((0.5, 0.25))
    # x = 0.5, h = 0.25, V = 0.125; b_h = -(-0.5 + (0.125 - 0.5) + 0.75), b_V = -0.25 + 0.3125 + 0.0625
    assert k.rows([0.125], [0.25]) == ((-1.0, 0.5), (0.125, 0.125), (0.25, 0.125))
    assert k.learning_data(2.0, 0.125) == ((0.625,), ((2.0, 0.5),))


def test_wrong_constants_length(toy: Path) -> None:
    with pytest.raises(ValueError, match=r"toy takes 6 constants, got 5"):
        LoadedKernel(toy, CONSTANTS[:5])
    with pytest.raises(TypeError):
        LoadedKernel(toy, 3.0)


def test_init_rejection_gives_its_message(toy: Path) -> None:
    bad = (*CONSTANTS[:3], 0.0, *CONSTANTS[4:])
    with pytest.raises(ValueError, match=r"^alpha: expected a positive number, got 0$"):
        LoadedKernel(toy, bad)


def test_missing_library_names_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "libnowhere.so"
    with pytest.raises(OSError, match=re.escape(str(missing))) as info:
        LoadedKernel(missing, CONSTANTS)
    assert "cannot load" in str(info.value)


def test_library_without_the_symbol_names_it(tmp_path: Path) -> None:
    library = compile_library(tmp_path, "nosymbol", NO_SYMBOL)
    assert SYMBOL == "lbsc_problem_ops_of_library"
    with pytest.raises(OSError, match="lbsc_problem_ops_of_library"):
        LoadedKernel(library, CONSTANTS)


def test_step_methods_need_at_first(toy: Path) -> None:
    k = LoadedKernel(toy, CONSTANTS)
    with pytest.raises(RuntimeError, match=r"at\(y\) first"):
        k.rows([0.0], [0.0])
    with pytest.raises(RuntimeError, match=r"at\(y\) first"):
        k.learning_data(0.0, 0.0)
    with pytest.raises(RuntimeError, match=r"at\(y\) first"):
        k.model_parts()
    with pytest.raises(RuntimeError, match="not initialized"):
        LoadedKernel.__new__(LoadedKernel).at((0.0, 0.0))


def test_bad_step_arguments(toy: Path) -> None:
    k = LoadedKernel(toy, CONSTANTS)
    with pytest.raises(ValueError, match="y: expected 2 values, got 1"):
        k.at([1.0])
    k.at((1.0, 0.0))
    with pytest.raises(ValueError, match="mu: expected 1 values, got 2"):
        k.rows([0.0, 0.0], [0.0])
    with pytest.raises(TypeError, match="2 arguments"):
        k.learning_data(0.0)


def test_two_kernels_of_one_library_are_independent(toy: Path) -> None:
    other_constants = (1.0, 0.1, 0.05, 2.0, 1.0, -1.0)
    first, second = LoadedKernel(toy, CONSTANTS), LoadedKernel(toy, other_constants)
    first.at((0.5, 0.0))
    with pytest.raises(RuntimeError):
        second.rows([0.0], [0.0])
    second.at((-2.0, 1.0))
    assert first.model_parts()[0] == (-0.5,)
    assert second.model_parts()[0] == (2.0,)
    for kernel, x, constants in ((first, 0.5, CONSTANTS), (second, -2.0, other_constants)):
        got = kernel.rows([0.25], [0.5])
        for part, expected in zip(got, expected_rows(x, 0.25, 0.5, constants), strict=True):
            assert part == pytest.approx(expected, abs=1e-15)
    assert first.constants() == CONSTANTS
    assert second.constants() == other_constants
    del first
    second.at((1.0, 0.0))  # the library stays open while a kernel of it lives
    assert second.rows([0.0], [0.0])[2] == (2.0, 0.5)
