"""What a controller needs to know about a plant: the interface every control problem offers.

The library's controllers (LBSC, CBF-CLF-QP, GPAS) are written against this protocol only;
the problems of :mod:`lbsc_fmi.problems` are instances, and
:class:`~lbsc_fmi.control.affine.ControlAffineProblem` is a base to write one from f, g, h, V.

Two optional methods a problem may add (looked up with ``getattr``, so a user's problem need
not have them): ``model_error_batch(Y, U) -> (n, q)``, the model errors of many samples in one
vectorized pass (:func:`model_errors` uses it, else loops over :func:`model_error`), and
``step_kernel(c_delta, margins, smoothing)``, a compiled constraint assembly
(:class:`~lbsc_fmi.control.kernel.StepKernel`, or None: the rows are then assembled in Python).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.constraints import AffineModel, Barrier, ControlLyapunovFunction
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.numerics import matvec

__all__ = ["ControlProblem", "ErrorModel", "model_error", "model_errors"]

FloatArray = NDArray[np.float64]

#: ``error_model(channel, step, features (N, k)) -> mean (N,)``: the learned model error that
#: a rollout adds at prediction step ``step``.
ErrorModel = Callable[[int, int, FloatArray], FloatArray]


class ControlProblem(Protocol):
    """A control-affine plant seen through its measured outputs ``y`` (a flat array)."""

    input_names: tuple[str, ...]
    channel_names: tuple[str, ...]  # learned model-error channels
    barriers: tuple[Barrier, ...]
    clf: ControlLyapunovFunction

    @property
    def error_map(self) -> FloatArray:
        """(q, n) a left inverse of B: channel errors from x' residuals."""
        ...

    u_min: FloatArray  # (m,)
    u_max: FloatArray  # (m,)
    H: FloatArray  # (m, m) input cost of the QP

    def state(self, y: FloatArray) -> FloatArray:
        """The controller's state x from the measured outputs."""
        ...

    def model(self, y: FloatArray) -> AffineModel:
        """The nominal model (f, g, B, J_f) at the measured outputs."""
        ...

    def features(self, t: float, y: FloatArray) -> list[FloatArray]:
        """The GP input of each learned channel at time t."""
        ...

    def measured_derivative(self, y: FloatArray) -> FloatArray:
        """The state derivative x' as measured (e.g. accelerations from the sensors)."""
        ...

    def rollout(
        self,
        t: float,
        y: FloatArray,
        controls: FloatArray,
        dt: float,
        error_model: ErrorModel | None,
    ) -> FloatArray:
        """Predicted states (N, steps + 1, n) for control sequences (N, steps, m)."""
        ...


def model_error(
    problem: ControlProblem, model: AffineModel, y: FloatArray, u: FloatArray
) -> FloatArray:
    """The model error per learned channel: ``B^+ (x'_measured - f - g u)``."""
    residual = problem.measured_derivative(y) - model.f - matvec(model.g, u)
    error: FloatArray = matvec(problem.error_map, residual)
    return error


def model_errors(problem: ControlProblem | Any, Y: FloatArray, U: FloatArray) -> FloatArray:
    """The model error per learned channel of many samples, ``(n, q)``: row k is
    ``model_error(problem, problem.model(Y[k]), Y[k], U[k])``.

    One vectorized pass through ``problem.model_error_batch(Y, U)`` when the problem has it
    (the built-in problems and every :class:`~lbsc_fmi.control.affine.ControlAffineProblem`),
    else a loop over the rows: a whole run's record costs milliseconds instead of a model
    evaluation per sample.
    """
    Y = np.asarray(Y, dtype=np.float64)
    U = np.asarray(U, dtype=np.float64)
    if Y.ndim != 2:
        raise ConfigError(f"Y: expected an (n, n_y) array of outputs, got shape {Y.shape}")
    if U.ndim != 2 or U.shape[0] != Y.shape[0]:
        raise ConfigError(f"U: expected an ({Y.shape[0]}, m) array of inputs, got shape {U.shape}")
    q = len(problem.channel_names)
    batch = getattr(problem, "model_error_batch", None)
    if batch is not None:
        out: FloatArray = np.asarray(batch(Y, U), dtype=np.float64).reshape(len(Y), q)
        return out
    out = np.empty((len(Y), q))
    for k in range(len(Y)):
        out[k] = model_error(problem, problem.model(Y[k]), Y[k], U[k])
    return out
