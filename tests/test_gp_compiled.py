"""The compiled GP core (CompiledWindowGP, lbsc_fmi.control.gp._cwindow) against the reference
SlidingWindowGP, step by step, and ChannelLearners with both cores on the paper's CCC problem.

Agreement is to rounding: the two compute the same quantities in the same association and
differ in the kernel's exp and log (detmath's vs NumPy's), in summation orders and in the
Cholesky factorization (written out vs LAPACK's dpotrf); the refits are the same L-BFGS-B
algorithm (SciPy's in the reference, its C translation, BLAS replaced, in the compiled core)
on the same log marginal likelihood, so the hyper-parameters agree to rounding too
(THETA_REL). Rounding differences are amplified by the Gram matrix's condition number, so the
1e-10 relative bound is asserted where the reference itself is that accurate (noise/s2 >=
1e-3, the regime of tests/test_gp.py and of the paper episode); on ill-conditioned windows
(noise/s2 down to 1e-8) both are compared with an extended-precision evaluation instead.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from lbsc_fmi._blas import blas_limited
from lbsc_fmi.control.gp import CompiledWindowGP, SlidingWindowGP
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.settings import RunSettings

pytestmark = pytest.mark.numerics

REL = 1e-10
#: Hyper-parameters after the same refits (log-space), both cores: rounding differences of the
#: objective (~1e-15 relative) carried through up to 10 L-BFGS-B iterations that stop before
#: convergence (measured: at most 8e-9 over the CCC episodes below, 3e-12 on random windows).
THETA_REL = 1e-7
#: mu and sigma once the cores have refitted: the hyper-parameters' THETA_REL carried into the
#: predictions (measured: at most 3e-9 relative).
REFIT_REL = 1e-7
#: Over long episodes a refit can take another path: L-BFGS-B stops after refit_max_iter = 10
#: iterations, on log marginal likelihoods that are nearly flat in a length scale at its bound,
#: where a last-bit difference of the objective turns a line search another way (the
#: reference itself does the same under another CPU's BLAS, or another BLAS thread count).
#: Then the cores' predictions differ by what those equally good hyper-parameters imply
#: (measured: 2.1e-4 at most, car 3's sigma, in m/s2); run to convergence, both optimizers
#: find the same optimum (test_both_optimizers_converge_to_the_same_likelihood).
EPISODE_MU = 1e-3
CORES = ("reference", "compiled")


def same_theta(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a, b, rtol=THETA_REL, atol=THETA_REL)


def close(a: float, b: float, scale: float, rel: float = REL) -> bool:
    """a equals the reference value b within ``rel`` relative (of max(|b|, scale)); NaN ==
    NaN."""
    if math.isnan(b):
        return math.isnan(a)
    return abs(a - b) <= rel * max(abs(b), scale)


def pair(d: int, **kw: object) -> tuple[SlidingWindowGP, CompiledWindowGP]:
    return SlidingWindowGP(d, **kw), CompiledWindowGP(d, **kw)  # type: ignore[arg-type]


def total(gp: SlidingWindowGP | CompiledWindowGP, latent: float) -> float:
    return math.sqrt(latent * latent + gp.noise_variance_)


def trajectory(rng: np.random.Generator, n: int, d: int, step: float) -> np.ndarray:
    X = np.cumsum(rng.normal(scale=step, size=(n, d)), axis=0)
    return X - X.mean(axis=0)


CASES = [
    # d, window, s2, length scales, noise/s2, step, refit_every
    (1, 1, 1.0, [1.0], 1e-2, 0.1, 0),
    (1, 3, 0.5, [0.4], 1e-1, 0.3, 0),
    (2, 7, 2.0, [0.7, 1.5], 1e-3, 0.05, 0),
    (2, 30, 1.0, [0.5, 2.0], 1e-2, 0.02, 0),
    (3, 30, 1.3, [0.7, 1.1, 2.0], 1e-3, 0.1, 0),
    (3, 10, 5.0, [2.0, 0.3, 1.0], 1e-2, 0.5, 7),
    (2, 30, 1.0, [1e-3, 1e-3], 1e-2, 1.0, 0),  # kernel underflows: flushed to 0, K = c I
    (3, 30, 1.0, [0.01, 3.0, 0.05], 1e-3, 0.3, 0),  # some entries underflow, some not
    (2, 30, 0.2, [0.3, 0.3], 1e-2, 0.05, 11),  # scheduled refits inside update
]


@pytest.mark.parametrize("case", CASES)
def test_random_windows_agree_with_the_reference_step_by_step(case: tuple) -> None:
    """Every update_predict, a predict and predict_batch at random points, the counters and
    the log marginal likelihood agree; non-finite observations are skipped alike."""
    d, w, s2, ls, ratio, step, every = case
    rng = np.random.default_rng(w * 31 + d)
    n = 150
    X = trajectory(rng, n, d, step)
    y = np.tanh(X).sum(axis=1) + 0.1 * rng.normal(size=n)
    X[17, 0] = math.nan  # faulty sensor samples: skipped and counted by both
    y[40] = math.inf
    X[77, -1] = -math.inf
    ref, com = pair(
        d,
        window=w,
        signal_variance=s2,
        length_scales=ls,
        noise_variance=ratio * s2,
        refit_every=every,
        refit_max_iter=5,  # the refits must agree, not converge (keeps the test quick)
        refit_min_points=min(w, 10) if w >= 2 else 2,
    )
    scale = float(np.abs(y[np.isfinite(y)]).max())
    rel = REFIT_REL if every else REL
    for i in range(n):
        m_ref, s_ref = ref.update_predict(X[i], y[i])
        m_com, s_com = com.update_predict(tuple(X[i].tolist()), float(y[i]))
        assert isinstance(m_com, float) and isinstance(s_com, float)
        assert close(m_com, m_ref, scale, rel), (i, m_com, m_ref)
        assert close(total(com, s_com), total(ref, s_ref), 0.0, rel), (i, s_com, s_ref)
        if i % 10 == 9:
            q = rng.normal(size=d)
            for a, b in zip(com.predict(q.tolist()), ref.predict(q), strict=True):
                assert close(a, b, scale, rel)
            Q = rng.normal(scale=2.0, size=(5, d))
            (mc, sc), (mr, sr) = com.predict_batch(Q), ref.predict_batch(Q)
            assert all(close(a, b, scale, rel) for a, b in zip(mc, mr, strict=True))
            assert all(close(a, b, math.sqrt(s2), rel) for a, b in zip(sc, sr, strict=True))
    for name in ("n_obs_", "n_seen_", "n_rejected_", "n_refits_", "n_jittered_", "jitter_"):
        assert getattr(com, name) == getattr(ref, name), name
    assert com.n_rejected_ == 3
    np.testing.assert_array_equal(com.X_, ref.X_)
    np.testing.assert_array_equal(com.y_, ref.y_)
    same_theta(com.theta_, ref.theta_)  # same refits on the same numbers
    if w >= 2:
        value_c, grad_c = com.log_marginal_likelihood(eval_gradient=True)  # type: ignore[misc]
        value_r, grad_r = ref.log_marginal_likelihood(eval_gradient=True)  # type: ignore[misc]
        assert value_c == pytest.approx(value_r, rel=1e-10)
        np.testing.assert_allclose(grad_c, grad_r, rtol=1e-6, atol=1e-8 * abs(value_r))


def test_fit_and_refit_agree_with_the_reference() -> None:
    rng = np.random.default_rng(3)
    X = rng.uniform(-3, 3, size=(45, 2))
    y = 2.0 * np.sin(X[:, 0]) + 0.3 * X[:, 1] + 0.05 * rng.normal(size=45)
    X[44, 1] = math.nan
    ref, com = pair(2, window=30, signal_variance=0.05, length_scales=4.0, noise_variance=0.5)
    ref.fit(X, y)
    com.fit(X, y)
    assert com.n_obs_ == ref.n_obs_ == 30 and com.n_rejected_ == ref.n_rejected_ == 1
    ref.refit()
    com.refit()
    assert com.n_refits_ == 1
    same_theta(com.theta_, ref.theta_)
    Q = rng.uniform(-3, 3, size=(20, 2))
    (mc, sc), (mr, sr) = com.predict_batch(Q), ref.predict_batch(Q)
    np.testing.assert_allclose(mc, mr, rtol=REFIT_REL, atol=REFIT_REL)
    atol = REFIT_REL * math.sqrt(ref.signal_variance_)
    np.testing.assert_allclose(sc, sr, rtol=REFIT_REL, atol=atol)


def test_duplicate_inputs_need_the_same_jitter() -> None:
    """30 identical inputs with noise 1e-17 of s2: the Gram matrix is singular in double
    precision; both retry with the same jitter. With identical inputs the posterior mean is
    the window's mean exactly; the jittered matrix's condition number is ~30 / 1e-12, so
    each factorization's rounding (LAPACK's, the written-out one) may move it by up to
    ~3e13 eps = 3e-3: both stay within 1e-5 of it (measured: the compiled core 5.6e-16, the
    reference 3.4e-6). The latent variance there is ~1e-13, computed as 1 - |v|^2 with |v|^2 ~ 1, so
    its absolute rounding error is ~1e-16 in both and the latent std is compared at that
    floor, sqrt-propagated (1e-9)."""
    ref, com = pair(1, window=30, noise_variance=1e-17, noise_variance_bounds=(1e-18, 1.0))
    ys = [0.5 + 0.001 * i for i in range(40)]
    for i, y in enumerate(ys):
        m_ref, s_ref = ref.update_predict([1.0], y)
        m_com, s_com = com.update_predict([1.0], y)
        assert com.jitter_ == ref.jitter_ and com.n_jittered_ == ref.n_jittered_
        exact = math.fsum(ys[max(0, i - 29) : i + 1]) / min(i + 1, 30)  # the window's mean
        assert abs(m_com - exact) <= 1e-5 and abs(m_ref - exact) <= 1e-5, (i, m_com, m_ref)
        assert abs(s_com - s_ref) <= 1e-9
    assert com.n_jittered_ > 0 and com.jitter_ > 0.0


def exact_posterior(
    Xw: np.ndarray, yw: np.ndarray, s2: float, ls: np.ndarray, noise: float, xq: np.ndarray
) -> tuple[float, float]:
    """Mean and latent std of the same model in extended precision (x86 long double)."""
    ld = np.longdouble
    Z = Xw.astype(ld) / ls.astype(ld)
    zq = xq.astype(ld) / ls.astype(ld)
    K = np.exp(-0.5 * ((Z[:, None, :] - Z[None, :, :]) ** 2).sum(axis=-1))
    K += np.eye(len(yw), dtype=ld) * (ld(noise) / ld(s2))
    k = np.exp(-0.5 * ((Z - zq) ** 2).sum(axis=-1))
    n = len(yw)
    L = np.zeros((n, n), dtype=ld)
    for i in range(n):
        for j in range(i + 1):
            t = K[i, j] - (L[i, :j] * L[j, :j]).sum()
            L[i, j] = np.sqrt(t) if i == j else t / L[j, j]

    def solve(b: np.ndarray) -> np.ndarray:
        v = np.zeros(n, dtype=ld)
        for i in range(n):
            v[i] = (b[i] - (L[i, :i] * v[:i]).sum()) / L[i, i]
        return v

    ybar = yw.astype(ld).sum() / n
    beta, v = solve(yw.astype(ld) - ybar), solve(k)
    var = ld(1) - (v * v).sum()
    return float(ybar + (v * beta).sum()), float(np.sqrt(ld(s2) * max(var, ld(0))))


@pytest.mark.parametrize("ratio", [1e-6, 1e-8])
def test_ill_conditioned_windows_are_as_accurate_as_the_reference(ratio: float) -> None:
    """noise/s2 of 1e-6 and 1e-8 on a slow trajectory (condition numbers up to ~1e10): the
    compiled core's error against an extended-precision evaluation stays within a small
    factor of the reference's own (both are rounding errors amplified by the conditioning)."""
    rng = np.random.default_rng(7)
    d, w, n = 2, 30, 90
    X = trajectory(rng, n, d, 0.1)
    y = np.sin(X).sum(axis=1)
    kw = {"window": w, "length_scales": [0.7, 1.2], "noise_variance": ratio}
    ref, com = pair(d, noise_variance_bounds=(1e-12, 1.0), **kw)
    err_ref = [0.0, 0.0]
    err_com = [0.0, 0.0]
    for i in range(n):
        m_ref, s_ref = ref.update_predict(X[i], y[i])
        m_com, s_com = com.update_predict(X[i].tolist(), y[i])
        if i >= w:
            lo = i + 1 - w
            m_ex, s_ex = exact_posterior(
                X[lo : i + 1], y[lo : i + 1], 1.0, ref.length_scales_, ratio, X[i]
            )
            t_ex = math.sqrt(s_ex**2 + ratio)
            err_ref[0] = max(err_ref[0], abs(m_ref - m_ex))
            err_com[0] = max(err_com[0], abs(m_com - m_ex))
            err_ref[1] = max(err_ref[1], abs(total(ref, s_ref) - t_ex) / t_ex)
            err_com[1] = max(err_com[1], abs(total(com, s_com) - t_ex) / t_ex)
    print(f"ratio {ratio}: max error compiled {err_com}, reference {err_ref}")
    for e_com, e_ref in zip(err_com, err_ref, strict=True):
        assert e_com <= 10.0 * e_ref + 1e-13


