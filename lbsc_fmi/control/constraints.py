"""Robust control barrier functions (relative degree 1 and 2) and the robust ES-CLF.

The controller's belief at a state is control affine with a learned error:
``x' = f(x) + g(x) u + B d(x)``, ``d`` in the box ``mu +- c_delta sigma`` per learned channel
(paper eq. 5 and 8). Each constraint becomes one QP row ``A u + b <= slack``:

* barrier, relative degree 1 (paper eq. 12): ``L_f h + L_g h u + L_mu h - c_delta |L_sigma h|
  + alpha1 h >= 0``;
* barrier, relative degree 2 (SPEC reading 3, exponential/high-order CBF): with
  ``psi = L_f h + alpha1 h``, enforce ``psi' + alpha2 psi >= 0``, where the model error and u
  enter ``psi'`` through ``grad(L_f h) = J_f^T grad h + Hess h f``;
* ES-CLF (paper eq. 15): ``L_f V + L_g V u + L_mu V + c_delta |L_sigma V| + c V <= 0``.

The worst case of ``coef . d`` over the box is ``coef . mu -+ c_delta sum_j |coef_j| sigma_j``.

A problem may also state bounded exogenous disturbances, ``x' = ... + D w`` with
``|w_i| <= w_max_i`` (known bounds, not learned: e.g. the lead car's acceleration in ACC);
every row then takes the worst case ``-+ sum_i |coef . D_i| w_max_i`` too, whatever the
controller learns.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.numerics import dot, matvec, vecmat

__all__ = [
    "AffineModel",
    "Barrier",
    "ControlLyapunovFunction",
    "ErrorBound",
    "Row",
    "StateFunction",
]

FloatArray = NDArray[np.float64]
#: h(x) or V(x): a float for one state, an array for a batch of states (x[..., i] indexing).
StateFunction = Callable[[FloatArray], Any]
StateGradient = Callable[[FloatArray], FloatArray]


class AffineModel:
    """The nominal model evaluated at one state: ``x' = f + g u + B d``.

    Kept as one matrix ``[f | g | B]`` (n x (1 + m + q)) so that a row vector's Lie
    derivatives along all three come from one product (this runs every control step).
    """

    __slots__ = ("B", "D", "f", "f_jacobian", "fgB", "g", "m", "w_max")

    def __init__(
        self,
        fgB: FloatArray,
        m: int,
        f_jacobian: FloatArray | None = None,
        D: FloatArray | None = None,
        w_max: FloatArray | None = None,
    ) -> None:
        self.fgB = fgB
        self.m = m
        self.f = fgB[:, 0]
        self.g = fgB[:, 1 : 1 + m]
        self.B = fgB[:, 1 + m :]
        self.f_jacobian = f_jacobian  # (n, n); needed by relative-degree-2 barriers
        self.D = D  # (n, r) bounded exogenous disturbances, |w_i| <= w_max_i
        self.w_max = w_max

    @classmethod
    def from_parts(
        cls,
        f: FloatArray,
        g: FloatArray,
        B: FloatArray,
        f_jacobian: FloatArray | None = None,
        D: FloatArray | None = None,
        w_max: FloatArray | None = None,
    ) -> AffineModel:
        return cls(np.column_stack([f, g, B]), np.shape(g)[1], f_jacobian, D, w_max)

    def disturbance_spread(self, coef: FloatArray) -> float:
        """``sum_i |coef . D_i| w_max_i``: how far the disturbances can move ``coef . x'``."""
        if self.D is None or self.w_max is None:
            return 0.0
        return dot(np.abs(vecmat(coef, self.D)), self.w_max)


@dataclass(frozen=True)
class ErrorBound:
    """The learned model error per channel: ``mu +- c_delta sigma`` (paper eq. 8)."""

    mu: Sequence[float]  # (q,)
    sigma: Sequence[float]
    c_delta: float

    @classmethod
    def zero(cls, q: int) -> ErrorBound:
        return cls([0.0] * q, [0.0] * q, 0.0)

    def worst(self, coef: Sequence[float], sign: float, smoothing: float = 0.0) -> float:
        """``coef . mu + sign * c_delta * sum_j |coef_j| sigma_j``: the extreme of coef . d.

        ``smoothing`` s > 0 replaces ``|c|`` by ``c^2 / s`` where ``|c| < s`` (continuous, and
        ``|c|`` itself outside that band; below it by at most s / 4): for a CLF row, whose
        ``|L_sigma V|`` kink makes the admissible input jump by about 2 c_delta sigma / |L_g V|
        when L_sigma V changes sign; with ``c^2 / s`` the bound on the input divided by
        L_g V ~ c is continuous through 0. Never for a barrier."""
        total = 0.0
        spread = 0.0
        for c, mu, sigma in zip(coef, self.mu, self.sigma, strict=True):
            total += c * mu
            size = abs(c) if abs(c) >= smoothing else c * c / smoothing
            spread += size * sigma
        return total + sign * self.c_delta * spread


