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
iterations, ``refit_max_evaluations`` evaluations checked when an iteration ends and
``refit_max_line_search`` steps per line search: SciPy's maxiter, maxfun and maxls).
With a full window of 30 and 2-3 features one refit takes about 2 ms (6 ms at
most measured), well inside the 20 ms control period -- except the first L-BFGS-B call of a
process, which loads code lazily (~1 s; warm up before a run); ``refit_every`` schedules it
inside :meth:`SlidingWindowGP.update` (0: only on request; ``hold=True`` leaves a due refit
to the caller, as the learners' per-step budget does), ``refit_time_limit`` caps it.

Modules: :mod:`.window` (:class:`SlidingWindowGP`: the window, the Gram matrix update, the
Cholesky factorization and prediction), :mod:`.kernel` (the kernel, the jittered Cholesky
factorization and the log marginal likelihood with its gradient), :mod:`.fit` (the
L-BFGS-B refit of the hyper-parameters), :mod:`.params` (the constructor's argument checks),
:mod:`.compiled` (:class:`CompiledWindowGP`: the same API with everything in C, the extension
``_cwindow``: the factorization written out, and the refit too, ``lbsc_fmi/native/gp_refit.c``
on SciPy's L-BFGS-B algorithm translated to C, ``lbsc_fmi/native/lbfgsb.c``, so its results
are the same bits on every CPU; ``core="compiled"``). Its timing: :mod:`lbsc_fmi.bench.gp`
(measured here: a refit 0.33 ms median in C against 3.3 ms in SciPy).
"""

from typing import TYPE_CHECKING, Any

from lbsc_fmi.control.gp.window import SlidingWindowGP

if TYPE_CHECKING:
    from lbsc_fmi.control.gp.compiled import CompiledWindowGP

__all__ = ["CompiledWindowGP", "SlidingWindowGP"]


def __getattr__(name: str) -> Any:
    # CompiledWindowGP needs the C extension; importing it lazily keeps this package (and the
    # reference core) importable where the extension is not built.
    if name == "CompiledWindowGP":
        from lbsc_fmi.control.gp.compiled import CompiledWindowGP

        return CompiledWindowGP
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