def test_core_object_and_argument_errors() -> None:
    gp = CompiledWindowGP(2, window=5)
    assert not hasattr(gp, "n_obs_")  # the constructor only stores parameters
    core = gp.reset().core_
    gp.update((0.1, 0.2), 1.0)
    assert gp.reset().core_ is core and gp.n_obs_ == 0  # ChannelLearners relies on this
    with pytest.raises(ConfigError, match=r"x must have shape \(2,\)"):
        gp.update((1.0, 2.0, 3.0), 0.0)
    with pytest.raises(ConfigError, match="x"):
        gp.predict([1.0])
    with pytest.raises(TypeError):
        gp.update(("a", 1.0), 0.0)
    with pytest.raises(ConfigError, match="signal_variance"):
        CompiledWindowGP(2, signal_variance=-1.0)


# --------------------------------------------------------------------- ChannelLearners, CCC


def ccc_learners(design: object) -> tuple[object, list]:
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.control.learning import ChannelLearners
    from lbsc_fmi.problems.ccc.problem import OUTPUTS

    binding = load_problem("ccc")
    problem = binding.control_problem(binding.load_scenario())
    y0 = np.zeros(len(OUTPUTS))
    for name in ("v2", "v3", "v4"):
        y0[OUTPUTS.index(name)] = 20.0
    cores = [ChannelLearners(problem, design, y0, core=c) for c in CORES]
    return problem, cores


