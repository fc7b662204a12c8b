"""The sliding window of :class:`SlidingWindowGP`: the circular buffer, the Gram matrix kept
up to date one row and column per observation, its Cholesky factor (every update) and the
predictions; the refit is :mod:`.fit`'s (see :mod:`lbsc_fmi.control.gp`)."""

from __future__ import annotations

import math
import time

import numpy as np
import numpy.typing as npt
from scipy.linalg.lapack import dpotrf, dtrtrs

from lbsc_fmi.control.gp.kernel import (
    FloatArray,
    cholesky,
    flush_tiny,
)
from lbsc_fmi.control.gp.params import WindowParams
from lbsc_fmi.errors import ConfigError

_sub, _mul, _exp = np.subtract, np.multiply, np.exp


class SlidingWindowGP(WindowParams):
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
    refit_max_evaluations, refit_max_line_search:
        Objective evaluations after which a refit stops when its iteration ends, and
        line-search steps per iteration (SciPy's ``maxfun`` and ``maxls``): with
        ``refit_max_iter`` they bound a refit's cost, deterministically.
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
        flush_tiny(Kn)
        Kn.flat[:: n + 1] = self._c
        self._K[:n, :n] = Kn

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

    def update(self, x: npt.ArrayLike, y: float, *, hold: bool = False) -> SlidingWindowGP:
        """Add the observation ``(x, y)``, dropping the oldest one when the window is full.

        ``hold``: a due scheduled refit is not run; the window is factorized with the current
        hyper-parameters and the schedule stays due (:attr:`refit_due`) for the caller.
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
        if hold or not (self._since_refit >= self.refit_every > 0 and self._maybe_refit()):
            self._factorize()
        return self

    @property
    def refit_due(self) -> bool:
        """Whether the ``refit_every`` schedule asks for a refit now."""
        return 0 < self.refit_every <= self._since_refit and self.n_obs_ >= self.refit_min_points

    def update_predict(
        self, x: npt.ArrayLike, y: float, *, hold: bool = False
    ) -> tuple[float, float]:
        """:meth:`update` with ``(x, y)`` (and ``hold``), then :meth:`predict` at the same ``x``.

        The controller's per-step call: the kernel row of ``x`` is the Gram row just written,
        so it is not computed twice.
        """
        seen = self.n_seen_ if self._ready else -1
        self.update(x, y, hold=hold)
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
        return flush_tiny(_exp(r, r))

    def _factorize(self) -> None:
        n = self.n_obs_
        # y_ is zero in empty slots, so the dot is the window sum (no running sum to drift).
        self._ybar = self.y_.dot(self._ones) / n
        # K is symmetric, so its transpose is the Fortran-ordered view LAPACK wants (no copy).
        Kn = self._K.T if n == self.window else self._K[:n, :n].T
        L, info = dpotrf(Kn, lower=1, clean=0)
        if info:
            L, self.jitter_ = cholesky(Kn)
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
        Ks = flush_tiny(
            np.exp(diff.reshape(-1, self.n_features).dot(self._neg_ones)).reshape(-1, n)
        )
        V = dtrtrs(self._L, Ks.T, lower=1)[0]  # L^-1 k_q for every query q (columns)
        means = self._ybar + self._beta.dot(V)
        var = 1.0 - np.einsum("iq,iq->q", V, V)
        return means, self._prior_std * np.sqrt(np.maximum(var, 0.0))

    # ------------------------------------------------------------------ hyper-parameters

    def _centred_window(self) -> tuple[FloatArray, FloatArray]:
        n = self.n_obs_
        y = self.y_[:n]
        return self.X_[:n], y - (y.mean() if n else 0.0)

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
            th = self._optimized_theta(X, yc, t0)
            if th is not None:
                self._set_hyperparameters(math.exp(th[0]), np.exp(th[1:-1]), math.exp(th[-1]))
        if self.n_obs_:
            self._factorize()
        self.last_refit_seconds_ = time.perf_counter() - t0
        return self

    def _maybe_refit(self) -> bool:
        if self.refit_due:
            self.refit()
            return True
        return False
