"""Tests of lbsc_fmi.control.gp.SlidingWindowGP against scikit-learn's GaussianProcessRegressor.

The reference for a window (X_w, y_w): GaussianProcessRegressor(ConstantKernel(s2) * RBF(l),
alpha=noise, optimizer=None) fitted to the centred targets y_w - mean(y_w), with the mean added
back to its predictions (our prior mean is the window mean).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C

from lbsc_fmi.bench.gp import benchmark_gp
from lbsc_fmi.control.gp import CompiledWindowGP, SlidingWindowGP
from lbsc_fmi.errors import ConfigError

# Every property below holds for the reference and for the compiled core alike.
GPClass = type[SlidingWindowGP] | type[CompiledWindowGP]
both_cores = pytest.mark.parametrize(
    "GP", [SlidingWindowGP, CompiledWindowGP], ids=["reference", "compiled"]
)

TOL = 1e-9


def sklearn_reference(
    X: np.ndarray, y: np.ndarray, s2: float, ls: np.ndarray, noise: float, Xq: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    ybar = float(y.mean())
    kernel = C(s2, "fixed") * RBF(ls, "fixed")
    gpr = GaussianProcessRegressor(kernel=kernel, alpha=noise, optimizer=None)
    gpr.fit(X, y - ybar)
    mean, std = gpr.predict(Xq, return_std=True)
    return mean + ybar, std


def window_of(X: np.ndarray, y: np.ndarray, i: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    lo = max(0, i + 1 - w)
    return X[lo : i + 1], y[lo : i + 1]


def check_against_sklearn(
    gp: SlidingWindowGP | CompiledWindowGP,
    Xw: np.ndarray,
    yw: np.ndarray,
    Xq: np.ndarray,
    tol: float = TOL,
) -> None:
    s2, ls, noise = gp.signal_variance_, gp.length_scales_, gp.noise_variance_
    ref_m, ref_s = sklearn_reference(Xw, yw, s2, ls, noise, Xq)
    means, stds = gp.predict_batch(Xq)
    np.testing.assert_allclose(means, ref_m, rtol=0, atol=tol)
    np.testing.assert_allclose(stds, ref_s, rtol=0, atol=tol)
    for q in range(Xq.shape[0]):
        m1, s1 = gp.predict(Xq[q])
        assert isinstance(m1, float) and isinstance(s1, float)
        assert abs(m1 - ref_m[q]) <= tol and abs(s1 - ref_s[q]) <= tol


@both_cores
def test_sliding_window_matches_sklearn_over_many_updates(GP: GPClass) -> None:
    """1000 sliding updates of a 30-point window along a random-walk trajectory (nearly
    collinear points, as at 50 Hz): after every 37th, mean and std equal sklearn's."""
    rng = np.random.default_rng(0)
    n, d = 1000, 3
    X = np.cumsum(rng.normal(scale=0.1, size=(n, d)), axis=0)
    y = np.sin(X).sum(axis=1) + 0.05 * rng.normal(size=n)
    gp = GP(d, window=30, signal_variance=1.3, length_scales=[0.7, 1.1, 2.0], noise_variance=1e-2)
    for i in range(n):
        gp.update(X[i], y[i])
        if i % 37 == 36 or i == n - 1:
            Xw, yw = window_of(X, y, i, 30)
            Xq = np.vstack([X[i] + 0.05, X[i] - rng.normal(scale=0.5, size=(4, d))])
            check_against_sklearn(gp, Xw, yw, Xq)
    assert gp.n_obs_ == 30 and gp.n_seen_ == n and gp.n_rejected_ == 0
    assert gp.jitter_ == 0.0