def ccc_sequence(n: int, seed: int = 0) -> list[tuple[tuple, tuple]]:
    """(features, errors) per 50 Hz step as the CCC problem makes them: car 4 learns from
    (t, v4), car 3 from (t, v3, v2 - v3); the model errors are smooth, noisy, and change
    abruptly twice (which triggers surprise refits)."""
    rng = np.random.default_rng(seed)
    v3 = v4 = 20.0
    out = []
    for i in range(n):
        t = 0.02 * i
        v2 = 20.0 + 3.0 * math.sin(0.3 * t)
        v3 += 0.02 * (v2 - v3) + 0.01 * rng.normal()
        v4 += 0.02 * (v3 - v4) + 0.01 * rng.normal()
        shift = 0.5 * (t > 15.0) - 0.8 * (t > 35.0)
        e4 = 0.3 * math.sin(0.5 * t) + shift + 0.01 * rng.normal()
        e3 = -0.2 * math.cos(0.4 * t) + 0.02 * (v2 - v3) + 0.01 * rng.normal()
        out.append((((t, v4), (t, v3, v2 - v3)), (e4, e3)))
    return out


def assert_episode_agrees(ref: Any, com: Any, steps: Any, mu_scale: float) -> list[Any]:
    """Both cores' ChannelLearners fed the same (features, errors) steps: mu and sigma within
    REL until the first refit, the refits at the same steps, mu and sigma within EPISODE_MU
    after. Returns the reference's windows at its refits (X, y, theta after the refit)."""
    refits = [0] * len(ref.gps)
    windows: list[Any] = []
    with blas_limited():  # the reference's BLAS on one thread, as in every episode
        _agree(ref, com, steps, mu_scale, refits, windows)
    assert com.n_surprises == ref.n_surprises
    return windows


