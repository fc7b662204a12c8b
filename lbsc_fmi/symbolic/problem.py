""":class:`SymbolicProblem`: a :class:`~lbsc_fmi.symbolic.model.SymbolicModel` as a control
problem every controller runs: NumPy callables for the reference path, a generated and
compiled C kernel for the compiled core (built-in speed) and for the native controller FMU.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.affine import ControlAffineProblem
from lbsc_fmi.control.constraints import Barrier, ControlLyapunovFunction
from lbsc_fmi.control.kernel import StepKernel, checked_kernel_parameters
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.symbolic.model import Derived, SymbolicModel
from lbsc_fmi.symbolic.numeric import vector_function

__all__ = ["SymbolicProblem"]

FloatArray = NDArray[np.float64]


def _columns(a: FloatArray) -> list[FloatArray]:
    return [a[..., i] for i in range(a.shape[-1])]


class SymbolicProblem(ControlAffineProblem):
    """The problem of ``model``; ``kernel_dir_`` (after :meth:`step_kernel`): the folder of
    its generated C kernel."""

    def __init__(self, model: SymbolicModel) -> None:
        d = Derived.of(model)
        self.derived = d
        n, values = len(d.x), dict(model.parameters)
        self.input_names = (model.input_name,)
        self.channel_names = tuple(ch.name for ch in model.channels)
        self.u_min = np.array([float(model.u_min)])
        self.u_max = np.array([float(model.u_max)])
        self.H = np.array([[float(model.H)]])
        self.error_basis = np.array([list(ch.column) for ch in model.channels], dtype=float).T
        if model.disturbance_basis is not None:
            self.disturbance_basis = np.array(model.disturbance_basis, dtype=float)
            self.disturbance_bound = np.array(model.disturbance_bound, dtype=float)
        self._state = vector_function(d.state_of, d.y, values)
        self._f = vector_function(d.f, d.x, values)
        self._g = vector_function(d.g, d.x, values)
        self._jacobian = vector_function([e for row in d.jacobian for e in row], d.x, values)
        self._derivative = vector_function(d.derivative, d.y, values)
        self._features = [vector_function(f, [model.time, *d.x], values) for f in d.features]
        self.barriers = tuple(
            self._barrier(b, d.h[i], d.grad_h[i], d.hess_h[i], values, n)
            for i, b in enumerate(model.barriers)
        )
        V = vector_function([d.V], d.x, values)
        grad_V = vector_function(d.grad_V, d.x, values)
        self.clf = ControlLyapunovFunction(
            model.clf.name,
            lambda x: V(*_columns(np.asarray(x, dtype=float)))[..., 0],
            lambda x: grad_V(*_columns(np.asarray(x, dtype=float))),
            rate=model.clf.rate,
        )
        self.kernel_dir_: Path | None = None

    def _barrier(
        self,
        spec: Any,
        h: Any,
        grad: Sequence[Any],
        hess: Sequence[Sequence[Any]] | None,
        values: dict[Any, float],
        n: int,
    ) -> Barrier:
        x = self.derived.x
        value = vector_function([h], x, values)
        gradient = vector_function(grad, x, values)
        hessian_fn = (
            None if hess is None else vector_function([e for row in hess for e in row], x, values)
        )

        def hessian(state: FloatArray) -> FloatArray:
            assert hessian_fn is not None
            return hessian_fn(*_columns(np.asarray(state, dtype=float))).reshape(n, n)

        return Barrier(
            spec.name,
            lambda state: value(*_columns(np.asarray(state, dtype=float)))[..., 0],
            lambda state: gradient(*_columns(np.asarray(state, dtype=float))),
            relative_degree=spec.relative_degree,
            alpha1=spec.alpha1,
            alpha2=spec.alpha2,
            hessian=None if hessian_fn is None else hessian,
        )

    # -- ControlAffineProblem ----------------------------------------------------------------

    def state(self, y: FloatArray) -> FloatArray:
        return self._state(*_columns(np.asarray(y, dtype=float)))

    def f(self, x: FloatArray) -> FloatArray:
        return self._f(*_columns(np.asarray(x, dtype=float)))

    def g(self, x: FloatArray) -> FloatArray:
        return self._g(*_columns(np.asarray(x, dtype=float)))[..., None]

    def f_jacobian(self, x: FloatArray) -> FloatArray:
        n = len(self.derived.x)
        return self._jacobian(*_columns(np.asarray(x, dtype=float))).reshape(n, n)

    def state_features(self, t: FloatArray, x: FloatArray) -> list[FloatArray]:
        columns = _columns(np.asarray(x, dtype=float))
        return [f(t, *columns) for f in self._features]

    def measured_derivative(self, y: FloatArray) -> FloatArray:
        return self._derivative(*_columns(np.asarray(y, dtype=float)))

    def measured_derivative_batch(self, Y: FloatArray) -> FloatArray:
        return self.measured_derivative(Y)

    # -- the compiled kernel -----------------------------------------------------------------

    def kernel_constants(
        self, c_delta: float, margins: Sequence[float], smoothing: float
    ) -> list[float]:
        """The generated kernel's constant vector (codegen.constant_names' order)."""
        model, d = self.derived.model, self.derived
        out = [float(c_delta), float(smoothing), *(float(m) for m in margins)]
        for b in self.barriers:
            out += [b.alpha1, b.alpha2]
        out.append(self.clf.rate)
        out += [float(model.parameters[p]) for p in d.p]
        out += self.error_map.reshape(-1).tolist()
        out += self.error_basis.reshape(-1).tolist()
        if self.disturbance_basis is not None and self.disturbance_bound is not None:
            out += self.disturbance_basis.reshape(-1).tolist()
            out += self.disturbance_bound.reshape(-1).tolist()
        return out

    def step_kernel(
        self, c_delta: float, margins: Sequence[float], smoothing: float
    ) -> StepKernel | None:
        """The generated C kernel (compiled on first use), or None without a C compiler (the
        rows are then assembled in Python)."""
        from lbsc_fmi.errors import BuildError
        from lbsc_fmi.symbolic.build import kernel_folder, load_kernel

        c, checked, s = checked_kernel_parameters(
            [b.name for b in self.barriers], c_delta, margins, smoothing
        )
        try:
            folder = kernel_folder(self.derived, self.error_map)
        except BuildError:
            return None
        self.kernel_dir_ = folder
        try:
            kernel: StepKernel = load_kernel(folder, self.kernel_constants(c, checked, s))
        except ValueError as exc:
            raise ConfigError(f"step_kernel: {exc}") from exc
        return kernel
