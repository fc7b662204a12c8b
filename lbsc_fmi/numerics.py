"""Elementary functions and small products whose results are the same bits on every CPU.

Python's :mod:`math` calls the platform's libm, and glibc picks an FMA or a non-FMA variant of
exp, log, sin, cos per CPU (measured: the two variants of exp disagree on 181 of 400,000
inputs, sin on 197); NumPy's ``np.exp`` and ``np.log`` use their own AVX-512 loops where the
CPU has them, and OpenBLAS (behind NumPy's ``@`` and ``dot``) its per-CPU kernels. So
everything that decides a trajectory and both cores share (the scenario's signals, the QP's
level structure, the monitors' margins, the problems' rows and model errors) uses these:

* exp, log, log1p, sin, cos: musl's algorithms compiled with ``-ffp-contract=off``
  (``lbsc_fmi/native/detmath.c``, through the extension ``lbsc_fmi._cdetmath``), within
  1 ulp of the exact value;
* vecmat, matvec, matmul, dot: elementwise products summed by NumPy's ``add.reduce``, whose
  order is fixed (sequential along a leading axis, NumPy's pairwise sum along the last).

Without the extension (a source tree that was not built) the functions fall back to
:mod:`math` and NumPy, and the reproducibility contract of the README does not hold.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DETERMINISTIC",
    "cos",
    "dot",
    "exp",
    "log",
    "log1p",
    "matmul",
    "matvec",
    "sin",
    "sin_array",
    "vecmat",
]

try:
    from lbsc_fmi import _cdetmath  # type: ignore[attr-defined]
except ImportError:  # not built: the platform's functions
    _cdetmath = None

#: True when the deterministic functions are in use (the extension is built).
DETERMINISTIC: bool = _cdetmath is not None

FloatArray = NDArray[np.float64]

exp: Callable[[float], float] = _cdetmath.exp if _cdetmath else math.exp
log: Callable[[float], float] = _cdetmath.log if _cdetmath else math.log
log1p: Callable[[float], float] = _cdetmath.log1p if _cdetmath else math.log1p
sin: Callable[[float], float] = _cdetmath.sin if _cdetmath else math.sin
cos: Callable[[float], float] = _cdetmath.cos if _cdetmath else math.cos


def sin_array(x: ArrayLike) -> FloatArray:
    """``sin`` of every element (a new float64 array of ``x``'s shape)."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    if _cdetmath is None:
        return np.sin(a)
    return np.frombuffer(_cdetmath.sin_array(a), dtype=np.float64).reshape(a.shape).copy()


def vecmat(v: ArrayLike, M: ArrayLike) -> FloatArray:
    """``v @ M`` for a vector v (k,) and a matrix M (k, m): the products summed over k in
    order."""
    a, b = np.asarray(v, dtype=np.float64), np.asarray(M, dtype=np.float64)
    return np.add.reduce(a[:, None] * b, axis=0)


def matvec(M: ArrayLike, v: ArrayLike) -> FloatArray:
    """``M @ v`` for a matrix M (..., k) and a vector v (k,): NumPy's pairwise sum per row."""
    a, b = np.asarray(M, dtype=np.float64), np.asarray(v, dtype=np.float64)
    return np.add.reduce(a * b, axis=-1)


def matmul(A: ArrayLike, B: ArrayLike) -> FloatArray:
    """``A @ B`` for A (n, k) and B (k, m), k small: the products summed over k in order."""
    a, b = np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64)
    return np.add.reduce(a[:, :, None] * b[None, :, :], axis=1)


def dot(a: ArrayLike, b: ArrayLike) -> float:
    """``a . b`` of two vectors: NumPy's pairwise sum of the products."""
    return float(np.add.reduce(np.asarray(a, dtype=np.float64) * np.asarray(b, dtype=np.float64)))