def _agree(
    ref: Any, com: Any, steps: Any, mu_scale: float, refits: list[int], windows: list[Any]
) -> None:
    for features, errors in steps:
        ref.observe_values(features, errors)
        com.observe_values(features, errors)
        refitted = any(gp.n_refits_ for gp in ref.gps)
        for j, (gr, gc) in enumerate(zip(ref.gps, com.gps, strict=True)):
            assert gc.n_refits_ == gr.n_refits_, j
            if gr.n_refits_ != refits[j]:
                refits[j] = gr.n_refits_
                windows.append((gr.X_[: gr.n_obs_].copy(), gr.y_[: gr.n_obs_].copy(), gr.theta_))
            mu, sigma = (com.mu[j], ref.mu[j]), (com.sigma[j], ref.sigma[j])
            if refitted:
                assert abs(mu[0] - mu[1]) <= EPISODE_MU * max(1.0, abs(mu[1])), (j, mu)
                assert abs(sigma[0] - sigma[1]) <= EPISODE_MU * max(1.0, sigma[1]), (j, sigma)
            else:
                assert close(*mu, mu_scale), (j, mu)
                assert close(*sigma, 0.0), (j, sigma)


def test_channel_learners_agree_over_a_ccc_episode() -> None:
    """3000 steps (60 s at 50 Hz) of the CCC problem's two channels with the paper's GP
    design, as assert_episode_agrees checks: both cores refit at the same steps (first full
    window, surprises, the 1000-step schedule) to equally likely hyper-parameters."""
    from lbsc_fmi.scenario.design import GpDesign

    _, (ref, com) = ccc_learners(GpDesign())
    assert_episode_agrees(ref, com, ccc_sequence(3000), mu_scale=1e-2)
    assert com.n_surprises == ref.n_surprises >= 2
    assert all(gc.n_refits_ >= 4 for gc in com.gps)  # first window, 2 scheduled, surprises
    assert all(type(v) is float for v in com.mu.tolist() + ref.sigma.tolist())


