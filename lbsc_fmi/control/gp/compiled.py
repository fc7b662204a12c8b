""":class:`CompiledWindowGP`: :class:`~lbsc_fmi.control.gp.SlidingWindowGP`'s API with the
per-step work (window update, Gram row, Cholesky factorization, prediction) in the C type
:class:`lbsc_fmi.control.gp._cwindow.Window`.

Why: the controller's per-step GP call is dominated by NumPy dispatch overhead in the
reference; the C type does the same arithmetic in the same order (agreement to rounding,
tests/test_gp_compiled.py). The hyper-parameter refit is C too (``Window.refit``,
``lbsc_fmi/native/gp_refit.c``): the reference's log marginal likelihood and SciPy's own
L-BFGS-B algorithm (``lbsc_fmi/native/lbfgsb.c``), so both implementations refit to the same
hyper-parameters up to rounding, and nothing in the compiled GP uses BLAS, LAPACK or NumPy:
its results are the same bits on every CPU (README, "Reproducibility").
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from lbsc_fmi.control.gp._cwindow import Window
from lbsc_fmi.control.gp.codes import UpdateResult
from lbsc_fmi.control.gp.kernel import FloatArray
from lbsc_fmi.control.gp.params import WindowParams
from lbsc_fmi.errors import ConfigError

__all__ = ["CompiledWindowGP"]


class CompiledWindowGP(WindowParams):
    """Sliding-window GP regression with the per-step core in C; parameters, attributes and
    methods as :class:`~lbsc_fmi.control.gp.SlidingWindowGP` (see there).

    Beyond that API: ``core_`` is the C :class:`~lbsc_fmi.control.gp._cwindow.Window`
    (ChannelLearners calls it directly). :meth:`reset` keeps the same ``core_`` object as long
    as ``n_features``, ``window``, ``refit_every`` and ``refit_min_points`` are unchanged;
    the latter two are read into C at :meth:`reset`.
    """

    # ------------------------------------------------------------------ state

    def reset(self) -> CompiledWindowGP:
        """Forget all observations and return to the initial hyper-parameters."""
        d, w, s2, ls, noise = self._validated()
        core: Window | None = getattr(self, "core_", None)
        key = (d, w, int(self.refit_every), int(self.refit_min_points))
        if core is None or (core.d, core.w, core.refit_every, core.refit_min_points) != key:
            self.core_ = Window(*key)
        else:
            core.reset()
        self.n_refits_ = 0
        self.last_refit_seconds_ = 0.0
        self.last_refit_: tuple[bool, float, float, int, int, int] | None = None
        self._set_hyperparameters(s2, ls, noise)
        self._ready = True
        return self

    def _set_hyperparameters(self, s2: float, ls: FloatArray, noise: float) -> None:
        """Store the values and push them into C (Gram matrix recomputed, refactorized)."""
        self.signal_variance_ = float(s2)
        self.length_scales_ = np.array(ls, dtype=float)
        self.noise_variance_ = float(noise)
        self.core_.set_hyperparameters(
            self.signal_variance_, self.length_scales_.tolist(), self.noise_variance_
        )

    @property
    def X_(self) -> FloatArray:
        """The window inputs in slot order (a copy; the first ``n_obs_`` rows are filled)."""
        return np.frombuffer(self.core_.export()[0]).reshape(self.core_.w, self.core_.d).copy()

    @property
    def y_(self) -> FloatArray:
        """The window targets in slot order (a copy; zero in empty slots)."""
        return np.frombuffer(self.core_.export()[1]).copy()

    @property
    def n_obs_(self) -> int:
        return int(self.core_.n_obs)

    @property
    def n_seen_(self) -> int:
        return int(self.core_.n_seen)

    @property
    def n_rejected_(self) -> int:
        return int(self.core_.n_rejected)

    @property
    def n_jittered_(self) -> int:
        return int(self.core_.n_jittered)

    @property
    def jitter_(self) -> float:
        return float(self.core_.jitter)

    # ------------------------------------------------------------------ data

    def fit(self, X: npt.ArrayLike, y: npt.ArrayLike) -> CompiledWindowGP:
        """Reset and load the last ``window`` finite rows of ``(X, y)`` (non-finite rows
        skipped and counted); refit if the ``refit_every`` schedule is due."""
        self.reset()
        Xa = np.asarray(X, dtype=float)
        ya = np.asarray(y, dtype=float)
        if Xa.ndim != 2 or Xa.shape[1] != self.n_features:
            raise ConfigError(f"X must have shape (n, {self.n_features}), got {Xa.shape}")
        if ya.shape != (Xa.shape[0],):
            raise ConfigError(f"y must have shape ({Xa.shape[0]},), got {ya.shape}")
        ok = np.isfinite(Xa).all(axis=1) & np.isfinite(ya)
        Xw = np.ascontiguousarray(Xa[ok][-self.window :])
        yw = np.ascontiguousarray(ya[ok][-self.window :])
        self.core_.load(Xw, yw, int((~ok).sum()))
        if not self._maybe_refit():
            self.core_.factorize()
        return self

    def update(self, x: Sequence[float] | FloatArray, y: float) -> CompiledWindowGP:
        """Add ``(x, y)``, dropping the oldest observation when the window is full; a
        non-finite ``x`` or ``y`` is skipped and counted in ``n_rejected_``."""
        if not self._ready:
            self.reset()
        if self.core_.update(x, y) == UpdateResult.REFIT_DUE:
            self.refit()
        return self

    def update_predict(
        self, x: Sequence[float] | FloatArray, y: float, *, hold: bool = False
    ) -> tuple[float, float]:
        """:meth:`update` with ``(x, y)``, then :meth:`predict` at the same ``x`` (the kernel
        row of ``x`` is the Gram row just written). ``hold``: a due scheduled refit is not
        run; the window is factorized with the current values and :attr:`refit_due` stays
        True for the caller."""
        if not self._ready:
            self.reset()
        out: tuple[float, float] | None = self.core_.update_predict(x, y)
        if out is None:  # the refit schedule is due: refit, then predict with the new values
            if hold:
                self.hold_refit()
            else:
                self.refit()
            return self.core_.predict(x)  # type: ignore[no-any-return,unused-ignore]
        return out

    # ------------------------------------------------------------------ prediction

    def predict(self, x: Sequence[float] | FloatArray) -> tuple[float, float]:
        """Posterior mean and standard deviation of the latent function at one point
        (NaN for a non-finite ``x``)."""
        if not self._ready:
            self.reset()
        return self.core_.predict(x)  # type: ignore[no-any-return,unused-ignore]

    def predict_batch(self, X: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Posterior means and standard deviations at the rows of ``X`` (shape (q, d))."""
        if not self._ready:
            self.reset()
        Q = np.asarray(X, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.n_features:
            raise ConfigError(f"X must have shape (q, {self.n_features}), got {Q.shape}")
        means, stds = self.core_.predict_batch(np.ascontiguousarray(Q))
        return np.frombuffer(means).copy(), np.frombuffer(stds).copy()

    # ------------------------------------------------------------------ hyper-parameters

    def _centred_window(self) -> tuple[FloatArray, FloatArray]:
        # The same arrays (bit for bit) and the same NumPy mean as the reference's, so the
        # refit sees identical numbers.
        core = self.core_
        Xb, yb = core.export()
        n = core.n_obs
        X = np.frombuffer(Xb).reshape(core.w, core.d)[:n]
        y = np.frombuffer(yb)[:n]
        return X, y - (y.mean() if n else 0.0)

    def refit(self) -> CompiledWindowGP:
        """Maximize the log marginal likelihood now (L-BFGS-B in log-space, warm start from
        the current values, within the bounds, in C), then refactorize; keeps the current
        values if the optimizer does not improve on them. ``last_refit_`` holds what the
        optimizer did: (improved, LML at the start, LML at the end, iterations, evaluations,
        L-BFGS-B status)."""
        if not self._ready:
            self.reset()
        t0 = time.perf_counter()
        core = self.core_
        if core.n_obs >= 2:
            self.n_refits_ += 1
        bounds = (
            *self.signal_variance_bounds,
            *self.length_scale_bounds,
            *self.noise_variance_bounds,
        )
        limit = self.refit_time_limit or 0.0
        self.last_refit_ = core.refit(
            bounds,
            int(self.refit_max_iter),
            float(limit),
            int(self.refit_max_evaluations),
            int(self.refit_max_line_search),
        )
        if self.last_refit_[0]:
            self.signal_variance_ = float(core.s2)
            self.length_scales_ = np.array(core.length_scales, dtype=float)
            self.noise_variance_ = float(core.noise)
        self.last_refit_seconds_ = time.perf_counter() - t0
        return self

    @property
    def refit_due(self) -> bool:
        """Whether the ``refit_every`` schedule asks for a refit now."""
        core = self.core_
        return 0 < self.refit_every <= core.since_refit and core.n_obs >= self.refit_min_points

    def hold_refit(self) -> None:
        """Factorize the window with the current values where an update left it for a due
        refit (the schedule stays due)."""
        self.core_.factorize()

    def _maybe_refit(self) -> bool:
        if self.refit_due:
            self.refit()
            return True
        return False
