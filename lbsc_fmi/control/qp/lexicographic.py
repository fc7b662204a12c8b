"""The level-by-level (lexicographic) solve on quadprog stages: for m > 1, and for scalar input
with ``scalar_exact=False`` or with data so large that the closed form's sums overflow.

Each level is solved in turn (:mod:`.levels`), each stage feasible by construction (slack
variables; the earlier levels' constraints hold at the previous solution). A stage that is
feasible by construction but reported infeasible (a decided level can leave a set a few ulps
wide, where quadprog's absolute tolerances bite) is retried with the ``stage_tol`` margin
widened 1e2 and 1e4 times. For scalar u, a level with a positive slack whose active rows all
depend on u pins u, and the remaining stages are skipped.
"""

from __future__ import annotations

import math

import numpy as np

from lbsc_fmi.control.qp import stage
from lbsc_fmi.control.qp.config import ScaledQP
from lbsc_fmi.control.qp.levels import level_structure
from lbsc_fmi.control.qp.problem import _FLAT, _Entry, _Problem
from lbsc_fmi.control.qp.result import FloatArray
from lbsc_fmi.control.qp.stage import _Infeasible

# Margin multipliers tried for stages that are feasible by construction.
_WIDEN = (1.0, 1e2, 1e4)
# A level whose stage slack (in units of its largest row norm) is at most this is treated as
# "zero, to be confirmed" and is imposed as hard in the next solve.
_SNAP = 1e-8


def _pinned(prob: _Problem, v: FloatArray, slacks: dict[int, float], level: list[int]) -> bool:
    """Scalar u: a level with a positive slack whose active rows (those at the slack, to
    1e-12) all depend on u has a unique minimizer (its slack function has no flat piece
    there), so u is pinned and no later solve can move it."""
    v0 = float(v[0])
    vals = [r[0] * v0 + ci for r, ci in zip(prob.adl, prob.cl, strict=True)]
    nl = prob.nl
    for g in level:
        s = slacks[g]
        if s > 0.0:
            cut = s - 1e-12 * (s + max(abs(x) for x in vals[prob.groups[g]]))
            if all(nl[i] > _FLAT for i in prob.rows[g] if vals[i] >= cut):
                return True
    return False


class QuadprogLevels:
    """The level solver on quadprog stages (:mod:`.stage`) for any input size: the all-hard
    QP (:meth:`fast`, :meth:`fast_scalar`) and the level-by-level solve (:meth:`solve`) of
    ``data``."""

    __slots__ = ("_data",)

    def __init__(self, data: ScaledQP) -> None:
        self._data = data

    def fast(
        self, entry: _Entry, ad: FloatArray, c: FloatArray, n: FloatArray, a_fast: FloatArray
    ) -> FloatArray | None:
        """See :func:`.stage.fast`."""
        return stage.fast(self._data, entry, ad, c, n, a_fast)

    def fast_scalar(
        self, al: list[float], cl: list[float], nl: list[float], a_fast: FloatArray
    ) -> float | None:
        """See :func:`.stage.fast_scalar`."""
        return stage.fast_scalar(self._data, al, cl, nl, a_fast)

    def levels(self, prob: _Problem) -> list[list[int]]:
        """Levels of cost indices (group j >= 0, input cost -1), most important first.
        Groups whose rows do not depend on u are left out (their slack is fixed)."""
        d = self._data
        prob.normalize(d.log_2k)
        return level_structure(
            prob.log_hi,
            prob.log_lo,
            d.log_h_hi,
            d.log_h_lo,
            d.priorities,
            d.rel_accuracy,
        )

    def solve(self, prob: _Problem, fast_tried: bool) -> tuple[FloatArray, int, int] | str:
        """:meth:`_solve_levels` on this problem's levels: v, the number of levels resolved
        and the bitmask of the traded groups, or why it failed. ``prob.solves`` counts the
        quadprog calls."""
        try:
            v, n_levels, traded = self._solve_levels(prob, self.levels(prob), fast_tried)
        except (_Infeasible, ArithmeticError, np.linalg.LinAlgError) as exc:
            return f"{type(exc).__name__}: {exc}"
        if not (math.isfinite(v[0]) if self._data.m == 1 else np.isfinite(v).all()):
            return "non-finite solution"
        return v, n_levels, traded

    def _solve_levels(
        self, prob: _Problem, levels: list[list[int]], fast_tried: bool
    ) -> tuple[FloatArray, int, int]:
        """Lexicographic solve over the slack-only levels S, then the final level (input cost
        and any groups that share its level); returns v, the number of levels resolved and
        the bitmask of the groups solved with the input cost (0 if u was pinned before).

        ``fixed`` maps each decided group to its allowed slack. To avoid the proximal term's
        blur on zero slacks, a level is decided as zero only by solving with it imposed as
        hard: the search for the first level f that cannot be hard (given the levels before it)
        probes "S[i..j-1] hard, S[j] soft", starting optimistically at j = i + 1.
        """
        last = next(i for i, lv in enumerate(levels) if -1 in lv)
        S = levels[:last]  # levels below the input cost's cannot move u (H is definite)
        final_soft = [g for g in levels[last] if g >= 0]
        traded = sum([1 << g for g in final_soft])
        nl = len(S)
        fixed: dict[int, float] = {}
        i = 0
        # the fast path was this very solve only when the input cost is alone in its level
        try_final = not (fast_tried and not final_soft)
        while True:
            if try_final:
                hard = [g for lv in S[i:] for g in lv]
                try:
                    v = self._stage(prob, fixed, hard, final_soft, with_input=True)[0]
                    return v, last + 1, traded
                except _Infeasible:
                    if i >= nl:
                        raise
            try_final = True
            # Known now: S[i:] cannot all be hard. Find f.
            j = i + 1 if i + 1 < nl else i
            prev: tuple[FloatArray, dict[int, float]] | None = None
            while True:
                hard = [g for lv in S[i:j] for g in lv]
                try:
                    v, slacks = self._stage(prob, fixed, hard, S[j], with_input=False)
                except _Infeasible:
                    if j == i:
                        raise
                    f = j - 1
                    if prev is None:  # the optimistic first probe: S[i] itself is not zero
                        v, slacks = self._stage(prob, fixed, [], S[i], with_input=False)
                    else:  # S[j-1] looked zero but is not; its probe has its slack
                        v, slacks = prev
                    break
                zero = all(slacks[g] <= _SNAP * prob.nu[g] for g in S[j])
                if zero and j + 1 < nl:
                    prev = (v, slacks)
                    j += 1
                    continue
                f = j
                break
            for lv in S[i:f]:
                for g in lv:
                    fixed[g] = 0.0
            for g in S[f]:
                fixed[g] = slacks[g]
            i = f + 1
            if self._data.m == 1 and _pinned(prob, v, slacks, S[f]):
                return v, f + 1, 0

    def _stage(
        self,
        prob: _Problem,
        fixed: dict[int, float],
        hard: list[int],
        soft: list[int],
        *,
        with_input: bool,
    ) -> tuple[FloatArray, dict[int, float]]:
        """:func:`.stage.stage_once`; a stage without hard groups is feasible by construction,
        so if quadprog calls it infeasible (a decided level can leave a set of a few ulps,
        where its absolute tolerances bite) it is retried with the margin widened 1e2 and 1e4
        times."""
        d = self._data
        if hard:
            return stage.stage_once(d, prob, fixed, hard, soft, with_input=with_input)
        for widen in _WIDEN:
            try:
                return stage.stage_once(
                    d, prob, fixed, hard, soft, with_input=with_input, widen=widen
                )
            except _Infeasible as exc:
                last = exc
        raise last