def test_observe_and_predict_is_observe_values_on_both_cores() -> None:
    from lbsc_fmi.problems.ccc.problem import OUTPUTS
    from lbsc_fmi.scenario.design import GpDesign

    problem, (ref, com) = ccc_learners(GpDesign())
    rng = np.random.default_rng(2)
    u = np.zeros(1)
    for i in range(80):
        y = rng.normal(scale=0.5, size=len(OUTPUTS))
        for name in ("v2", "v3", "v4"):
            y[OUTPUTS.index(name)] += 20.0
        for learners in (ref, com):
            learners.observe_and_predict(0.02 * i, y, u, problem.model(y))
        for j in range(2):
            assert close(com.mu[j], ref.mu[j], 1e-2) and close(com.sigma[j], ref.sigma[j], 0.0)
    assert ref.gps[0].n_seen_ == com.gps[0].n_seen_ == 80


@pytest.fixture(scope="module")
def paper_episode() -> tuple[Any, Any, np.ndarray, list[Any]]:
    """The CCC paper scenario run closed-loop with the reference LBSC controller, its GP
    inputs recorded: (the control problem, the GP design, y0, the steps)."""
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.control import learning
    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.master.cosim import run_episode

    steps: list[tuple[list[tuple[float, ...]], list[float]]] = []
    y0s: list[np.ndarray] = []
    observe, init = learning.ChannelLearners.observe_values, learning.ChannelLearners.__init__

    def recording_init(self, problem, design, y0, core=None):  # type: ignore[no-untyped-def]
        y0s.append(np.array(y0, dtype=float))
        init(self, problem, design, y0, core)

    def recording_observe(self, features, errors, data_age=None):  # type: ignore[no-untyped-def]
        assert data_age is None  # the paper's sensors are exact
        steps.append(([tuple(map(float, f)) for f in features], [float(e) for e in errors]))
        observe(self, features, errors, data_age)

    binding = load_problem("ccc")
    scenario = binding.load_scenario()
    controller = make_controller("lbsc", scenario, core="reference")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(learning.ChannelLearners, "__init__", recording_init)
        patch.setattr(learning.ChannelLearners, "observe_values", recording_observe)
        run = run_episode(
            scenario, controller, problem=binding, settings=RunSettings(core="reference")
        )
    assert run.completed and len(steps) >= 2000
    design = controller.gp or learning.GpDesign()
    return binding.control_problem(scenario), design, y0s[0], steps


