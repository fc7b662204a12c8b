"""Scalar input in closed form: the lexicographic solve for m = 1 on Python floats.

Scalar input (``scalar_exact``, the default for m = 1). Every step of the solve that is a
convex problem in one variable is solved in closed form on Python floats: the all-hard QP of
the fast path (clip the input cost's minimizer onto the interval the rows leave;
:mod:`.solver`), and the whole lexicographic solve (minimize each level's cost over the current
interval, then shrink the interval to its minimizers): a level of one group minimizes that
group's slack, a convex piecewise-linear function, by comparing it at the interval's ends and
at its rows' roots and crossings; a weighted level (LBSC-N, comparable weights) minimizes its
convex piecewise-quadratic cost piece by piece. The closed form is exact to the rounding of
the data and about ten times cheaper than quadprog called from Python (whose wrapper alone
costs ~8 us); ``scalar_exact=False`` keeps m = 1 on the quadprog stages (:mod:`.stage`). Both
are checked against the exact rational reference in tests/test_qp.py.

A group's rows are ``grow``: (slope, value at v = 0) pairs in v.
"""

from __future__ import annotations

import itertools

from lbsc_fmi.control.qp.config import _Config
from lbsc_fmi.control.qp.levels import level_structure
from lbsc_fmi.control.qp.problem import _EPS, _log_curvature

Rows1D = list[tuple[float, float]]


def _rows_in_v(al: list[float], cl: list[float], sl: slice, D0: float) -> Rows1D:
    """The rows ``sl`` as (slope in v, value at v = 0)."""
    return [(x * D0, y) for x, y in zip(al[sl], cl[sl], strict=False)]


def _kinks(grow: Rows1D, lo: float, hi: float) -> list[float]:
    """Where a group's slack max(0, max_i (x_i v + y_i)) may bend inside (lo, hi): the rows'
    roots and the crossings of two rows."""
    out: list[float] = []
    for k, (x1, y1) in enumerate(grow):
        if x1:
            r = -y1 / x1
            if lo < r < hi:
                out.append(r)
        for x2, y2 in grow[k + 1 :]:
            if x1 != x2:
                r = (y2 - y1) / (x1 - x2)
                if lo < r < hi:
                    out.append(r)
    return out


def _min_slack_interval(grow: Rows1D, lo: float, hi: float) -> tuple[float, float]:
    """The interval of minimizers over [lo, hi] of the slack t(v) = max(0, max_i (x_i v +
    y_i)): convex and piecewise linear, so the least of its values at lo, hi and the kinks
    is its minimum, and its minimizers span the candidates attaining it."""
    cands = [lo, hi, *_kinks(grow, lo, hi)]
    vals = [max(0.0, *[x * v + y for x, y in grow]) for v in cands]
    k_min = min(range(len(cands)), key=vals.__getitem__)
    t_min, v_min = vals[k_min], cands[k_min]
    # attaining the minimum to the rounding of t (one ulp of the row terms; exact ties, t = 0
    # or a constant row, have no rounding at all): no stage margin is needed
    cut = t_min + _EPS * max([abs(x * v_min) + abs(y) for x, y in grow])
    at_min = [v for v, t in zip(cands, vals, strict=False) if t <= cut]
    return min(at_min), max(at_min)


class _ScalarClosedForm(_Config):
    """The closed-form lexicographic solve (a part of PriorityQP)."""

    def _lex_scalar(
        self, al: list[float], cl: list[float], nl: list[float], groups: list[slice]
    ) -> tuple[float, int]:
        """Scalar u: the lexicographic solve on an interval of v, all in closed form. Level by
        level, [L, U] shrinks to the minimizers of the level's cost over it (one group:
        :func:`_min_slack_interval`; weighted levels: :meth:`_weighted_level_1d`); finally
        the input cost's minimizer is clipped onto [L, U]. Returns (v, levels resolved)."""
        D0 = self._D0
        log_hi: list[float] = []
        log_lo: list[float] = []
        for j, sl in enumerate(groups):
            hi_j, lo_j = _log_curvature(nl[sl], self.weights[j])
            log_hi.append(hi_j)
            log_lo.append(lo_j)
        levels = level_structure(
            log_hi, log_lo, self._log_h_hi, self._log_h_lo, self.priorities, self.rel_accuracy
        )
        lo, hi = -1.0, 1.0
        for depth, level in enumerate(levels):
            if level == [-1]:
                v0 = -self._q0 / self._vh0
                return (lo if v0 < lo else hi if v0 > hi else v0), depth + 1
            if len(level) > 1:
                lo, hi = self._weighted_level_1d(level, lo, hi, al, cl, groups)
                if -1 in level:
                    return lo, depth + 1
                continue
            lo, hi = _min_slack_interval(_rows_in_v(al, cl, groups[level[0]], D0), lo, hi)
        raise AssertionError("the input cost is in every level structure")  # pragma: no cover

    def _weighted_level_1d(
        self,
        level: list[int],
        lo: float,
        hi: float,
        al: list[float],
        cl: list[float],
        groups: list[slice],
    ) -> tuple[float, float]:
        """Minimize a weighted level F(v) = sum_j K_j s_j(v)^2 (+ the input cost if it is in
        the level) over [lo, hi] exactly: F is convex and piecewise quadratic between the
        rows' roots and the crossings of rows of one group; on each piece F is one quadratic
        with a closed-form vertex, and the least of the pieces' minima is the minimum (a few
        dozen pieces at most). Returns the interval of minimizers (a point, unless F is zero
        on an interval)."""
        D0 = self._D0
        members = [g for g in level if g >= 0]
        kmax = max(self.weights[g] for g in members)
        parts = [(self.weights[g] / kmax, _rows_in_v(al, cl, groups[g], D0)) for g in members]
        with_input = -1 in level
        h = self._vh0 / kmax if with_input else 0.0
        q = self._q0 / kmax if with_input else 0.0
        pts = {lo, hi}
        for _, grow in parts:
            pts.update(_kinks(grow, lo, hi))
        bps = sorted(pts)

        def F(v: float) -> float:
            val = (0.5 * h * v + q) * v
            for gam, grow in parts:
                t = max([x * v + y for x, y in grow])
                if t > 0.0:
                    val += gam * t * t
            return val

        vals = [F(v) for v in bps]
        i = min(range(len(bps)), key=vals.__getitem__)
        best_v, best_f = bps[i], vals[i]
        # every piece's vertex (not only the best breakpoint's neighbours: rounding can tie
        # breakpoints a few ulps apart)
        for p0, p1 in itertools.pairwise(bps):
            mid = 0.5 * (p0 + p1)
            A, B = h, q
            for gam, grow in parts:
                x, y = grow[
                    max(range(len(grow)), key=[r[0] * mid + r[1] for r in grow].__getitem__)
                ]
                if x * mid + y > 0.0:
                    A += 2.0 * gam * x * x
                    B += 2.0 * gam * x * y
            if A > 0.0:
                v = min(max(-B / A, p0), p1)
                f = F(v)
                if f < best_f or (f == best_f and abs(v) < abs(best_v)):
                    best_v, best_f = v, f
        if with_input:
            return best_v, best_v
        # F = 0 (every slack zero to the rounding of its rows) on an interval of breakpoints?
        zero = [
            v
            for v in bps
            if all(
                max([x * v + y for x, y in grow])
                <= _EPS * max([abs(x * v) + abs(y) for x, y in grow])
                for _, grow in parts
            )
        ]
        if not zero:
            return best_v, best_v
        return min(zero), max(zero)