class Row(NamedTuple):
    """One QP row ``A u + b <= slack`` and the function value it came from."""

    A: list[float]  # (m,)
    b: float
    value: float  # h(x) for a barrier, V(x) for a CLF


class Barrier:
    """A safe set ``{x : h(x) >= 0}`` with a robust (GP-bounded) barrier condition.

    ``alpha1``/``alpha2`` are the gains of linear class-K functions. For relative degree 2,
    ``h`` must not depend on u or d directly (``grad h . g = 0``, ``grad h . B = 0``);
    :meth:`check_relative_degree` verifies that at a state.
    """

    def __init__(
        self,
        name: str,
        h: StateFunction,
        gradient: StateGradient,
        *,
        relative_degree: int = 1,
        alpha1: float = 1.0,
        alpha2: float = 1.0,
        hessian: Callable[[FloatArray], FloatArray] | None = None,
    ) -> None:
        if relative_degree not in (1, 2):
            raise ConfigError(f"relative_degree: must be 1 or 2, got {relative_degree!r}")
        for label, gain in (("alpha1", alpha1), ("alpha2", alpha2)):
            if not (np.isfinite(gain) and gain > 0):
                raise ConfigError(f"{label}: class-K gain must be finite and > 0, got {gain!r}")
        self.name = name
        self.h = h
        self.gradient = gradient
        self.relative_degree = relative_degree
        self.alpha1 = float(alpha1)
        self.alpha2 = float(alpha2)
        self.hessian = hessian

    def row(self, x: FloatArray, model: AffineModel, bound: ErrorBound, margin: float = 0.0) -> Row:
        """The robust barrier row; ``margin`` (in h's unit) shrinks the safe set to
        ``h >= margin`` (what measurement age can hide); ``value`` is h itself."""
        value = float(self.h(x))
        h = value - margin
        grad = self.gradient(x)
        m = model.m
        if self.relative_degree == 1:
            terms = vecmat(grad, model.fgB).tolist()
            extra = self.alpha1 * h
            spread = model.disturbance_spread(grad)
        else:
            if model.f_jacobian is None:
                raise ConfigError(
                    f"barrier {self.name!r}: relative degree 2 needs the model's f_jacobian"
                )
            lf_h = dot(grad, model.f)
            grad_lf_h = vecmat(grad, model.f_jacobian)  # = J_f^T grad h
            if self.hessian is not None:
                grad_lf_h = grad_lf_h + matvec(self.hessian(x), model.f)
            terms = vecmat(grad_lf_h, model.fgB).tolist()
            extra = self.alpha1 * lf_h + self.alpha2 * (lf_h + self.alpha1 * h)
            spread = model.disturbance_spread(grad_lf_h)
        # -(drift + lg u + worst case of coef . d + extra) <= slack
        worst = bound.worst(terms[1 + m :], -1.0) - spread
        return Row(A=[-a for a in terms[1 : 1 + m]], b=-(terms[0] + worst + extra), value=value)

    def psi(self, x: FloatArray, model: AffineModel) -> float:
        """The relative-degree-2 auxiliary barrier ``L_f h + alpha1 h`` (h itself for degree 1)."""
        h = self.h(x)
        if self.relative_degree == 1:
            return float(h)
        return dot(self.gradient(x), model.f) + self.alpha1 * float(h)

    def check_relative_degree(self, x: FloatArray, model: AffineModel, tol: float = 1e-12) -> None:
        if self.relative_degree == 1:
            return
        grad = self.gradient(x)
        leak = float(np.max(np.abs(vecmat(grad, model.fgB)[1:]), initial=0.0))
        if leak > tol * max(1.0, float(np.max(np.abs(grad)))):
            raise ConfigError(
                f"barrier {self.name!r}: declared relative degree 2 but grad h . g or grad h . B "
                f"is {leak:g} at x={x.tolist()} (u or the model error enters h' directly)"
            )


class ControlLyapunovFunction:
    """An exponentially stabilizing CLF: ``V' + rate V <= slack`` made robust to the GP box."""

    def __init__(
        self, name: str, V: StateFunction, gradient: StateGradient, *, rate: float
    ) -> None:
        if not (np.isfinite(rate) and rate > 0):
            raise ConfigError(f"rate: ES-CLF decay rate must be finite and > 0, got {rate!r}")
        self.name = name
        self.V = V
        self.gradient = gradient
        self.rate = float(rate)

    def row(
        self, x: FloatArray, model: AffineModel, bound: ErrorBound, smoothing: float = 0.0
    ) -> Row:
        """The robust ES-CLF row; ``smoothing`` (in L_sigma V's unit) rounds the kink of its
        ``|L_sigma V|`` term within that width of 0 (see :meth:`ErrorBound.worst`)."""
        V = float(self.V(x))
        grad = self.gradient(x)
        terms = vecmat(grad, model.fgB).tolist()
        m = model.m
        b = terms[0] + bound.worst(terms[1 + m :], 1.0, smoothing) + model.disturbance_spread(grad)
        b += self.rate * V
        return Row(A=terms[1 : 1 + m], b=b, value=V)
