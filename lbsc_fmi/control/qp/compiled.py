"""The compiled core's scalar QP: :class:`CompiledScalar` wraps the C extension
``lbsc_fmi.control.qp._cscalar`` for :class:`~.solver.PriorityQP` (``core="compiled"``).

For m = 1 with ``scalar_exact`` the whole per-step solve (the rows in v, the input cost's
linear term from the call's reference input u_ref, the fast path, the level structure, the
closed-form levels, the slacks and the objective) is one C call on the rows given flat; the
result is the same :class:`~.result.QPResult` the reference builds (u, slacks, objective and
``traded`` bit-identical on x86-64: the C code is a port of the reference's operations in the
same order). Where the reference leaves the closed form (non-finite data, sums that
overflow) the C call returns None and the caller runs the reference path for that call.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import import_module

import numpy as np

from lbsc_fmi.control.core import CORES
from lbsc_fmi.control.qp.config import ScaledQP
from lbsc_fmi.control.qp.result import STATUS_OPTIMAL, QPResult, _new_result
from lbsc_fmi.errors import ConfigError

__all__ = ["EXTENSION", "CompiledScalar", "resolve_qp_core"]

EXTENSION = "lbsc_fmi.control.qp._cscalar"
_array = np.array


def resolve_qp_core(core: str | None) -> str:
    """``core`` checked for :class:`~.solver.PriorityQP` (None: ``compiled`` if this
    package's extension is built, else ``reference``); ConfigError naming ``core``. Only the
    QP's own extension is needed (not the whole compiled core's, :mod:`lbsc_fmi.control.core`)."""
    if core is not None and core not in CORES:
        raise ConfigError(f"core: {core!r} is not one of {', '.join(CORES)}")
    if core == "reference":
        return core
    try:
        import_module(EXTENSION)
    except ImportError as exc:
        if core is None:
            return "reference"
        raise ConfigError(
            f"core: the compiled QP is not built here (cannot import {EXTENSION}: {exc}); "
            "reinstall lbsc-fmi with a C compiler, or use core='reference'"
        ) from None
    return "compiled"


class CompiledScalar:
    """The C solver of ``data`` (m = 1): :meth:`solve` gives the result, or None where the
    reference path has to take the call. Rebuilt with the data (a new H)."""

    __slots__ = ("_data", "_names", "_solve")

    def __init__(self, data: ScaledQP) -> None:
        if data.m != 1:
            raise ConfigError(f"core: the compiled scalar QP needs m = 1, got m = {data.m}")
        ext = import_module(EXTENSION)
        kernel = ext.ScalarQP(
            weights=data.weights,
            log_2k=data.log_2k,
            priorities=data.priorities,
            D0=data.D0,
            mid0=data.mid0,
            has_mid=data.has_mid,
            lo0=data.lo0,
            hi0=data.hi0,
            h_scalar=data.h_scalar,
            fast_threshold=data.fast_threshold,
            log_h_hi=data.log_h_hi,
            log_h_lo=data.log_h_lo,
            rel_accuracy=data.rel_accuracy,
            h_hi=data.h_hi,
            vh0=data.vh0,
            error=ConfigError,
        )
        self._solve = kernel.solve
        self._names = data.group_names
        self._data = data

    def __reduce__(self) -> tuple[type[CompiledScalar], tuple[ScaledQP]]:
        """Pickled (a PriorityQP sent to a worker process) as its data: the C object is
        rebuilt from it."""
        return (CompiledScalar, (self._data,))

    def solve(
        self,
        al: Sequence[float],
        bl: Sequence[float],
        counts: Sequence[int],
        u_ref: float = 0.0,
    ) -> QPResult | None:
        """The result for the rows ``al`` (slopes), ``bl`` (constants), ``counts`` rows per
        group and the reference input ``u_ref``; None: not handled here (non-finite data,
        overflowing sums), ask the reference. Bad arguments raise ConfigError naming
        ``u_ref`` / ``counts`` / ``al, bl``."""
        out = self._solve(al, bl, counts, u_ref)
        if out is None:
            return None
        u0, slacks, objective, n_levels, fast, traded = out
        return _new_result(
            _array([u0]),
            slacks,
            STATUS_OPTIMAL,
            objective,
            n_levels,
            0,
            "",
            self._names,
            fast,
            traded,
        )
