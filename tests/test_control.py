"""The control library on its own: constraint rows against closed forms, the CCC instance's
two implementations of the human law, and LBSC on a problem that is not the platoon."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbsc_fmi import ConfigError
from lbsc_fmi.control.constraints import AffineModel, Barrier, ControlLyapunovFunction, ErrorBound
from lbsc_fmi.control.lbsc import LbscController
from lbsc_fmi.control.problem import model_error
from lbsc_fmi.problems.ccc import CccProblem, paper_scenario
from lbsc_fmi.problems.ccc.plant import OUTPUTS
from lbsc_fmi.scenario import GpDesign

PAPER = paper_scenario()


# -- rows against closed forms -----------------------------------------------------------------


def _double_integrator(v: float, mass: float = 2.0, drag: float = 0.3) -> AffineModel:
    """x = (p, v): p' = v, v' = -drag v + u/mass + d."""
    f = np.array([v, -drag * v])
    jac = np.array([[0.0, 1.0], [0.0, -drag]])
    return AffineModel.from_parts(f, np.array([[0.0], [1.0 / mass]]), np.array([[0.0], [1.0]]), jac)


def test_relative_degree_two_barrier_row_closed_form():
    # h = 10 - p: h' = -v, h'' = drag v - u/m - d; psi = h' + a1 h; psi' + a2 psi >= 0
    a1, a2, m, drag = 0.7, 3.0, 2.0, 0.3
    p, v, mu, sigma, c = 4.0, 1.5, 0.2, 0.05, 3.0
    barrier = Barrier(
        "wall",
        lambda x: 10.0 - x[0],
        lambda x: np.array([-1.0, 0.0]),
        relative_degree=2,
        alpha1=a1,
        alpha2=a2,
    )
    row = barrier.row(
        np.array([p, v]), _double_integrator(v, m, drag), ErrorBound([mu], [sigma], c)
    )
    h, dh = 10.0 - p, -v
    # worst case of -d over [mu - c sigma, mu + c sigma] is -(mu + c sigma)
    lhs_drift = drag * v - (mu + c * sigma) + (a1 + a2) * dh + a1 * a2 * h
    # constraint lhs_drift - u/m >= 0  <=>  (1/m) u - lhs_drift <= 0
    assert (
        pytest.approx([1.0 / m]) == row.A and row.b == pytest.approx(-lhs_drift) and row.value == h
    )


def test_relative_degree_one_barrier_and_clf_rows_closed_form():
    m, drag, v, mu, sigma, c = 2.0, 0.3, 1.5, -0.1, 0.2, 2.0
    model = _double_integrator(v, m, drag)
    bound = ErrorBound([mu], [sigma], c)
    # h = 3 - v (speed limit): h' = drag v - u/m - d >= -alpha h
    speed = Barrier("speed", lambda x: 3.0 - x[1], lambda x: np.array([0.0, -1.0]), alpha1=4.0)
    row = speed.row(np.array([0.0, v]), model, bound)
    assert pytest.approx([1.0 / m]) == row.A
    assert row.b == pytest.approx(-(drag * v - (mu + c * sigma) + 4.0 * (3.0 - v)))
    # V = 1/2 (v - 2)^2: V' = (v - 2)(-drag v + u/m + d) <= -rate V + eta
    e = v - 2.0
    clf = ControlLyapunovFunction(
        "V", lambda x: 0.5 * (x[1] - 2.0) ** 2, lambda x: np.array([0.0, x[1] - 2.0]), rate=0.6
    )
    row = clf.row(np.array([0.0, v]), model, bound)
    assert pytest.approx([e / m]) == row.A
    assert row.b == pytest.approx(e * (-drag * v) + e * mu + c * abs(e) * sigma + 0.6 * 0.5 * e * e)


def test_relative_degree_is_checked():
    model = _double_integrator(1.0)
    wrong = Barrier(
        "speed", lambda x: 3.0 - x[1], lambda x: np.array([0.0, -1.0]), relative_degree=2
    )
    with pytest.raises(
        ConfigError, match=r"declared relative degree 2 but grad h \. g or grad h \. B"
    ):
        wrong.check_relative_degree(np.array([0.0, 1.0]), model)
    with pytest.raises(ConfigError, match="relative_degree: must be 1 or 2"):
        Barrier("x", lambda x: 0.0, lambda x: x, relative_degree=3)
    with pytest.raises(ConfigError, match="alpha2: class-K gain must be finite and > 0"):
        Barrier("x", lambda x: 0.0, lambda x: x, alpha2=-1.0)
    with pytest.raises(ConfigError, match="rate: ES-CLF decay rate"):
        ControlLyapunovFunction("V", lambda x: 0.0, lambda x: x, rate=0.0)


# -- the CCC instance ----------------------------------------------------------------------


def _random_outputs(rng: np.random.Generator) -> np.ndarray:
    y = np.zeros(len(OUTPUTS))
    positions = np.cumsum(rng.uniform(10.0, 120.0, 5))[::-1]
    y[:5] = positions
    y[5:10] = rng.uniform(0.0, 35.0, 5)
    y[10:15] = rng.uniform(-3.0, 3.0, 5)
    return y


def test_scalar_model_equals_the_batch_law():
    """model() (scalar fast path) and the vectorized law used by rollouts agree, kinks included."""
    problem = CccProblem(PAPER)
    rng = np.random.default_rng(4)
    for _ in range(500):
        y = _random_outputs(rng)
        f = problem.model(y).f
        i = {n: OUTPUTS.index(n) for n in OUTPUTS}
        batch = problem._human_acceleration(
            np.array([y[i["p2"]]]),
            np.array([y[i["v2"]]]),
            np.array([y[i["p3"]]]),
            np.array([y[i["v3"]]]),
        )
        assert f[1] == pytest.approx(float(batch[0]), abs=1e-12)


def test_model_jacobian_matches_finite_differences():
    problem = CccProblem(PAPER)
    rng = np.random.default_rng(5)
    idx = [OUTPUTS.index(n) for n in ("p3", "v3", "p4", "v4")]
    checked = 0
    for _ in range(200):
        y = _random_outputs(rng)
        model = problem.model(y)
        for j, k in enumerate(idx):
            step = 1e-6
            yp, ym = y.copy(), y.copy()
            yp[k] += step
            ym[k] -= step
            fd = (problem.model(yp).f - problem.model(ym).f) / (2 * step)
            if np.allclose(fd, model.f_jacobian[:, j], atol=1e-6):
                checked += 1
    assert checked >= 0.97 * 200 * 4  # away from the law's kinks every column agrees


def test_model_error_of_an_exact_nominal_model_is_zero():
    """With the nominal model set to the truth, the measured error is zero."""
    p = PAPER.plant
    truth = PAPER.replace(
        nominal=PAPER.nominal.__class__(
            f_roll=0.015, f0=p.f0, f1=p.f1, f2=p.f2, k_b=p.k_b, k_p=p.k_p
        )
    )
    problem = CccProblem(truth)
    from lbsc_fmi.problems.ccc.reference import plant_outputs

    rng = np.random.default_rng(2)
    for _ in range(50):
        y = _random_outputs(rng)
        state = np.concatenate([y[:5], y[5:10]])
        u4 = rng.uniform(-3000, 3000)
        y = plant_outputs(p, state, np.array([u4, 0.0, 0.015, 0.0]))
        err = model_error(problem, problem.model(y), y, np.array([u4]))
        assert np.max(np.abs(err)) < 1e-12


# -- LBSC is not specific to the platoon --------------------------------------------------------


class Cart:
    """A cart on a rail with an unknown constant push d = 0.4 m/s2 (a ControlProblem)."""

    input_names = ("u",)
    channel_names = ("push",)

    def __init__(self) -> None:
        self.mass = 5.0
        self.u_min, self.u_max = np.array([-20.0]), np.array([20.0])
        self.H = np.array([[1.0 / self.mass**2]])
        self.error_map = np.array([[0.0, 1.0]])
        self.barriers = (
            Barrier(
                "wall",
                lambda x: 10.0 - x[..., 0],
                lambda x: np.array([-1.0, 0.0]),
                relative_degree=2,
                alpha1=1.0,
                alpha2=4.0,
            ),
        )
        self.clf = ControlLyapunovFunction(
            "V",
            lambda x: 0.5 * (x[..., 1] - 1.5) ** 2,
            lambda x: np.array([0.0, x[1] - 1.5]),
            rate=1.0,
        )

    def state(self, y):
        return y[:2]

    def model(self, y):
        return AffineModel.from_parts(
            np.array([y[1], 0.0]),
            np.array([[0.0], [1.0 / self.mass]]),
            np.array([[0.0], [1.0]]),
            np.array([[0.0, 1.0], [0.0, 0.0]]),
        )

    def features(self, t, y):
        return [np.array([t, y[1]])]

    def measured_derivative(self, y):
        return np.array([y[1], y[2]])


def test_lbsc_on_another_problem_keeps_its_barrier_and_learns_the_push():
    cart = Cart()
    controller = LbscController(gp=GpDesign(window=30)).start(cart)
    dt, x, a = 0.02, np.array([0.0, 0.0]), 0.0
    positions, mus = [], []
    for k in range(1000):
        decision = controller.step(k * dt, np.array([x[0], x[1], a]))
        u = float(decision.u[0])
        a = u / cart.mass + 0.4
        x = x + dt * np.array([x[1] + 0.5 * dt * a, a])
        positions.append(x[0])
        mus.append(decision.mu[0])
    assert max(positions) <= 10.0 + 1e-3  # the CLF wants 1.5 m/s forever; the wall wins
    assert positions[-1] > 9.0
    assert np.median(mus[200:]) == pytest.approx(0.4, abs=0.01)


def test_lbsc_rejects_bad_weights():
    with pytest.raises(ConfigError, match="K_eps: slack weight must be finite and > 0"):
        LbscController(K_eps=-1.0).start(Cart())
    assert math.isfinite(LbscController(K_eps=1.0, K_eta=1.0).start(Cart()).K_eps)


def test_gp_update_predict_equals_update_then_predict():
    from lbsc_fmi.control.gp import SlidingWindowGP

    rng = np.random.default_rng(0)
    a = SlidingWindowGP(2, window=30, noise_variance=1e-3, refit_every=7).reset()
    b = SlidingWindowGP(2, window=30, noise_variance=1e-3, refit_every=7).reset()
    for _ in range(120):
        x = rng.normal(size=2)
        y = float(np.sin(x).sum())
        mean_a, std_a = a.update_predict(x, y)
        b.update(x, y)
        mean_b, std_b = b.predict(x)
        assert mean_a == pytest.approx(mean_b, abs=1e-12) and std_a == pytest.approx(
            std_b, abs=1e-12
        )
    seen = a.n_seen_
    assert all(math.isnan(v) for v in a.update_predict(np.array([np.nan, 0.0]), 1.0))
    assert a.n_seen_ == seen and a.n_rejected_ == 1  # the faulty observation was skipped
