"""The kernel's numerics shared by the window and the refit: kernel values flushed to zero
below ``_TINY``, the Cholesky factorization with diagonal jitter, and the log marginal
likelihood with its gradient in log-space (see :mod:`lbsc_fmi.control.gp`)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.linalg.lapack import dpotrf, dpotri, dtrtrs

from lbsc_fmi.errors import SolverError

FloatArray = npt.NDArray[np.float64]

_LOG_2PI = math.log(2.0 * math.pi)
# Diagonal jitter (relative to s2) tried in turn when a Cholesky factorization fails.
_JITTERS = (1e-12, 1e-10, 1e-8, 1e-6, 1e-4)


def cholesky(K: FloatArray) -> tuple[FloatArray, float]:
    """Lower Cholesky factor of the symmetric ``K`` (upper triangle left as junk), and the
    jitter that was needed. Raises SolverError if even the largest jitter fails."""
    L, info = dpotrf(K, lower=1, clean=0)
    if info == 0:
        return L, 0.0
    scale = max(float(np.abs(np.diag(K)).max()), 1e-300)
    for jitter in _JITTERS:
        Kj = np.array(K)
        Kj.flat[:: K.shape[0] + 1] += jitter * scale
        L, info = dpotrf(Kj, lower=1, clean=0)
        if info == 0:
            return L, jitter
    raise SolverError(
        f"Gram matrix is not positive definite even with diagonal jitter {_JITTERS[-1]} x "
        "its largest diagonal entry"
    )


# Kernel values below this are set to 0. Products of such values land in the subnormal range,
# where x86 arithmetic is tens of times slower (measured: a whole update 50 % slower when a
# refit makes the time length scale short); 1e-100 is far below anything the noise resolves.
_TINY = 1e-100


def flush_tiny(values: FloatArray) -> FloatArray:
    np.putmask(values, values < _TINY, 0.0)
    return values


def sq_differences(X: FloatArray) -> FloatArray:
    diff = X[:, None, :] - X[None, :, :]
    return diff * diff


def lml(
    theta: FloatArray, R: FloatArray, yc: FloatArray, eval_gradient: bool
) -> tuple[float, FloatArray]:
    """Log marginal likelihood (and gradient in log-space) for squared differences ``R``."""
    n = yc.size
    grad = np.zeros_like(theta)
    if n == 0:
        return 0.0, grad
    p = np.exp(theta)
    s2, inv_ls2, noise = p[0], 1.0 / (p[1:-1] * p[1:-1]), p[-1]
    D = R * inv_ls2  # (x_ik - x_jk)^2 / l_k^2
    Kf = s2 * flush_tiny(np.exp(-0.5 * D.sum(axis=-1)))
    K = Kf.copy()
    K.flat[:: n + 1] += noise
    L, info = dpotrf(K, lower=1, clean=1)
    if info:
        return -math.inf, grad
    beta = dtrtrs(L, yc, lower=1)[0]
    value = float(-0.5 * beta.dot(beta) - np.log(np.diag(L)).sum() - 0.5 * n * _LOG_2PI)
    if not eval_gradient:
        return value, grad
    Kinv, info = dpotri(L, lower=1)
    if info:
        return -math.inf, grad
    Kinv = np.tril(Kinv) + np.tril(Kinv, -1).T
    alpha = Kinv.dot(yc)
    W = np.outer(alpha, alpha) - Kinv
    WK = W * Kf
    grad[0] = 0.5 * WK.sum()
    grad[1:-1] = 0.5 * np.einsum("ij,ijk->k", WK, D)
    grad[-1] = 0.5 * noise * np.trace(W)
    return value, grad
