"""``lbsc-fmi bench qp``: timing of :meth:`~lbsc_fmi.control.qp.PriorityQP.solve` on random
problems of the paper's shape."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from lbsc_fmi.control.qp.solver import PriorityQP


def benchmark_qp(
    n: int = 20000, *, K_eps: float = 1e30, K_eta: float = 1e20, seed: int = 0, **kwargs: Any
) -> dict[str, float]:
    """Median/p99 microseconds of :meth:`PriorityQP.solve` on random problems of the paper's
    shape: m = 1, two safety rows (second-order barrier rows, slope ~1/M),
    1 stability row (CLF row, slope (v - v_d)/M with |v - v_d| <= 10 m/s), H = M^-2, bounds
    +-0.3 M g, weights K_eps, K_eta (LBSC-N: both 1e30). The rows' roots are spread over 1.5
    times the input range, so about 40 % of the problems have a conflict (safety with the
    bounds or stability with either) and take the level-by-level path; the two paths are
    also reported separately. ``kwargs`` go to :class:`PriorityQP` (e.g. scalar_exact)."""
    M, g = 1650.0, 9.81
    umax = 0.3 * M * g
    qp = PriorityQP.from_weights(K_eps, K_eta, 1.0 / M**2, -umax, umax, **kwargs)
    rng = np.random.default_rng(seed)
    problems = []
    for _ in range(n):
        r1, r2 = sorted(rng.uniform(-1.5 * umax, 1.5 * umax, size=2))
        scale = rng.uniform(0.5, 2.0)
        A_s = np.array([[-scale / M], [scale / M]])  # u >= r1 and u <= r2
        b_s = np.array([scale * r1 / M, -scale * r2 / M])
        dv = rng.uniform(-10.0, 10.0)
        A_c = np.array([[dv / M]])
        b_c = np.array([-dv * rng.uniform(-1.5 * umax, 1.5 * umax) / M])
        problems.append([(A_s, b_s), (A_c, b_c)])
    times = np.empty(n)
    fast = np.zeros(n, dtype=bool)
    clock = time.perf_counter
    for i, rows in enumerate(problems):
        t0 = clock()
        res = qp.solve(rows)
        times[i] = clock() - t0
        fast[i] = res.fast_path
    us = times * 1e6
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "fast_path_fraction": float(fast.mean()),
        "fast_path_median_us": float(np.median(us[fast])) if fast.any() else math.nan,
        "staged_median_us": float(np.median(us[~fast])) if (~fast).any() else math.nan,
        "staged_p99_us": float(np.percentile(us[~fast], 99)) if (~fast).any() else math.nan,
    }
