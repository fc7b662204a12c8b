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
    return figures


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
