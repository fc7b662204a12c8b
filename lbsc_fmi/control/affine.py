"""A base class for control-affine problems (the CBF-CLF-Helper shape): write f, g, the
barriers and the CLF, and every controller of lbsc-fmi works on it.

The controller believes ``x' = f(x) + g(x) u + B d(x)`` with ``d`` the model error of the
learned channels (columns of B). A subclass sets ``input_names``, ``channel_names``,
``barriers``, ``clf``, ``u_min``, ``u_max``, ``H`` (the QP's input cost) and ``error_basis``
(B, n x q) and writes:

* ``state(y)``: the state x from the measured outputs (``y[..., i]`` indexing, so batches work);
* ``f(x)`` and ``g(x)``: drift ``(..., n)`` and input matrix ``(..., n, m)``, array-polymorphic
  over leading axes (rollouts evaluate them on batches of states);
* ``state_features(t, x)``: the GP input of each learned channel, ``(..., k)`` each, with ``t``
  broadcast to x's leading shape;
* ``measured_derivative(y)``: x' as measured (the learned error is ``B^+ (x'_measured - f - g u)``).

``measured_derivative_batch(Y)`` (rows of Y, for :meth:`model_error_batch`) defaults to a loop
over ``measured_derivative``; a problem with an array-polymorphic one overrides it.
``f_jacobian(x)`` (needed by relative-degree-2 barriers) defaults to central differences;
write it in closed form where you have it. ``reference_inputs`` (name -> ``u_ref(t, y)``) are the
reference inputs a scenario may name for the QP's input cost ``1/2 (u - u_ref)' H (u - u_ref)``
(:mod:`lbsc_fmi.scenario.reference`). A problem with bounded exogenous disturbances
``D w``, ``|w_i| <= w_max_i`` (known bounds, made robust against by every row) sets
``disturbance_basis`` (D, n x r) and ``disturbance_bound`` (w_max); one whose sensors state
their noise sets ``measurement_noise`` (a standard deviation per output, for a noise-aware GP:
``sensor_noise_aware``). :meth:`model` and
:meth:`rollout` are provided, and :meth:`model_error_batch` (the record's model errors in
one vectorized pass). :meth:`step_kernel` returns None: the controller assembles this
problem's rows in Python (a subclass with a compiled assembly overrides it, as ACC does).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.constraints import AffineModel, Barrier, ControlLyapunovFunction
from lbsc_fmi.control.problem import ErrorModel
from lbsc_fmi.numerics import matmul, matvec

if TYPE_CHECKING:
    from lbsc_fmi.control.kernel import StepKernel

__all__ = ["ControlAffineProblem"]

FloatArray = NDArray[np.float64]


class ControlAffineProblem:
    input_names: tuple[str, ...]
    channel_names: tuple[str, ...]
    barriers: tuple[Barrier, ...]
    clf: ControlLyapunovFunction
    u_min: FloatArray
    u_max: FloatArray
    H: FloatArray
    error_basis: FloatArray  # (n, q)
    disturbance_basis: FloatArray | None = None  # (n, r)
    disturbance_bound: FloatArray | None = None  # (r,)
    measurement_noise: FloatArray | None = None  # (n_y,): per output, for a noise-aware GP
    # reference inputs a scenario may name (``[reference_input] kind = "problem"``):
    # name -> u_ref(t, y), from the measurements
    reference_inputs: Mapping[str, Callable[[float, FloatArray], Any]] = {}

    # -- what a problem writes ---------------------------------------------------------------

    def state(self, y: FloatArray) -> FloatArray:
        raise NotImplementedError

    def f(self, x: FloatArray) -> FloatArray:
        raise NotImplementedError

    def g(self, x: FloatArray) -> FloatArray:
        raise NotImplementedError

    def state_features(self, t: FloatArray, x: FloatArray) -> list[FloatArray]:
        raise NotImplementedError

    def measured_derivative(self, y: FloatArray) -> FloatArray:
        raise NotImplementedError

    def measured_derivative_batch(self, Y: FloatArray) -> FloatArray:
        """x' as measured for every row of Y, ``(n, n_x)`` (a loop; override to vectorize)."""
        return np.array([self.measured_derivative(y) for y in Y], dtype=np.float64)

    def f_jacobian(self, x: FloatArray) -> FloatArray:
        """``df/dx`` at one state by central differences (override with the closed form)."""
        x = np.asarray(x, dtype=float)
        n = len(x)
        jac = np.empty((n, n))
        for j in range(n):
            step = 1e-6 * max(1.0, abs(float(x[j])))
            up, down = x.copy(), x.copy()
            up[j] += step
            down[j] -= step
            jac[:, j] = (self.f(up) - self.f(down)) / (2.0 * step)
        return jac

    # -- what every controller uses ----------------------------------------------------------

    @functools.cached_property
    def error_map(self) -> FloatArray:
        """A left inverse of B: the channel errors from x' residuals (computed once)."""
        inverse: FloatArray = np.asarray(np.linalg.pinv(self.error_basis), dtype=np.float64)
        return inverse

    def model(self, y: FloatArray) -> AffineModel:
        x = self.state(y)
        return AffineModel.from_parts(
            self.f(x),
            self.g(x),
            self.error_basis,
            self.f_jacobian(x),
            self.disturbance_basis,
            self.disturbance_bound,
        )

    def features(self, t: float, y: FloatArray) -> list[FloatArray]:
        x = self.state(y)
        return self.state_features(np.full(x.shape[:-1], t), x)

    def model_error_batch(self, Y: FloatArray, U: FloatArray) -> FloatArray:
        """``model_error`` of every row of Y (n, n_y) against U (n, m), ``(n, q)``: one pass
        of the batch f and g (array-polymorphic by this class's contract)."""
        X = self.state(Y)
        G = np.broadcast_to(self.g(X), (len(X), X.shape[1], U.shape[1]))
        residual = self.measured_derivative_batch(Y) - self.f(X) - matvec(G, U[:, None, :])
        errors: FloatArray = matmul(residual, self.error_map.T)
        return errors

    def step_kernel(
        self, c_delta: float, margins: Sequence[float], smoothing: float
    ) -> StepKernel | None:
        """No compiled constraint assembly for a generic problem: None (the controller
        assembles the rows with Barrier.row and ControlLyapunovFunction.row)."""
        return None

    def rollout(
        self,
        t: float,
        y: FloatArray,
        controls: FloatArray,
        dt: float,
        error_model: ErrorModel | None,
    ) -> FloatArray:
        """Explicit Euler on the nominal model (+ the learned mean) from the measured state."""
        n_seq, steps, _ = controls.shape
        x0 = self.state(y)
        out = np.empty((n_seq, steps + 1, len(x0)))
        x = np.broadcast_to(x0, (n_seq, len(x0))).copy()
        out[:, 0] = x
        basis = self.error_basis
        for k in range(steps):
            g = np.broadcast_to(self.g(x), (n_seq, *basis.shape[:1], controls.shape[2]))
            dx: Any = self.f(x) + np.einsum("snm,sm->sn", g, controls[:, k])
            if error_model is not None:
                times = np.full(n_seq, t + k * dt)
                for j, feats in enumerate(self.state_features(times, x)):
                    dx = dx + np.outer(error_model(j, k, feats), basis[:, j])
            x = x + dt * dx
            out[:, k + 1] = x
        return out