@pytest.fixture(scope="module")
def paper_windows(paper_episode: Any) -> list[Any]:
    """Both cores replay the episode (test below); the reference's windows at its refits."""
    from lbsc_fmi.control import learning

    problem, design, y0, steps = paper_episode
    ref, com = (learning.ChannelLearners(problem, design, y0, core=c) for c in CORES)
    return assert_episode_agrees(ref, com, steps, mu_scale=1e-3)


def test_channel_learners_agree_on_a_recorded_paper_episode(paper_windows: list[Any]) -> None:
    """The recorded paper episode replayed open-loop into both cores, as assert_episode_agrees
    checks, at all 5000 steps. (Before the first refit, the worst sigma differences, ~8e-11
    on the 3-feature channel, are 1-4 ulp of |v|^2 in the latent variance 1 - |v|^2: the
    resolution of that formula, not an algorithmic gap.)"""
    assert len(paper_windows) >= 10


@pytest.mark.parametrize("which", range(6))
def test_both_optimizers_converge_to_the_same_likelihood(
    paper_episode: Any, paper_windows: list[Any], which: int
) -> None:
    """On the windows of the paper episode's refits, from the design's initial values (where
    each refit of the episode starts): SciPy's L-BFGS-B (the reference core) and its C
    translation (the compiled core), run to convergence (500 iterations at most), reach the
    same log marginal likelihood within 1e-6 relative, having moved far (by more than 1)."""
    design = paper_episode[1]
    X, y, _ = paper_windows[which * len(paper_windows) // 6]
    d = X.shape[1]
    kw = {
        "window": len(y),
        "signal_variance": design.signal_variance,
        "length_scales": [design.length_scale_time] + [design.length_scale_velocity] * (d - 1),
        "noise_variance": design.noise_variance,
        "noise_variance_bounds": (design.noise_variance_min, 1e3),
        "length_scale_bounds": (design.length_scale_min, 1e3),
        "refit_max_iter": 500,
    }
    lml = []
    for gp in pair(d, **kw):
        gp.fit(X, y)
        start = gp.log_marginal_likelihood()
        gp.refit()
        lml.append(gp.log_marginal_likelihood())
        assert lml[-1] > start + 1.0
    assert lml[1] == pytest.approx(lml[0], rel=1e-6), lml
