"""``lbsc-fmi bench gp``: timing of :class:`~lbsc_fmi.control.gp.SlidingWindowGP` on a synthetic
trajectory."""

from __future__ import annotations

import time

import numpy as np

from lbsc_fmi.control.gp.window import SlidingWindowGP


def benchmark_gp(
    n: int = 20000, *, window: int = 30, n_features: int = 3, seed: int = 0
) -> dict[str, float]:
    """Median/p99 microseconds of one ``update`` + ``predict`` at the next point on a full
    sliding window, median of the fused ``update_predict`` (the controller's per-channel
    call), of ``predict_batch`` on 64 points; milliseconds of one (warm) refit. Synthetic
    smooth model error along a random-walk trajectory."""
    rng = np.random.default_rng(seed)
    gp = SlidingWindowGP(n_features, window=window, noise_variance=1e-2)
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
