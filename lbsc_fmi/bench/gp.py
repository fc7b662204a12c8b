"""``lbsc-fmi bench gp``: timing of the sliding-window GP on a synthetic trajectory, both cores
in the same run (:class:`~lbsc_fmi.control.gp.SlidingWindowGP`, the reference: NumPy, LAPACK
and SciPy's L-BFGS-B; :class:`~lbsc_fmi.control.gp.CompiledWindowGP`: C, its refit too)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lbsc_fmi.control.core import compiled_available
from lbsc_fmi.control.gp.window import SlidingWindowGP


def benchmark_gp(
    n: int = 20000, *, window: int = 30, n_features: int = 3, seed: int = 0
) -> dict[str, float]:
    """:func:`benchmark_gp_core` on the reference and (when built) the compiled core, one
    after the other in this run; the compiled figures prefixed ``compiled_``."""
    figures = benchmark_gp_core("reference", n, window=window, n_features=n_features, seed=seed)
    if compiled_available():
        compiled = benchmark_gp_core("compiled", n, window=window, n_features=n_features, seed=seed)
        figures |= {f"compiled_{k}": v for k, v in compiled.items()}
        figures |= refit_agreement(window=window, seed=seed)
    return figures


def refit_agreement(windows: int = 300, *, window: int = 30, seed: int = 0) -> dict[str, float]:
    """The C refit (compiled core) against SciPy's L-BFGS-B on NumPy's log marginal
    likelihood (reference core), from the same start on the same windows: the largest
    difference of the optimum's LML (relative to max(1, |LML|)) and of each hyper-parameter
    (relative), over ``windows`` windows of 2 and 3 features as the controllers see them
    (time and smooth velocities, a smooth error with noise), the paper's bounds and 10
    iterations; and how many optima differ by more than 1e-6 in LML (relative)."""
    from lbsc_fmi.control.gp.compiled import CompiledWindowGP

    rng = np.random.default_rng(seed)
    worst_lml = worst_theta = 0.0
    disagree = 0
    for i in range(windows):
        d = 2 + i % 2
        kwargs: dict[str, Any] = {
            "window": window,
            "length_scales": [0.5] + [2.0] * (d - 1),
            "noise_variance": 1e-4,
            "noise_variance_bounds": (1e-6, 1e3),
            "length_scale_bounds": (0.1, 1e3),
            "refit_max_iter": 10,
        }
        X = np.cumsum(rng.normal(scale=0.1, size=(window, d)), axis=0)
        X[:, 0] = np.arange(window) * 0.02 + i
        y = 0.3 * np.sin(X[:, 1] * (1 + i % 5)) + rng.normal(scale=0.01, size=window)
        fitted = []
        for gp in (SlidingWindowGP(d, **kwargs), CompiledWindowGP(d, **kwargs)):
            gp.fit(X, y)
            gp.refit()
            theta = np.log([gp.signal_variance_, *gp.length_scales_, gp.noise_variance_])
            lml: Any = gp.log_marginal_likelihood()
            fitted.append((float(lml), theta))
        (lml_r, th_r), (lml_c, th_c) = fitted
        worst_lml = max(worst_lml, abs(lml_r - lml_c) / max(1.0, abs(lml_r)))
        worst_theta = max(worst_theta, float(np.max(np.abs(np.exp(th_c - th_r) - 1.0))))
        disagree += int(abs(lml_r - lml_c) > 1e-6 * max(1.0, abs(lml_r)))
    return {
        "refit_agreement_windows": float(windows),
        "refit_agreement_max_lml_relative": worst_lml,
        "refit_agreement_max_hyperparameter_relative": worst_theta,
        "refit_agreement_lml_apart_1e-6": float(disagree),
    }


def benchmark_gp_core(
    core: str, n: int = 20000, *, window: int = 30, n_features: int = 3, seed: int = 0
) -> dict[str, float]:
    """Median/p99 microseconds of one ``update`` + ``predict`` at the next point on a full
    sliding window, median of the fused ``update_predict`` (the controller's per-channel
    call), of ``predict_batch`` on 64 points; milliseconds of one (warm) refit (median, max
    over 20, the paper design's at most 10 iterations). Synthetic smooth model error along a
    random-walk trajectory."""
    rng = np.random.default_rng(seed)
    if core == "compiled":
        from lbsc_fmi.control.gp.compiled import CompiledWindowGP

        gp: Any = CompiledWindowGP(
            n_features, window=window, noise_variance=1e-2, refit_max_iter=10
        )
    else:
        gp = SlidingWindowGP(n_features, window=window, noise_variance=1e-2, refit_max_iter=10)
    X = np.cumsum(rng.normal(scale=0.05, size=(n + window, n_features)), axis=0)
    y = np.sin(X).sum(axis=1) + rng.normal(scale=0.05, size=n + window)
    for i in range(window):
        gp.update(X[i], y[i])
    times = np.empty(n)
    clock = time.perf_counter
    for i in range(n):
        k = i + window
        t0 = clock()
        gp.update(X[k - 1], y[k - 1])
        gp.predict(X[k])
        times[i] = clock() - t0
    fused = np.empty(n)
    for i in range(n):
        k = i + window
        t0 = clock()
        gp.update_predict(X[k], y[k])
        fused[i] = clock() - t0
    Q = X[-64:] + 0.01
    batch = []
    for _ in range(200):
        t0 = clock()
        gp.predict_batch(Q)
        batch.append(clock() - t0)
    refits = []
    for i in range(20):
        gp.update(X[i], y[i])
        gp.refit()
        refits.append(gp.last_refit_seconds_)
    return {
        "update_predict_median_us": float(np.median(times) * 1e6),
        "update_predict_p99_us": float(np.percentile(times, 99) * 1e6),
        "fused_update_predict_median_us": float(np.median(fused) * 1e6),
        "predict_batch64_median_us": float(np.median(batch) * 1e6),
        "refit_median_ms": float(np.median(refits) * 1e3),
        "refit_max_ms": float(np.max(refits) * 1e3),
    }
