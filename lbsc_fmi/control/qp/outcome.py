"""From a solution (or its absence) to a :class:`QPResult`: the slacks and objective on the
original data, and the failure handling with its fallbacks.

Failures are never silent and never raise for numerical trouble: the result carries a status
("optimal", "invalid-data", "solver-failed"), the reason, and a defined fallback input (see
:class:`QPResult`). Tests substitute ``linprog`` here to simulate a failing LP.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from lbsc_fmi.control.qp.config import ScaledQP
from lbsc_fmi.control.qp.result import (
    STATUS_FAILED,
    STATUS_INVALID,
    STATUS_OPTIMAL,
    FloatArray,
    QPResult,
    _new_result,
)


class Outcomes:
    """The results of solves of ``data``: from the scaled solution v (:meth:`finish`,
    :meth:`finish_scalar`), for invalid data (:meth:`invalid`) and for a failed solve
    (:meth:`failed`). The objective's input cost is measured from the solve's reference
    input ``u_ref``."""

    __slots__ = ("_data",)

    def __init__(self, data: ScaledQP) -> None:
        self._data = data

    def finish_scalar(
        self,
        al: list[float],
        bl: list[float],
        groups: list[slice],
        v0: float,
        u_ref: float,
        n_levels: int,
        n_solves: int,
        traded: int = 0,
        status: str = STATUS_OPTIMAL,
        message: str = "",
        fast: bool = False,
    ) -> QPResult:
        """u from v (clipped to the bounds: quadprog meets them only to rounding), then the
        slacks and weighted objective on the original data."""
        d = self._data
        u0 = v0 * d.D0 + d.mid0
        u0 = d.lo0 if u0 < d.lo0 else d.hi0 if u0 > d.hi0 else u0
        r = [a * u0 + b for a, b in zip(al, bl, strict=False)]  # equal lengths
        e = u0 - u_ref  # u0 itself for u_ref = 0
        J = 0.5 * d.h_scalar * e * e
        return self._result(
            np.array([u0]), r, J, groups, n_levels, n_solves, status, message, fast, traded
        )

    def finish(
        self,
        A: FloatArray,
        b: FloatArray,
        groups: list[slice],
        v: FloatArray,
        u_ref: FloatArray | None,
        n_levels: int,
        n_solves: int,
        traded: int = 0,
        status: str = STATUS_OPTIMAL,
        message: str = "",
        fast: bool = False,
    ) -> QPResult:
        """:meth:`finish_scalar` for any m (``u_ref`` None: 0)."""
        d = self._data
        if d.m == 1:
            u_ref0 = 0.0 if u_ref is None else float(u_ref[0])
            al, bl = A.ravel().tolist(), b.tolist()
            res = (n_levels, n_solves, traded, status, message, fast)
            return self.finish_scalar(al, bl, groups, float(v[0]), u_ref0, *res)
        u = d.D * v
        if d.has_mid:
            u += d.mid
        np.minimum(np.maximum(u, d.u_min, out=u), d.u_max, out=u)
        r = (A.dot(u) + b).tolist()
        e = u if u_ref is None else u - u_ref
        J = 0.5 * float(e.dot(d.H.dot(e)))
        return self._result(u, r, J, groups, n_levels, n_solves, status, message, fast, traded)

    def _result(
        self,
        u: FloatArray,
        r: list[float],
        J: float,
        groups: list[slice],
        n_levels: int,
        n_solves: int,
        status: str,
        message: str,
        fast: bool,
        traded: int,
    ) -> QPResult:
        """The result at u, given its row values r = A u + b and input cost J: the group
        slacks max(0, max_i r_i) and their weighted cost added to J."""
        d = self._data
        slacks = []
        for K, sl in zip(d.weights, groups, strict=False):  # one slice per weight
            s = max(r[sl]) if sl.stop > sl.start else 0.0
            if s > 0.0:
                J += K * s * s
                slacks.append(s)
            else:
                slacks.append(0.0)
        return _new_result(
            u, tuple(slacks), status, J, n_levels, n_solves, message, d.group_names, fast, traded
        )

    def _projected_fallback(self, fallback: npt.ArrayLike | None) -> FloatArray:
        """The caller's fallback (0 if none or not finite) projected onto the bounds."""
        d = self._data
        u = np.zeros(d.m)
        if fallback is not None:
            try:
                f = np.broadcast_to(np.asarray(fallback, dtype=float), (d.m,))
            except (TypeError, ValueError):
                f = u
            if np.isfinite(f).all():
                u = np.array(f)
        return np.clip(u, d.u_min, d.u_max)

    def invalid(
        self,
        A: FloatArray,
        b: FloatArray,
        groups: list[slice],
        fallback: npt.ArrayLike | None,
        message: str,
    ) -> QPResult:
        """Status "invalid-data": the groups with non-finite rows named, u the projected
        fallback, slacks and objective NaN."""
        names = self._data.group_names
        bad = [
            names[j]
            for j, sl in enumerate(groups)
            if not (np.isfinite(A[sl]).all() and np.isfinite(b[sl]).all())
        ]
        u = self._projected_fallback(fallback)
        return QPResult(
            u,
            tuple(math.nan for _ in groups),
            STATUS_INVALID,
            math.nan,
            0,
            0,
            f"{message} in group(s) {bad}; u = projected fallback",
            names,
        )

    def failed(
        self,
        A: FloatArray,
        b: FloatArray,
        groups: list[slice],
        n_solves: int,
        fallback: npt.ArrayLike | None,
        reason: str,
        u_ref: FloatArray | None,
    ) -> QPResult:
        """Status "solver-failed" for ``reason`` after ``n_solves`` quadprog calls: u from
        :meth:`_min_top_violation`, or the projected fallback if that fails too."""
        u = self._min_top_violation(A, b, groups)
        how = "u minimizes the top group's slack (LP)"
        if u is None:
            u = self._projected_fallback(fallback)
            how = "u = projected fallback (LP failed too)"
        v = (u - self._data.mid) / self._data.D
        return self.finish(
            A, b, groups, v, u_ref, 0, n_solves, 0, STATUS_FAILED, f"{reason}; {how}"
        )

    def _min_top_violation(
        self, A: FloatArray, b: FloatArray, groups: list[slice]
    ) -> FloatArray | None:
        """The input minimizing the slack of the most important group with rows (by priority,
        else by weight) by a linear program (HiGHS); None if that fails."""
        d = self._data
        pr, weights = d.priorities, d.weights
        if pr is not None:
            order = sorted(range(len(groups)), key=lambda j: pr[j])
        else:
            order = sorted(range(len(groups)), key=lambda j: -weights[j])
        top = next((j for j in order if groups[j].stop > groups[j].start), None)
        if top is None:
            return None
        sl = groups[top]
        m = d.m
        k = sl.stop - sl.start
        # variables (u, s): minimize s  s.t.  A u - s <= -b, s >= 0, bounds on u
        A_ub = np.hstack([A[sl], -np.ones((k, 1))])
        try:
            res = linprog(
                np.r_[np.zeros(m), 1.0],
                A_ub=A_ub,
                b_ub=-b[sl],
                bounds=[*zip(d.u_min, d.u_max, strict=True), (0.0, None)],
                method="highs",
            )
        except (ValueError, ArithmeticError):
            return None
        if res.status != 0 or not np.isfinite(res.x).all():
            return None
        return np.clip(res.x[:m], d.u_min, d.u_max)