@both_cores
def test_partially_filled_window_matches_sklearn(GP: GPClass) -> None:
    rng = np.random.default_rng(1)
    d = 2
    X = rng.uniform(-2, 2, size=(12, d))
    y = np.cos(X[:, 0]) + X[:, 1] ** 2 / 4
    gp = GP(d, window=12, signal_variance=0.8, length_scales=0.9, noise_variance=3e-3)
    Xq = rng.uniform(-2, 2, size=(6, d))
    # empty window: the prior (mean 0, std sqrt(s2))
    m, s = gp.predict(Xq[0])
    assert m == 0.0 and s == pytest.approx(math.sqrt(0.8), abs=1e-15)
    means, stds = gp.predict_batch(Xq)
    assert np.all(means == 0.0) and np.allclose(stds, math.sqrt(0.8))
    for i in range(12):
        gp.update(X[i], y[i])
        check_against_sklearn(gp, X[: i + 1], y[: i + 1], Xq)


@both_cores
def test_fit_loads_the_last_window_rows(GP: GPClass) -> None:
    rng = np.random.default_rng(2)
    X = rng.normal(size=(50, 2))
    y = rng.normal(size=50)
    X[45, 1] = np.nan  # skipped and counted
    gp = GP(2, window=20).fit(X, y)
    ok = np.isfinite(X).all(axis=1)
    Xw, yw = X[ok][-20:], y[ok][-20:]
    assert gp.n_obs_ == 20 and gp.n_rejected_ == 1
    check_against_sklearn(gp, Xw, yw, rng.normal(size=(5, 2)))
    # and sliding on from a fitted state is consistent with sliding from scratch
    gp.update(X[0], y[0])
    check_against_sklearn(gp, np.vstack([Xw[1:], X[:1]]), np.r_[yw[1:], y[:1]], X[:3])


@st.composite
def windows(draw: st.DrawFn) -> dict:
    d = draw(st.integers(1, 3))
    w = draw(st.integers(1, 30))
    n = draw(st.integers(1, 120))
    seed = draw(st.integers(0, 2**32 - 1))
    return {
        "d": d,
        "w": w,
        "n": n,
        "seed": seed,
        "s2": draw(st.floats(0.1, 10.0)),
        "ls": [draw(st.floats(0.3, 3.0)) for _ in range(d)],
        "noise": draw(st.floats(1e-3, 1.0)),
        "step": draw(st.floats(0.01, 1.0)),
    }


@both_cores
@settings(max_examples=200, deadline=None)
@given(case=windows())
def test_random_windows_match_sklearn(GP: GPClass, case: dict) -> None:
    """Any window size, fill level, number of slides and hyper-parameters (noise >= 1e-3 of
    order-1 data keeps the reference itself accurate to well below 1e-9)."""
    rng = np.random.default_rng(case["seed"])
    d, w, n = case["d"], case["w"], case["n"]
    X = np.cumsum(rng.normal(scale=case["step"], size=(n, d)), axis=0)
    X -= X.mean(axis=0)
    y = np.tanh(X).sum(axis=1) + 0.1 * rng.normal(size=n)
    gp = GP(
        d,
        window=w,
        signal_variance=case["s2"],
        length_scales=case["ls"],
        noise_variance=case["noise"],
    )
    for i in range(n):
        gp.update(X[i], y[i])
    Xw, yw = window_of(X, y, n - 1, w)
    Xq = np.vstack([X[-1], rng.normal(size=(3, d))])
    check_against_sklearn(gp, Xw, yw, Xq)


# --------------------------------------------------------------------- marginal likelihood


