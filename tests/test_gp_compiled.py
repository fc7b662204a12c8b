"""The compiled GP core (CompiledWindowGP, lbsc_fmi.control.gp._cwindow) against the reference
SlidingWindowGP, step by step, and ChannelLearners with both cores on the paper's CCC problem.

Agreement is to rounding: the two differ only in the kernel's exp (glibc vs NumPy's SIMD exp)
and in summation orders; the Cholesky factorization is the same LAPACK dpotrf. Rounding
differences are amplified by the Gram matrix's condition number, so the 1e-10 relative bound
is asserted where the reference itself is that accurate (noise/s2 >= 1e-3, the regime of
tests/test_gp.py and of the paper episode); on ill-conditioned windows (noise/s2 down to
1e-8) both are compared with an extended-precision evaluation instead.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbsc_fmi.control.gp import CompiledWindowGP, SlidingWindowGP
from lbsc_fmi.errors import ConfigError

REL = 1e-10
CORES = ("reference", "compiled")


def close(a: float, b: float, scale: float) -> bool:
    """a equals the reference value b within REL relative (of max(|b|, scale)); NaN == NaN."""
    if math.isnan(b):
        return math.isnan(a)
    return abs(a - b) <= REL * max(abs(b), scale)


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
    for i in range(n):
        m_ref, s_ref = ref.update_predict(X[i], y[i])
        m_com, s_com = com.update_predict(tuple(X[i].tolist()), float(y[i]))
        assert isinstance(m_com, float) and isinstance(s_com, float)
        assert close(m_com, m_ref, scale), (i, m_com, m_ref)
        assert close(total(com, s_com), total(ref, s_ref), 0.0), (i, s_com, s_ref)
        if i % 10 == 9:
            q = rng.normal(size=d)
            for a, b in zip(com.predict(q.tolist()), ref.predict(q), strict=True):
                assert close(a, b, scale)
            Q = rng.normal(scale=2.0, size=(5, d))
            (mc, sc), (mr, sr) = com.predict_batch(Q), ref.predict_batch(Q)
            assert all(close(a, b, scale) for a, b in zip(mc, mr, strict=True))
            assert all(close(a, b, math.sqrt(s2)) for a, b in zip(sc, sr, strict=True))
    for name in ("n_obs_", "n_seen_", "n_rejected_", "n_refits_", "n_jittered_", "jitter_"):
        assert getattr(com, name) == getattr(ref, name), name
    assert com.n_rejected_ == 3
    np.testing.assert_array_equal(com.X_, ref.X_)
    np.testing.assert_array_equal(com.y_, ref.y_)
    np.testing.assert_array_equal(com.theta_, ref.theta_)  # same refits on the same numbers
    if w >= 2:
        value_c, grad_c = com.log_marginal_likelihood(eval_gradient=True)  # type: ignore[misc]
        value_r, grad_r = ref.log_marginal_likelihood(eval_gradient=True)  # type: ignore[misc]
        assert value_c == value_r
        np.testing.assert_array_equal(grad_c, grad_r)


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
    np.testing.assert_array_equal(com.theta_, ref.theta_)
    Q = rng.uniform(-3, 3, size=(20, 2))
    (mc, sc), (mr, sr) = com.predict_batch(Q), ref.predict_batch(Q)
    np.testing.assert_allclose(mc, mr, rtol=REL, atol=REL)
    np.testing.assert_allclose(sc, sr, rtol=REL, atol=REL * math.sqrt(ref.signal_variance_))


def test_duplicate_inputs_need_the_same_jitter() -> None:
    """30 identical inputs with noise 1e-17 of s2: the Gram matrix is singular in double
    precision; both retry with the same jitter and agree. The latent variance there is
    ~1e-13, computed as 1 - |v|^2 with |v|^2 ~ 1, so its absolute rounding error is ~1e-16
    in both and the latent std is compared at that floor, sqrt-propagated (1e-9)."""
    ref, com = pair(1, window=30, noise_variance=1e-17, noise_variance_bounds=(1e-18, 1.0))
    for i in range(40):
        m_ref, s_ref = ref.update_predict([1.0], 0.5 + 0.001 * i)
        m_com, s_com = com.update_predict([1.0], 0.5 + 0.001 * i)
        assert com.jitter_ == ref.jitter_ and com.n_jittered_ == ref.n_jittered_
        assert close(m_com, m_ref, 1.0) and abs(s_com - s_ref) <= 1e-9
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


def test_channel_learners_agree_over_a_ccc_episode() -> None:
    """3000 steps (60 s at 50 Hz) of the CCC problem's two channels with the paper's GP
    design: mu and sigma agree within 1e-10 relative at every step, and both cores refit at
    the same steps (first full window, surprises, the 1000-step schedule) to bit-identical
    hyper-parameters."""
    from lbsc_fmi.scenario.design import GpDesign

    _, (ref, com) = ccc_learners(GpDesign())
    for features, errors in ccc_sequence(3000):
        ref.observe_values(features, errors)
        com.observe_values(features, errors)
        for j in range(2):
            assert close(com.mu[j], ref.mu[j], 1e-2), (j, com.mu[j], ref.mu[j])
            assert close(com.sigma[j], ref.sigma[j], 0.0), (j, com.sigma[j], ref.sigma[j])
    assert com.n_surprises == ref.n_surprises >= 2
    for gr, gc in zip(ref.gps, com.gps, strict=True):
        assert gc.n_refits_ == gr.n_refits_ >= 4  # first window, 2 scheduled, surprises
        np.testing.assert_array_equal(gc.theta_, gr.theta_)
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


def test_channel_learners_agree_on_a_recorded_paper_episode(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The CCC paper scenario run closed-loop with the reference LBSC controller, its GP
    inputs recorded, then replayed open-loop into both cores: mu and sigma within 1e-10
    relative at all 5000 steps, the same refits and bit-identical hyper-parameters. (The
    worst sigma differences, ~8e-11 on the 3-feature channel, are 1-4 ulp of |v|^2 in the
    latent variance 1 - |v|^2: the resolution of that formula, not an algorithmic gap.)"""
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

    def recording_observe(self, features, errors):  # type: ignore[no-untyped-def]
        steps.append(([tuple(map(float, f)) for f in features], [float(e) for e in errors]))
        observe(self, features, errors)

    monkeypatch.setattr(learning.ChannelLearners, "__init__", recording_init)
    monkeypatch.setattr(learning.ChannelLearners, "observe_values", recording_observe)
    binding = load_problem("ccc")
    scenario = binding.load_scenario()
    controller = make_controller("lbsc", scenario, core="reference")
    run = run_episode(scenario, controller, problem=binding, core="reference")
    monkeypatch.undo()
    assert run.completed and len(steps) >= 2000
    problem = binding.control_problem(scenario)
    design = controller.gp or learning.GpDesign()
    ref, com = (learning.ChannelLearners(problem, design, y0s[0], core=c) for c in CORES)
    for features, errors in steps:
        ref.observe_values(features, errors)
        com.observe_values(features, errors)
        for j in range(len(errors)):
            assert close(com.mu[j], ref.mu[j], 1e-3), (j, com.mu[j], ref.mu[j])
            assert close(com.sigma[j], ref.sigma[j], 0.0), (j, com.sigma[j], ref.sigma[j])
    assert com.n_surprises == ref.n_surprises > 0
    for gr, gc in zip(ref.gps, com.gps, strict=True):
        assert gc.n_refits_ == gr.n_refits_ > 1
        np.testing.assert_array_equal(gc.theta_, gr.theta_)
