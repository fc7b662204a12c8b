"""A problem's compiled constraint assembly: the per-step work of a CBF-CLF-QP in one object.

Every control step a QP controller evaluates the nominal model at the measured outputs, the
model error the learner observes (and its features), and one row per barrier plus the CLF
row. In Python that is some twenty NumPy calls on 4-vectors, where the per-call overhead
dominates; a problem may therefore offer ``step_kernel(c_delta, margins, smoothing)``,
returning a :class:`StepKernel` (a C type for the built-in problems: ccc and acc) that does
the same arithmetic in three calls per step.

A problem may also return None from ``step_kernel`` (or not have the method at all: a
user's :class:`~lbsc_fmi.control.affine.ControlAffineProblem` returns None by default).
The controller then assembles the rows in Python with
:meth:`~lbsc_fmi.control.constraints.Barrier.row` and
:meth:`~lbsc_fmi.control.constraints.ControlLyapunovFunction.row`, the reference the
kernels are tested against (tests/test_step_kernels.py).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.errors import ConfigError

if TYPE_CHECKING:
    from lbsc_fmi.control.problem import ControlProblem

__all__ = [
    "StepKernel",
    "checked_kernel_parameters",
    "compiled_kernel",
    "load_extension",
    "step_kernel_of",
]

FloatArray = NDArray[np.float64]


class StepKernel(Protocol):
    """One problem's per-step constraint assembly for one input (m = 1).

    Call :meth:`at` first each step; :meth:`learning_data` and :meth:`rows` use the model
    it evaluated.
    """

    def at(self, y: FloatArray | Sequence[float]) -> None:
        """Evaluate the nominal model (f, g, B, J_f) at the measured outputs ``y`` (a flat
        float64 buffer, e.g. a NumPy array, or a sequence of floats) and keep it."""
        ...

    def learning_data(
        self, t: float, u_applied: float | Sequence[float] | FloatArray
    ) -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...]]:
        """``(errors, features)``: per learned channel, the model error at the last ``y``
        against the input the plant ran with (``model_error``) and the GP features at t
        (``problem.features(t, y)``)."""
        ...

    def rows(
        self, mu: Sequence[float] | FloatArray, sigma: Sequence[float] | FloatArray
    ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """``(A, b, values)``: one QP row ``A_i u + b_i <= slack`` per barrier (with its
        margin) and then the CLF row (with the smoothing), for the learned error bound
        ``mu +- c_delta sigma``; ``values`` = (h_1, ..., V)."""
        ...

    def model_parts(
        self,
    ) -> tuple[
        tuple[float, ...],
        tuple[tuple[float, ...], ...],
        tuple[tuple[float, ...], ...],
        tuple[tuple[float, ...], ...],
    ]:
        """``(f, g, B, J_f)`` of the last :meth:`at`, as tuples (g, B, J_f by rows)."""
        ...


def load_extension(name: str) -> ModuleType | None:
    """The extension module ``name``, or None when it is not built here (the caller then
    falls back to the Python reference)."""
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def _finite(label: str, value: Any, *, minimum: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{label}: expected a number, got {value!r}")
    number = float(value)
    if not (math.isfinite(number) and number >= minimum):
        raise ConfigError(f"{label}: must be finite and >= {minimum:g}, got {value!r}")
    return number


def checked_kernel_parameters(
    barrier_names: Sequence[str], c_delta: float, margins: Sequence[float], smoothing: float
) -> tuple[float, list[float], float]:
    """``(c_delta, margins, smoothing)`` checked as a step kernel needs them: c_delta >= 0
    (0: the nominal CBF-CLF-QP), one margin >= 0 per barrier (in h's unit), smoothing >= 0
    (0: the CLF row's plain ``|L_sigma V|``); ConfigError naming the argument otherwise."""
    c = _finite("c_delta", c_delta)
    if isinstance(margins, (str, bytes)) or not isinstance(margins, (Sequence, np.ndarray)):
        raise ConfigError(f"margins: expected one number per barrier, got {margins!r}")
    if len(margins) != len(barrier_names):
        raise ConfigError(
            f"margins: expected {len(barrier_names)} (one per barrier {list(barrier_names)}), "
            f"got {len(margins)}"
        )
    checked = [
        _finite(f"margins[{name}]", m) for name, m in zip(barrier_names, margins, strict=True)
    ]
    return c, checked, _finite("smoothing", smoothing)


def compiled_kernel(
    problem: ControlProblem,
    exact_class: type,
    module_name: str,
    type_name: str,
    c_delta: float,
    margins: Sequence[float],
    smoothing: float,
    **constants: Any,
) -> StepKernel | None:
    """A built-in problem's ``step_kernel``: the arguments checked, then the C type
    ``module_name.type_name`` built from the problem's ``constants``; None when the extension
    is not built, or for a subclass of ``exact_class`` (its f, h or V may differ from the C
    code, which knows that class's model only). The C type's own checks come back as
    ConfigError."""
    c, checked, s = checked_kernel_parameters(
        [b.name for b in problem.barriers], c_delta, margins, smoothing
    )
    module = load_extension(module_name)
    if module is None or type(problem) is not exact_class:
        return None
    try:
        kernel: StepKernel = getattr(module, type_name)(
            **constants, c_delta=c, margins=checked, smoothing=s
        )
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"step_kernel: {exc}") from exc
    return kernel


def step_kernel_of(
    problem: ControlProblem, c_delta: float, margins: Sequence[float], smoothing: float
) -> StepKernel | None:
    """``problem.step_kernel(c_delta, margins, smoothing)`` when the problem has that
    method, else None (assemble the rows in Python)."""
    make = getattr(problem, "step_kernel", None)
    if make is None:
        return None
    kernel: StepKernel | None = make(c_delta, margins, smoothing)
    return kernel
