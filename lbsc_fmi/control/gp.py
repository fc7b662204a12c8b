"""Sliding-window Gaussian-process regression of a scalar model error, fast enough for 50 Hz.

The LBSC controller learns, per channel, ``d(x) = measured acceleration - nominal acceleration``
from the last ``window`` observations (paper Sec. II-B and V: T_s = 30 at 50 Hz). Every control
step adds one observation and asks for the mean and standard deviation at one point.

Model (SPEC item 5 leaves kernel and fitting to us; stated here):

* kernel ``k(x, x') = s2 * exp(-1/2 sum_k (x_k - x'_k)^2 / l_k^2)`` (constant times ARD-RBF);
* i.i.d. Gaussian observation noise of variance ``noise_variance``; predictions are of the
  latent function (noise-free), exactly as scikit-learn's
  ``GaussianProcessRegressor(kernel=ConstantKernel(s2) * RBF(l), alpha=noise, optimizer=None)``;
* prior mean = the mean of the targets currently in the window (a plug-in offset, not a
  hyper-parameter: the GP models the centred targets and the mean is added back; 0 when the
  window is empty);
* hyper-parameters ``theta = log([s2, l_1, ..., l_d, noise])`` (scikit-learn's ordering and
  log-space for ``ConstantKernel * RBF + WhiteKernel``), refitted by maximizing the log
  marginal likelihood with L-BFGS-B.

Numerics. The window is a circular buffer. The Gram matrix ``K/s2 + (noise/s2) I`` is kept in
slot order and updated by replacing one row and one column per observation: every entry is
computed directly from the kernel, so the matrix carries no accumulated rounding error. Its
Cholesky factor is recomputed on every update with LAPACK ``dpotrf`` (about 2 us for 30 x 30
through scipy's raw f2py wrapper; the argument-checking ``scipy.linalg`` wrappers cost 10x
more and are kept out of the hot path), and the prediction needs one triangular solve
(``dtrtrs``). So the "periodic full refactorization" is every step. We implemented and
measured the textbook alternative -- rank-two downdate/update of the explicit inverse, with
refactorization every 30 or 100 steps -- and dropped it: it is no faster here (about 5 us of
numpy calls per update) and its error grows like ``cond^2 * eps`` per update, which periodic
refactorization does not cure (on a 50 Hz-like trajectory, errors versus scikit-learn of
2e-8 at noise/s2 = 1e-4 and 3e-4 at 1e-6, against 6e-13 and 3e-10 for the Cholesky route).
If ``dpotrf`` fails (duplicate inputs with tiny noise) the factorization is retried with
growing diagonal jitter, recorded in ``jitter_`` and ``n_jittered_``.

Refits. ``refit`` maximizes the log marginal likelihood (analytic gradient; L-BFGS-B in
log-space within the bounds, warm-started at the current values; at most ``refit_max_iter``
iterations). With a full window of 30 and 2-3 features one refit takes about 2 ms (6 ms at
most measured), well inside the 20 ms control period -- except the first L-BFGS-B call of a
process, which loads code lazily (~1 s; warm up before a run); ``refit_every`` schedules it
inside :meth:`SlidingWindowGP.update` (0: only on request), ``refit_time_limit`` caps it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.linalg.lapack import dpotrf, dpotri, dtrtrs
from scipy.optimize import minimize

from lbsc_fmi.errors import ConfigError, SolverError

__all__ = ["SlidingWindowGP", "benchmark_gp"]

FloatArray = npt.NDArray[np.float64]

_LOG_2PI = math.log(2.0 * math.pi)
# Diagonal jitter (relative to s2) tried in turn when a Cholesky factorization fails.
_JITTERS = (1e-12, 1e-10, 1e-8, 1e-6, 1e-4)
_sub, _mul, _exp = np.subtract, np.multiply, np.exp


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _int_at_least(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _bounds(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a pair (low, high), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
        raise ConfigError(f"{name} must satisfy 0 < low <= high < inf, got {value!r}")
    return lo, hi


def _cholesky(K: FloatArray) -> tuple[FloatArray, float]:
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


class SlidingWindowGP:
    """GP regression on the last ``window`` observations, one cheap factorization per update.

    Parameters
    ----------
    n_features:
        Dimension of the input x.
    window:
        Number of most recent observations kept (paper: T_s = 30).
    signal_variance, length_scales, noise_variance:
        Initial hyper-parameters (``length_scales``: one per feature, or one for all).
    signal_variance_bounds, length_scale_bounds, noise_variance_bounds:
        ``(low, high)`` for the refit; the initial values must lie inside.
    refit_every:
        Accepted observations between two automatic hyper-parameter refits (0: never;
        :meth:`refit` forces one).
    refit_max_iter:
        Maximum L-BFGS-B iterations of one refit.
    refit_time_limit:
        Wall-clock seconds after which a refit stops at its best iterate so far (None: no
        limit); keeps a refit inside a real-time budget on a loaded machine.
    refit_min_points:
        Fewest observations in the window for an automatic refit.

    Attributes (after :meth:`reset`, which the first :meth:`update` or :meth:`fit` calls)
    --------------------------------------------------------------------------------------
    signal_variance_, length_scales_, noise_variance_, theta_:
        Current hyper-parameters.
    X_, y_:
        The window in slot order (circular buffer; the first ``n_obs_`` slots are filled).
    n_obs_:
        Observations currently in the window.
    n_seen_, n_rejected_:
        Observations accepted since the last reset, and non-finite ones skipped.
    n_refits_, n_jittered_:
        Refits done, and factorizations that needed diagonal jitter.
    jitter_:
        Relative jitter used by the latest factorization (normally 0).
    last_refit_seconds_:
        Wall-clock duration of the latest refit.
    """

    _ready: bool = False

    def __init__(
        self,
        n_features: int,
        *,
        window: int = 30,
        signal_variance: float = 1.0,
        length_scales: float | Sequence[float] = 1.0,
        noise_variance: float = 1e-2,
        signal_variance_bounds: tuple[float, float] = (1e-6, 1e6),
        length_scale_bounds: tuple[float, float] = (1e-3, 1e3),
        noise_variance_bounds: tuple[float, float] = (1e-8, 1e3),
        refit_every: int = 0,
        refit_max_iter: int = 30,
        refit_time_limit: float | None = None,
        refit_min_points: int = 10,
    ) -> None:
        self.n_features = n_features
        self.window = window
        self.signal_variance = signal_variance
        self.length_scales = length_scales
        self.noise_variance = noise_variance
        self.signal_variance_bounds = signal_variance_bounds
        self.length_scale_bounds = length_scale_bounds
        self.noise_variance_bounds = noise_variance_bounds
        self.refit_every = refit_every
        self.refit_max_iter = refit_max_iter
        self.refit_time_limit = refit_time_limit
        self.refit_min_points = refit_min_points
        self._validated()

    _PARAMS = (
        "n_features",
        "window",
        "signal_variance",
        "length_scales",
        "noise_variance",
        "signal_variance_bounds",
        "length_scale_bounds",
        "noise_variance_bounds",
        "refit_every",
        "refit_max_iter",
        "refit_time_limit",
        "refit_min_points",
    )

    def get_params(self) -> dict[str, Any]:
        """The constructor parameters (for provenance and cloning)."""
        return {name: getattr(self, name) for name in self._PARAMS}

    def _validated(self) -> tuple[int, int, float, FloatArray, float]:
        d = _int_at_least("n_features", self.n_features, 1)
        w = _int_at_least("window", self.window, 1)
        s2 = _positive("signal_variance", self.signal_variance)
        try:
            ls_in = np.atleast_1d(np.asarray(self.length_scales, dtype=float))
        except (TypeError, ValueError):
            raise ConfigError(
                f"length_scales must be positive numbers, got {self.length_scales!r}"
            ) from None
        if ls_in.ndim != 1 or ls_in.size not in (1, d):
            raise ConfigError(
                f"length_scales must be a scalar or have n_features={d} entries, "
                f"got {self.length_scales!r}"
            )
        for v in ls_in:
            _positive("length_scales", v)
        ls = np.broadcast_to(ls_in, (d,)).astype(float)
        noise = _positive("noise_variance", self.noise_variance)
        for name, value, current in (
            ("signal_variance_bounds", self.signal_variance_bounds, [s2]),
            ("length_scale_bounds", self.length_scale_bounds, ls.tolist()),
            ("noise_variance_bounds", self.noise_variance_bounds, [noise]),
        ):
            lo, hi = _bounds(name, value)
            if any(not lo <= c <= hi for c in current):
                raise ConfigError(
                    f"{name}={value!r} does not contain the initial value(s) {current}"
                )
        _int_at_least("refit_every", self.refit_every, 0)
        _int_at_least("refit_max_iter", self.refit_max_iter, 1)
        if self.refit_time_limit is not None:
            _positive("refit_time_limit", self.refit_time_limit)
        _int_at_least("refit_min_points", self.refit_min_points, 2)
        return d, w, s2, ls, noise

    # ------------------------------------------------------------------ state

    def reset(self) -> SlidingWindowGP:
        """Forget all observations and return to the initial hyper-parameters."""
        d, w, s2, ls, noise = self._validated()
        self.X_ = np.zeros((w, d))
        self.y_ = np.zeros(w)
        self.n_obs_ = 0
        self.n_seen_ = 0
        self.n_rejected_ = 0
        self.n_refits_ = 0
        self.n_jittered_ = 0
        self.jitter_ = 0.0
        self.last_refit_seconds_ = 0.0
        self._head = 0
        self._since_refit = 0
        self._ybar = 0.0
        self._scaled = np.zeros((w, d))  # X_ / (sqrt(2) * length_scales)
        self._K = np.zeros((w, w))  # K/s2 + lam*I in slot order (first n_obs_ slots valid)
        self._L = np.zeros((0, 0), order="F")  # its lower Cholesky factor (n_obs_ x n_obs_)
        self._beta = np.zeros(0)  # L^-1 (y - ybar)
        self._diff = np.zeros((w, d))
        self._neg_ones = -np.ones(d)
        self._ones = np.ones(w)
        self._shape = (d,)
        self._set_hyperparameters(s2, ls, noise)
        self._ready = True
        return self

    def _set_hyperparameters(self, s2: float, ls: FloatArray, noise: float) -> None:
        self.signal_variance_ = float(s2)
        self.length_scales_ = np.array(ls, dtype=float)
        self.noise_variance_ = float(noise)
        self._inv_ls = 1.0 / (math.sqrt(2.0) * self.length_scales_)
        self._c = 1.0 + self.noise_variance_ / self.signal_variance_
        self._prior_std = math.sqrt(self.signal_variance_)
        n = self.n_obs_
        _mul(self.X_, self._inv_ls, self._scaled)
        if n == 0:
            return
        Z = self._scaled[:n]
        diff = Z[:, None, :] - Z[None, :, :]
        diff *= diff
        Kn = diff.reshape(n * n, -1).dot(self._neg_ones).reshape(n, n)
        np.exp(Kn, out=Kn)
        _flush_tiny(Kn)
        Kn.flat[:: n + 1] = self._c
        self._K[:n, :n] = Kn

    @property
    def theta_(self) -> FloatArray:
        """Current hyper-parameters as ``log([s2, l_1..l_d, noise])``."""
        return np.log(
            np.concatenate(([self.signal_variance_], self.length_scales_, [self.noise_variance_]))
        )

    # ------------------------------------------------------------------ data

    def fit(self, X: npt.ArrayLike, y: npt.ArrayLike) -> SlidingWindowGP:
        """Reset and load the last ``window`` finite rows of ``(X, y)``.

        Non-finite rows are skipped and counted in ``n_rejected_``. The hyper-parameters are
        refitted if the ``refit_every`` schedule is due; :meth:`refit` forces it.
        """
        self.reset()
        Xa = np.asarray(X, dtype=float)
        ya = np.asarray(y, dtype=float)
        if Xa.ndim != 2 or Xa.shape[1] != self.n_features:
            raise ConfigError(f"X must have shape (n, {self.n_features}), got {Xa.shape}")
        if ya.shape != (Xa.shape[0],):
            raise ConfigError(f"y must have shape ({Xa.shape[0]},), got {ya.shape}")
        ok = np.isfinite(Xa).all(axis=1) & np.isfinite(ya)
        self.n_rejected_ = int((~ok).sum())
        Xa, ya = Xa[ok][-self.window :], ya[ok][-self.window :]
        n = ya.size
        self.X_[:n] = Xa
        self.y_[:n] = ya
        self.n_obs_ = n
        self.n_seen_ = n
        self._head = n % self.window
        self._since_refit = n
        self._set_hyperparameters(self.signal_variance_, self.length_scales_, self.noise_variance_)
        if not self._maybe_refit():
            self._factorize()
        return self

    def update(self, x: npt.ArrayLike, y: float) -> SlidingWindowGP:
        """Add the observation ``(x, y)``, dropping the oldest one when the window is full.

        A non-finite ``x`` or ``y`` (a faulty sensor) is skipped and counted in
        ``n_rejected_``; a wrongly shaped ``x`` is a programming error (ConfigError).
        """
        if not self._ready:
            self.reset()
        xa = np.asarray(x, dtype=float)
        if xa.shape != self._shape:
            raise ConfigError(f"x must have shape ({self.n_features},), got {xa.shape}")
        yv = float(y)
        if not (math.isfinite(yv) and math.isfinite(xa.dot(self._neg_ones))):
            self.n_rejected_ += 1
            return self
        xs = xa * self._inv_ls
        b = self._kernel_unit(xs)
        j = self._head
        K = self._K
        K[j] = b
        K[:, j] = b
        K[j, j] = self._c
        self.X_[j] = xa
        self._scaled[j] = xs
        self.y_[j] = yv
        if self.n_obs_ < self.window:
            self.n_obs_ += 1
        self._head = j + 1 if j + 1 < self.window else 0
        self.n_seen_ += 1
        self._since_refit += 1
        if not (self._since_refit >= self.refit_every > 0 and self._maybe_refit()):
            self._factorize()
        return self

    def update_predict(self, x: npt.ArrayLike, y: float) -> tuple[float, float]:
        """:meth:`update` with ``(x, y)``, then :meth:`predict` at the same ``x``.

        The controller's per-step call: the kernel row of ``x`` is the Gram row just written,
        so it is not computed twice.
        """
        seen = self.n_seen_ if self._ready else -1
        self.update(x, y)
        if self.n_seen_ == seen:  # rejected (non-finite): predict says what that means
            return self.predict(x)
        n = self.n_obs_
        j = self._head - 1 if self._head else self.window - 1
        k = self._K[j, :n].copy()
        k[j] = 1.0  # the Gram diagonal holds 1 + noise/s2; the kernel itself is 1 at x
        v = dtrtrs(self._L, k, lower=1)[0]
        var = 1.0 - v.dot(v)
        mean = self._ybar + float(v.dot(self._beta))
        return mean, self._prior_std * math.sqrt(var) if var > 0.0 else 0.0

    def _kernel_unit(self, xs: FloatArray) -> FloatArray:
        # exp(-|x_i - x|^2 / (2 l^2)) against every slot (empty slots give finite junk that is
        # never read). Positional out= and ndarray.dot are measurably cheaper than the
        # keyword / @ forms at this size.
        diff = self._diff
        _sub(self._scaled, xs, diff)
        _mul(diff, diff, diff)
        r = diff.dot(self._neg_ones)
        return _flush_tiny(_exp(r, r))

    def _factorize(self) -> None:
        n = self.n_obs_
        # y_ is zero in empty slots, so the dot is the window sum (no running sum to drift).
        self._ybar = self.y_.dot(self._ones) / n
        # K is symmetric, so its transpose is the Fortran-ordered view LAPACK wants (no copy).
        Kn = self._K.T if n == self.window else self._K[:n, :n].T
        L, info = dpotrf(Kn, lower=1, clean=0)
        if info:
            L, self.jitter_ = _cholesky(Kn)
            self.n_jittered_ += 1
        else:
            self.jitter_ = 0.0
        self._L = L
        yc = self.y_[:n] - self._ybar
        self._beta = dtrtrs(L, yc, lower=1)[0]

    # ------------------------------------------------------------------ prediction

    def predict(self, x: npt.ArrayLike) -> tuple[float, float]:
        """Posterior mean and standard deviation of the latent function at one point.

        A non-finite ``x`` gives NaN (the caller decides what a broken state means).
        """
        if not self._ready:
            self.reset()
        xa = np.asarray(x, dtype=float)
        if xa.shape != self._shape:
            raise ConfigError(f"x must have shape ({self.n_features},), got {xa.shape}")
        n = self.n_obs_
        if n == 0:
            return (0.0, self._prior_std) if math.isfinite(xa.dot(xa)) else (math.nan, math.nan)
        k = self._kernel_unit(xa * self._inv_ls)
        v = dtrtrs(self._L, k if n == self.window else k[:n], lower=1)[0]
        var = 1.0 - v.dot(v)
        mean = self._ybar + float(v.dot(self._beta))
        if var > 0.0:
            return mean, self._prior_std * math.sqrt(var)
        return mean, 0.0 if var <= 0.0 else math.nan

    def predict_batch(self, X: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Posterior means and standard deviations at the rows of ``X`` (shape (q, d))."""
        if not self._ready:
            self.reset()
        Q = np.asarray(X, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.n_features:
            raise ConfigError(f"X must have shape (q, {self.n_features}), got {Q.shape}")
        n = self.n_obs_
        if n == 0:
            ok = np.isfinite(Q).all(axis=1)
            return np.where(ok, 0.0, np.nan), np.where(ok, self._prior_std, np.nan)
        diff = (Q * self._inv_ls)[:, None, :] - self._scaled[None, :n, :]
        diff *= diff
        Ks = _flush_tiny(
            np.exp(diff.reshape(-1, self.n_features).dot(self._neg_ones)).reshape(-1, n)
        )
        V = dtrtrs(self._L, Ks.T, lower=1)[0]  # L^-1 k_q for every query q (columns)
        means = self._ybar + self._beta.dot(V)
        var = 1.0 - np.einsum("iq,iq->q", V, V)
        return means, self._prior_std * np.sqrt(np.maximum(var, 0.0))

    # ------------------------------------------------------------------ hyper-parameters

    def log_marginal_likelihood(
        self, theta: npt.ArrayLike | None = None, eval_gradient: bool = False
    ) -> float | tuple[float, FloatArray]:
        """Log marginal likelihood of the centred window targets under ``theta``.

        ``theta = log([s2, l_1..l_d, noise])`` (default: the current values), the ordering
        and log-space of scikit-learn's ``ConstantKernel * RBF + WhiteKernel``. With
        ``eval_gradient`` the gradient with respect to ``theta`` is returned too.
        """
        if not self._ready:
            self.reset()
        th = self.theta_ if theta is None else np.asarray(theta, dtype=float)
        if th.shape != (self.n_features + 2,):
            raise ConfigError(f"theta must have shape ({self.n_features + 2},), got {th.shape}")
        X, yc = self._centred_window()
        value, grad = _lml(th, _sq_differences(X), yc, eval_gradient)
        return (value, grad) if eval_gradient else value

    def _centred_window(self) -> tuple[FloatArray, FloatArray]:
        n = self.n_obs_
        y = self.y_[:n]
        return self.X_[:n], y - (y.mean() if n else 0.0)

    def _log_bounds(self) -> tuple[FloatArray, FloatArray]:
        d = self.n_features
        s_lo, s_hi = self.signal_variance_bounds
        l_lo, l_hi = self.length_scale_bounds
        n_lo, n_hi = self.noise_variance_bounds
        return np.log([s_lo, *[l_lo] * d, n_lo]), np.log([s_hi, *[l_hi] * d, n_hi])

    def refit(self) -> SlidingWindowGP:
        """Maximize the log marginal likelihood now (L-BFGS-B in log-space, warm start from
        the current values, within the bounds), then refactorize. Keeps the current values if
        the optimizer does not improve on them."""
        if not self._ready:
            self.reset()
        t0 = time.perf_counter()
        self._since_refit = 0
        if self.n_obs_ >= 2:
            X, yc = self._centred_window()
            R = _sq_differences(X)
            lo, hi = self._log_bounds()
            theta0 = np.clip(self.theta_, lo, hi)

            def objective(th: FloatArray) -> tuple[float, FloatArray]:
                value, grad = _lml(th, R, yc, True)
                if not math.isfinite(value):
                    return 1e300, np.zeros_like(th)
                return -value, -grad

            start = objective(theta0)[0]
            res = minimize(
                objective,
                theta0,
                jac=True,
                method="L-BFGS-B",
                bounds=list(zip(lo, hi, strict=True)),
                options={"maxiter": self.refit_max_iter},
                callback=self._deadline(t0),
            )
            self.n_refits_ += 1
            if np.isfinite(res.x).all() and float(res.fun) < start:
                th = np.clip(res.x, lo, hi)
                self._set_hyperparameters(math.exp(th[0]), np.exp(th[1:-1]), math.exp(th[-1]))
        if self.n_obs_:
            self._factorize()
        self.last_refit_seconds_ = time.perf_counter() - t0
        return self

    def _deadline(self, t0: float) -> Any:
        limit = self.refit_time_limit
        if limit is None:
            return None

        def stop_when_late(intermediate_result: Any) -> None:
            if time.perf_counter() - t0 > limit:
                raise StopIteration  # minimize returns its best iterate so far

        return stop_when_late

    def _maybe_refit(self) -> bool:
        if 0 < self.refit_every <= self._since_refit and self.n_obs_ >= self.refit_min_points:
            self.refit()
            return True
        return False


# Kernel values below this are set to 0. Products of such values land in the subnormal range,
# where x86 arithmetic is tens of times slower (measured: a whole update 50 % slower when a
# refit makes the time length scale short); 1e-100 is far below anything the noise resolves.
_TINY = 1e-100


def _flush_tiny(values: FloatArray) -> FloatArray:
    np.putmask(values, values < _TINY, 0.0)
    return values


def _sq_differences(X: FloatArray) -> FloatArray:
    diff = X[:, None, :] - X[None, :, :]
    return diff * diff


def _lml(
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
    Kf = s2 * _flush_tiny(np.exp(-0.5 * D.sum(axis=-1)))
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
