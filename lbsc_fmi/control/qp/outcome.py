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

from lbsc_fmi.control.qp.config import _Config
from lbsc_fmi.control.qp.problem import _Problem
from lbsc_fmi.control.qp.result import (
    STATUS_FAILED,
    STATUS_INVALID,
    STATUS_OPTIMAL,
    FloatArray,
    QPResult,
    _new_result,
)


class _Outcomes(_Config):
    """Building the results (a part of PriorityQP)."""

    def _finish_scalar(
        self,
        al: list[float],
        bl: list[float],
        groups: list[slice],
        v0: float,
        n_levels: int,
        n_solves: int,
        status: str = STATUS_OPTIMAL,
        message: str = "",
        fast: bool = False,
    ) -> QPResult:
        """u from v (clipped to the bounds: quadprog meets them only to rounding), then the
        slacks and weighted objective on the original data."""
        u0 = v0 * self._D0 + self._mid0
        u0 = self._lo0 if u0 < self._lo0 else self._hi0 if u0 > self._hi0 else u0
        r = [a * u0 + b for a, b in zip(al, bl, strict=False)]  # equal lengths
        J = 0.5 * self._h_scalar * u0 * u0
        return self._result(np.array([u0]), r, J, groups, n_levels, n_solves, status, message, fast)

    def _finish(
        self,
        A: FloatArray,
        b: FloatArray,
        groups: list[slice],
        v: FloatArray,
        n_levels: int,
        n_solves: int,
        status: str = STATUS_OPTIMAL,
        message: str = "",
        fast: bool = False,
    ) -> QPResult:
        """:meth:`_finish_scalar` for any m."""
        if self.m == 1:
            return self._finish_scalar(
                A.ravel().tolist(),
                b.tolist(),
                groups,
                float(v[0]),
                n_levels,
                n_solves,
                status,
                message,
                fast,
            )
        u = self._D * v
        if self._has_mid:
            u += self._mid
        np.minimum(np.maximum(u, self.u_min, out=u), self.u_max, out=u)
        r = (A.dot(u) + b).tolist()
        J = 0.5 * float(u.dot(self.H.dot(u)))
        return self._result(u, r, J, groups, n_levels, n_solves, status, message, fast)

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
    ) -> QPResult:
        """The result at u, given its row values r = A u + b and input cost J: the group
        slacks max(0, max_i r_i) and their weighted cost added to J."""
        slacks = []
        for K, sl in zip(self.weights, groups, strict=False):  # one slice per weight
            s = max(r[sl]) if sl.stop > sl.start else 0.0
            if s > 0.0:
                J += K * s * s
                slacks.append(s)
            else:
                slacks.append(0.0)
        return _new_result(
            u, tuple(slacks), status, J, n_levels, n_solves, message, self.group_names, fast
        )

    def _projected_fallback(self, fallback: npt.ArrayLike | None) -> FloatArray:
        """The caller's fallback (0 if none or not finite) projected onto the bounds."""
        u = np.zeros(self.m)
        if fallback is not None:
            try:
                f = np.broadcast_to(np.asarray(fallback, dtype=float), (self.m,))
            except (TypeError, ValueError):
                f = u
            if np.isfinite(f).all():
                u = np.array(f)
        return np.clip(u, self.u_min, self.u_max)

    def _invalid(
        self,
        A: FloatArray,
        b: FloatArray,
        groups: list[slice],
        fallback: npt.ArrayLike | None,
        message: str,
    ) -> QPResult:
        """Status "invalid-data": the groups with non-finite rows named, u the projected
        fallback, slacks and objective NaN."""
        bad = [
            self.group_names[j]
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
            self.group_names,
        )

    def _failed(
        self,
        A: FloatArray,
        b: FloatArray,
        groups: list[slice],
        prob: _Problem,
        fallback: npt.ArrayLike | None,
        reason: str,
    ) -> QPResult:
        """Status "solver-failed" for ``reason``: u from :meth:`_min_top_violation`, or the
        projected fallback if that fails too."""
        u = self._min_top_violation(A, b, groups)
        how = "u minimizes the top group's slack (LP)"
        if u is None:
            u = self._projected_fallback(fallback)
            how = "u = projected fallback (LP failed too)"
        v = (u - self._mid) / self._D
        return self._finish(A, b, groups, v, 0, prob.solves, STATUS_FAILED, f"{reason}; {how}")

    def _min_top_violation(
        self, A: FloatArray, b: FloatArray, groups: list[slice]
    ) -> FloatArray | None:
        """The input minimizing the slack of the most important group with rows (by priority,
        else by weight) by a linear program (HiGHS); None if that fails."""
        pr = self.priorities
        if pr is not None:
            order = sorted(range(len(groups)), key=lambda j: pr[j])
        else:
            order = sorted(range(len(groups)), key=lambda j: -self.weights[j])
        top = next((j for j in order if groups[j].stop > groups[j].start), None)
        if top is None:
            return None
        sl = groups[top]
        m = self.m
        k = sl.stop - sl.start
        # variables (u, s): minimize s  s.t.  A u - s <= -b, s >= 0, bounds on u
        A_ub = np.hstack([A[sl], -np.ones((k, 1))])
        try:
            res = linprog(
                np.r_[np.zeros(m), 1.0],
                A_ub=A_ub,
                b_ub=-b[sl],
                bounds=[*zip(self.u_min, self.u_max, strict=True), (0.0, None)],
                method="highs",
            )
        except (ValueError, ArithmeticError):
            return None
        if res.status != 0 or not np.isfinite(res.x).all():
            return None
        return np.clip(res.x[:m], self.u_min, self.u_max)