def sklearn_lml(X: np.ndarray, y: np.ndarray, theta: np.ndarray) -> tuple[float, np.ndarray]:
    d = X.shape[1]
    kernel = C(1.0) * RBF(np.ones(d)) + WhiteKernel(1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gpr = GaussianProcessRegressor(kernel=kernel, alpha=0.0, optimizer=None).fit(
            X, y - y.mean()
        )
        value, grad = gpr.log_marginal_likelihood(theta, eval_gradient=True)
    return float(value), np.asarray(grad)


@both_cores
@settings(max_examples=200, deadline=None)
@given(
    d=st.integers(1, 3),
    n=st.integers(2, 30),
    seed=st.integers(0, 2**32 - 1),
    log_s2=st.floats(-2.0, 2.0),
    log_noise=st.floats(-6.0, 0.0),
    log_ls=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
)
def test_log_marginal_likelihood_and_gradient_match_sklearn(
    GP: GPClass,
    d: int,
    n: int,
    seed: int,
    log_s2: float,
    log_noise: float,
    log_ls: list[float],
) -> None:
    """theta = log([s2, l_1..l_d, noise]), the same ordering and log-space as sklearn's
    ConstantKernel * RBF + WhiteKernel."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2, 2, size=(n, d))
    y = np.sin(2 * X).sum(axis=1) + 0.1 * rng.normal(size=n)
    gp = GP(d, window=30).fit(X, y)
    theta = np.array([log_s2, *log_ls[:d], log_noise])
    ref_value, ref_grad = sklearn_lml(X, y, theta)
    value, grad = gp.log_marginal_likelihood(theta, eval_gradient=True)
    assert value == pytest.approx(ref_value, rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(grad, ref_grad, rtol=1e-7, atol=1e-7 * (1 + np.abs(ref_grad).max()))
    assert gp.log_marginal_likelihood(theta) == pytest.approx(value, rel=1e-15)


@both_cores
def test_refit_increases_the_likelihood_and_respects_bounds(GP: GPClass) -> None:
    rng = np.random.default_rng(4)
    X = rng.uniform(-3, 3, size=(30, 2))
    y = 2.0 * np.sin(X[:, 0]) + 0.3 * X[:, 1] + 0.05 * rng.normal(size=30)
    bounds = {
        "signal_variance_bounds": (1e-2, 1e2),
        "length_scale_bounds": (0.1, 5.0),
        "noise_variance_bounds": (1e-4, 1.0),
    }
    gp = GP(
        2, window=30, signal_variance=0.05, length_scales=4.0, noise_variance=0.5, **bounds
    ).fit(X, y)
    before = gp.log_marginal_likelihood()
    gp.refit()
    after = gp.log_marginal_likelihood()
    assert after > before + 1.0
    assert gp.n_refits_ == 1
    assert 1e-2 <= gp.signal_variance_ <= 1e2
    assert np.all((gp.length_scales_ >= 0.1) & (gp.length_scales_ <= 5.0))
    assert 1e-4 <= gp.noise_variance_ <= 1.0
    # fits the 20 ms control period once warm: the first L-BFGS-B call of a process loads
    # code lazily (~1 s, a one-off the controller pays before its run: learning.warm_up)
    gp.refit()
    assert gp.last_refit_seconds_ < 0.02
    # predictions now use the new hyper-parameters, exactly
    check_against_sklearn(gp, X, y, rng.uniform(-3, 3, size=(4, 2)))
    # the optimum hits a bound: the refit stays inside it
    tight = GP(2, window=30, noise_variance=0.5, noise_variance_bounds=(0.2, 1.0)).fit(X, y)
    tight.refit()
    assert 0.2 <= tight.noise_variance_ <= 1.0


@both_cores
def test_refit_time_limit_stops_early_and_never_worsens(GP: GPClass) -> None:
    rng = np.random.default_rng(6)
    X = rng.uniform(-3, 3, size=(30, 2))
    y = np.sin(X[:, 0]) + 0.05 * rng.normal(size=30)
    gp = GP(2, window=30, signal_variance=0.05, noise_variance=0.5, refit_time_limit=1e-9).fit(X, y)
    before = gp.log_marginal_likelihood()
    gp.refit()  # stops after its first iteration
    assert gp.log_marginal_likelihood() >= before
    full = GP(2, window=30, signal_variance=0.05, noise_variance=0.5).fit(X, y)
    full.refit()
    assert full.log_marginal_likelihood() >= gp.log_marginal_likelihood()
    with pytest.raises(ConfigError, match="refit_time_limit"):
        GP(2, refit_time_limit=0.0)


@both_cores
def test_automatic_refit_schedule(GP: GPClass) -> None:
    rng = np.random.default_rng(5)
    gp = GP(1, window=30, refit_every=10, refit_min_points=10)
    for i in range(25):
        x = np.array([0.1 * i])
        gp.update(x, math.sin(x[0]) + 0.01 * rng.normal())
    assert gp.n_refits_ == 2  # after observations 10 and 20
    xq = rng.uniform(0, 2.5, size=(3, 1))
    check_against_sklearn(gp, 0.1 * np.arange(25)[:, None], gp.y_[:25], xq)


# --------------------------------------------------------------------- robustness and arguments


@both_cores
def test_non_finite_observations_are_skipped_and_counted(GP: GPClass) -> None:
    gp = GP(2, window=5)
    for i in range(5):
        gp.update([0.1 * i, 0.0], float(i))
    before = gp.predict([0.2, 0.1])
    gp.update([0.3, math.nan], 1.0)
    gp.update([0.3, 0.0], math.inf)
    gp.update(np.array([math.inf, 0.0]), 0.5)
    assert gp.n_rejected_ == 3 and gp.n_seen_ == 5 and gp.n_obs_ == 5
    assert gp.predict([0.2, 0.1]) == before
    assert all(math.isnan(v) for v in gp.predict([math.nan, 0.0]))


@both_cores
def test_duplicate_inputs_with_negligible_noise_use_jitter(GP: GPClass) -> None:
    """30 identical inputs and noise 1e-17 of s2 make K + noise I singular in double
    precision; the factorization falls back to diagonal jitter instead of failing."""
    gp = GP(1, window=30, noise_variance=1e-17, noise_variance_bounds=(1e-18, 1.0))
    for i in range(30):
        gp.update([1.0], 0.5 + 0.001 * i)
    assert gp.n_jittered_ > 0 and gp.jitter_ > 0.0
    m, s = gp.predict([1.0])
    assert math.isfinite(m) and math.isfinite(s)
    assert m == pytest.approx(float(np.mean(0.5 + 0.001 * np.arange(30))), abs=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_features": 0}, "n_features"),
        ({"n_features": 1.5}, "n_features"),
        ({"window": 0}, "window"),
        ({"signal_variance": -1.0}, "signal_variance"),
        ({"signal_variance": math.nan}, "signal_variance"),
        ({"length_scales": [1.0, 2.0, 3.0]}, "length_scales"),
        ({"length_scales": [1.0, -2.0]}, "length_scales"),
        ({"noise_variance": 0.0}, "noise_variance"),
        ({"noise_variance_bounds": (1.0, 0.1)}, "noise_variance_bounds"),
        ({"noise_variance": 10.0, "noise_variance_bounds": (1e-3, 1.0)}, "noise_variance_bounds"),
        ({"length_scale_bounds": "wide"}, "length_scale_bounds"),
        ({"refit_every": -1}, "refit_every"),
        ({"refit_max_iter": 0}, "refit_max_iter"),
        ({"refit_min_points": 1}, "refit_min_points"),
    ],
)
@both_cores
def test_bad_arguments_raise_config_error(GP: GPClass, kwargs: dict, name: str) -> None:
    args = {"n_features": 2}
    args.update(kwargs)
    with pytest.raises(ConfigError, match=name):
        GP(**args)


@both_cores
def test_bad_shapes_raise_config_error(GP: GPClass) -> None:
    gp = GP(2)
    with pytest.raises(ConfigError, match="x"):
        gp.update([1.0, 2.0, 3.0], 0.0)
    with pytest.raises(ConfigError, match="x"):
        gp.predict([1.0])
    with pytest.raises(ConfigError, match="X"):
        gp.predict_batch(np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="theta"):
        gp.log_marginal_likelihood(np.zeros(3))


@both_cores
def test_estimator_conventions_and_benchmark_smoke(GP: GPClass) -> None:
    gp = GP(3, window=10, length_scales=2.0)
    assert not hasattr(gp, "n_obs_")  # the constructor only stores parameters
    assert gp.get_params()["length_scales"] == 2.0
    assert gp.update(np.zeros(3), 1.0) is gp
    assert gp.refit() is gp and gp.reset() is gp
    assert np.allclose(gp.theta_, np.log([1.0, 2.0, 2.0, 2.0, 1e-2]))
    stats = benchmark_gp(200, window=10)
    keys = {"update_predict_median_us", "fused_update_predict_median_us", "refit_median_ms"}
    assert keys <= set(stats)
