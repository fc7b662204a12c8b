"""The NumPy side of a symbolic problem: its expressions as array-polymorphic callables
(``x[..., i]`` indexing, as :class:`~lbsc_fmi.control.affine.ControlAffineProblem` wants
them), made by ``sympy.lambdify``. This is the reference path the generated C is tested
against, and what a controller runs where no C kernel is used."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import sympy
from numpy.typing import NDArray

__all__ = ["vector_function"]

FloatArray = NDArray[np.float64]


def vector_function(
    exprs: Sequence[Any], args: Sequence[Any], values: dict[Any, float]
) -> Callable[..., FloatArray]:
    """``F(*arrays) -> (..., len(exprs))``: each expression with the parameters ``values``
    substituted, evaluated at the broadcast of ``arrays`` (one per symbol of ``args``); a
    constant expression broadcasts to the arrays' shape. Made once per process for the same
    expressions and values (a campaign builds the problem for every scenario)."""
    return _vector_function(tuple(exprs), tuple(args), tuple(sorted(values.items(), key=str)))


@functools.lru_cache(maxsize=512)
def _vector_function(
    exprs: tuple[Any, ...], args: tuple[Any, ...], values: tuple[tuple[Any, float], ...]
) -> Callable[..., FloatArray]:
    substituted = [sympy.sympify(e).xreplace(dict(values)) for e in exprs]
    functions = [sympy.lambdify(list(args), e, modules="numpy") for e in substituted]

    def evaluate(*arrays: Any) -> FloatArray:
        shape = np.broadcast_shapes(*(np.shape(a) for a in arrays)) if arrays else ()
        columns = [
            np.broadcast_to(np.asarray(fn(*arrays), dtype=np.float64), shape) for fn in functions
        ]
        return np.stack(columns, axis=-1) if columns else np.zeros((*shape, 0))

    return evaluate
