"""Scalar input in closed form: the lexicographic solve for m = 1 on Python floats.

Scalar input (``scalar_exact``, the default for m = 1). Every step of the solve that is a
convex problem in one variable is solved in closed form on Python floats: the all-hard QP of
the fast path (clip the input cost's minimizer onto the interval the rows leave;
:meth:`ScalarClosedForm.fast`), and the whole lexicographic solve (minimize each level's cost
over the current interval, then shrink the interval to its minimizers): a level of one group
minimizes that group's slack, a convex piecewise-linear function, by comparing it at the
interval's ends and at its rows' roots and crossings; a weighted level (LBSC-N, comparable
weights) minimizes its convex piecewise-quadratic cost piece by piece. The closed form is
exact to the rounding of the data and about ten times cheaper than quadprog called from
Python (whose wrapper alone costs ~8 us); ``scalar_exact=False`` keeps m = 1 on the quadprog
stages (:mod:`.stage`). Both are checked against the exact rational reference in
tests/test_qp.py.

The input cost's linear term q0 (from the solve's reference input, :meth:`.ScaledQP.linear0`)
is an argument of each call: the rest of the data is fixed at construction.

A group's rows are ``grow``: (slope, value at v = 0) pairs in v. With a handful of rows and
candidate points the cost of a solve is interpreter overhead, so the evaluations below are
plain loops (a list comprehension or a generator per point costs more than its arithmetic).
"""

from __future__ import annotations

import itertools

from lbsc_fmi.control.qp.config import ScaledQP
from lbsc_fmi.control.qp.levels import level_structure
from lbsc_fmi.control.qp.problem import _EPS, _log_curvature

Rows1D = list[tuple[float, float]]
#: A weighted level's groups: (K_j / K_max, the group's rows) each.
_Parts = list[tuple[float, Rows1D]]


def _add_kinks(out: list[float], grow: Rows1D, lo: float, hi: float) -> None:
    """Append where a group's slack max(0, max_i (x_i v + y_i)) may bend inside (lo, hi) to
    ``out``: the rows' roots and the crossings of two rows."""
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


def _slacks(grow: Rows1D, vs: list[float]) -> list[float]:
    """The slack max(0, max_i (x_i v + y_i)) at each v in ``vs`` (the first of equal maxima,
    as ``max`` takes it)."""
    out: list[float] = []
    for v in vs:
        t = 0.0
        for x, y in grow:
            s = x * v + y
            if s > t:
                t = s
        out.append(t)
    return out


def _row_scale(grow: Rows1D, v: float) -> float:
    """max_i |x_i v| + |y_i|: the magnitude of the row terms at v (one ulp of it bounds the
    rounding of the slack there)."""
    m = 0.0
    for x, y in grow:
        s = abs(x * v) + abs(y)
        if s > m:
            m = s
    return m


def _min_slack_interval(grow: Rows1D, lo: float, hi: float) -> tuple[float, float]:
    """The interval of minimizers over [lo, hi] of the slack t(v) = max(0, max_i (x_i v +
    y_i)): convex and piecewise linear, so the least of its values at lo, hi and the kinks
    is its minimum, and its minimizers span the candidates attaining it."""
    cands = [lo, hi]
    vals = _slacks(grow, cands)
    if vals[0] == 0.0 == vals[1]:
        # zero at both ends: the rule below would find t_min = 0 and keep both ends, and the
        # kinks lie strictly between them, so it gives (lo, hi) whatever their values
        return lo, hi
    _add_kinks(cands, grow, lo, hi)
    vals += _slacks(grow, cands[2:])
    t_min = min(vals)
    v_min = cands[vals.index(t_min)]  # the first candidate attaining it
    # attaining the minimum to the rounding of t (one ulp of the row terms; exact ties, t = 0
    # or a constant row, have no rounding at all): no stage margin is needed
    cut = t_min + _EPS * _row_scale(grow, v_min)
    at_min = [v for v, t in zip(cands, vals, strict=True) if t <= cut]
    return min(at_min), max(at_min)


class ScalarClosedForm:
    """The level solver for m = 1 in closed form, on the rows as Python floats: the all-hard
    QP (:meth:`fast`) and the lexicographic solve (:meth:`solve`) of ``data``."""

    __slots__ = ("_data",)

    def __init__(self, data: ScaledQP) -> None:
        self._data = data

    def fast(self, w_lo: float, w_hi: float, w0: float) -> float | None:
        """The all-hard QP in w = -v, given the interval [w_lo, w_hi] the rows leave for w and
        the unconstrained minimizer ``w0`` (a_fast0): w0 clipped onto it (None if the interval
        is empty)."""
        if w_lo <= w_hi:
            return w_lo if w0 < w_lo else w_hi if w0 > w_hi else w0
        return None

    def solve(
        self, al: list[float], cl: list[float], nl: list[float], groups: list[slice], q0: float
    ) -> tuple[float, int, int]:
        """The lexicographic solve on an interval of v, all in closed form, for the rows'
        slopes ``al`` in u, values ``cl`` at v = 0 and norms ``nl`` in v, and the input cost's
        linear term ``q0``. Level by level, [L, U] shrinks to the minimizers of the level's
        cost over it (one group: :func:`_min_slack_interval`; weighted levels:
        :meth:`_weighted_level`); finally the input cost's minimizer is clipped onto [L, U].
        Returns (v, levels resolved, the bitmask of the groups traded against the input cost:
        those in its level, unless u was pinned before it)."""
        d = self._data
        D0 = d.D0
        rows = [(x * D0, y) for x, y in zip(al, cl, strict=True)]  # all rows in v
        log_hi: list[float] = []
        log_lo: list[float] = []
        for sl, log_2k in zip(groups, d.log_2k, strict=True):
            hi_j, lo_j = _log_curvature(nl[sl], log_2k)
            log_hi.append(hi_j)
            log_lo.append(lo_j)
        levels = level_structure(
            log_hi, log_lo, d.log_h_hi, d.log_h_lo, d.priorities, d.rel_accuracy
        )
        lo, hi = -1.0, 1.0
        for depth, level in enumerate(levels):
            if lo == hi:
                # u is pinned: over one point every level's minimizer is that point, so the
                # levels left, down to the input cost's (which ends the solve), keep it
                if -1 in level:
                    return lo, depth + 1, 0
                continue
            g = level[0]
            if len(level) > 1:
                lo, hi = self._weighted_level(level, lo, hi, rows, groups, q0)
                if -1 in level:
                    return lo, depth + 1, sum([1 << j for j in level if j >= 0])
            elif g < 0:  # the input cost alone
                v0 = -q0 / d.vh0
                return (lo if v0 < lo else hi if v0 > hi else v0), depth + 1, 0
            else:
                lo, hi = _min_slack_interval(rows[groups[g]], lo, hi)
        raise AssertionError("the input cost is in every level structure")  # pragma: no cover

    def _weighted_level(
        self,
        level: list[int],
        lo: float,
        hi: float,
        rows: Rows1D,
        groups: list[slice],
        q0: float,
    ) -> tuple[float, float]:
        """Minimize a weighted level F(v) = sum_j K_j s_j(v)^2 (+ the input cost if it is in
        the level) over [lo, hi] exactly: F is convex and piecewise quadratic between the
        rows' roots and the crossings of rows of one group; on each piece F is one quadratic
        with a closed-form vertex, and the least of the pieces' minima is the minimum (a few
        dozen pieces at most). Returns the interval of minimizers (a point, unless F is zero
        on an interval)."""
        with_input = -1 in level
        parts, h, q = self._level_parts(level, rows, groups, q0 if with_input else None)
        bps = _breakpoints(parts, lo, hi)
        at_bps = [_slacks(grow, bps) for _, grow in parts]
        # the input cost about its own minimizer v_ref: as h/2 v^2 + q v it would carry the
        # constant -h/2 v_ref^2, whose rounding hides differences of F near a u_ref
        v_ref = -q0 / self._data.vh0 if with_input else 0.0
        vals = _level_values(bps, at_bps, parts, h, v_ref)
        vertices = _piece_vertices(bps, parts, h, q)
        at_vertices = [_slacks(grow, vertices) for _, grow in parts]
        vertex_vals = _level_values(vertices, at_vertices, parts, h, v_ref)
        best_v, best_f = _least(bps, vals, vertices, vertex_vals)
        if with_input:
            return best_v, best_v
        # F constant at its minimum on an interval (a group whose slack is a constant row
        # there, the others zero): every point of it is a minimizer, and the levels below
        # choose among them; F is convex, so the minimizers are the span of those attaining it,
        # to the rounding of F (_flat_cut)
        cut = _flat_cut(parts, best_v, best_f)
        flat = [v for v, f in zip(bps, vals, strict=True) if f <= cut]
        flat += [v for v, f in zip(vertices, vertex_vals, strict=True) if f <= cut]
        if best_f > 0.0 and len(flat) > 1:
            return min(flat), max(flat)
        # F = 0 (every slack zero to the rounding of its rows) on an interval of breakpoints?
        zero = _zero_breakpoints(bps, parts, at_bps)
        if not zero:
            return best_v, best_v
        return min(zero), max(zero)

    def _level_parts(
        self, level: list[int], rows: Rows1D, groups: list[slice], q0: float | None
    ) -> tuple[_Parts, float, float]:
        """The level's groups as (K_j / K_max, rows) and the input cost's curvature and slope
        ``q0`` over K_max (zero if it is not in the level: ``q0`` None)."""
        d = self._data
        members = [g for g in level if g >= 0]
        kmax = max([d.weights[g] for g in members])
        parts = [(d.weights[g] / kmax, rows[groups[g]]) for g in members]
        h = d.vh0 / kmax if q0 is not None else 0.0
        q = q0 / kmax if q0 is not None else 0.0
        return parts, h, q


def _breakpoints(parts: _Parts, lo: float, hi: float) -> list[float]:
    """lo, hi and the kinks of every group's slack between them, sorted and distinct."""
    pts = [lo, hi]
    for _, grow in parts:
        _add_kinks(pts, grow, lo, hi)
    return sorted(set(pts))


def _level_values(
    vs: list[float], slacks: list[list[float]], parts: _Parts, h: float, v_ref: float
) -> list[float]:
    """F / K_max at each v in ``vs``, given each group's slacks there (the input cost
    h/2 (v - v_ref)^2; h = 0 without it)."""
    fs = [0.5 * h * e * e for e in [v - v_ref for v in vs]]
    for (gam, _), ts in zip(parts, slacks, strict=True):
        for i, t in enumerate(ts):
            if t > 0.0:
                fs[i] += gam * t * t
    return fs


def _piece_vertices(bps: list[float], parts: _Parts, h: float, q: float) -> list[float]:
    """The vertex of F, clipped onto the piece, of every piece between breakpoints on which F
    is curved (not only the best breakpoint's neighbours: rounding can tie breakpoints a few
    ulps apart), from the rows active at the piece's middle."""
    vertices: list[float] = []
    for p0, p1 in itertools.pairwise(bps):
        mid = 0.5 * (p0 + p1)
        A, B = h, q
        for gam, grow in parts:
            x, y = grow[0]  # the first row of the largest value at mid
            for x2, y2 in grow:
                if x2 * mid + y2 > x * mid + y:
                    x, y = x2, y2
            if x * mid + y > 0.0:
                A += 2.0 * gam * x * x
                B += 2.0 * gam * x * y
        if A > 0.0:
            vertices.append(min(max(-B / A, p0), p1))
    return vertices


def _least(
    bps: list[float], vals: list[float], vertices: list[float], vertex_vals: list[float]
) -> tuple[float, float]:
    """(v, F) at the least F: the first breakpoint attaining it, then a vertex that is lower,
    or as low and nearer 0."""
    best_f = min(vals)
    best_v = bps[vals.index(best_f)]
    for v, f in zip(vertices, vertex_vals, strict=True):
        if f < best_f or (f == best_f and abs(v) < abs(best_v)):
            best_v, best_f = v, f
    return best_v, best_f


def _flat_cut(parts: _Parts, best_v: float, best_f: float) -> float:
    """The largest F / K_max that attains the minimum ``best_f`` at ``best_v`` to the rounding
    of F: a row that crosses the constant one at the interval's end exceeds it there by an ulp
    of its terms, (t + e)^2 - t^2 per group, e = one ulp of the row terms at the minimum."""
    cut = best_f
    for gam, grow in parts:
        t = _slacks(grow, [best_v])[0]
        e = _EPS * _row_scale(grow, best_v)
        cut += gam * e * (2.0 * t + e)
    return cut


def _zero_breakpoints(bps: list[float], parts: _Parts, at_bps: list[list[float]]) -> list[float]:
    """The breakpoints where every group's slack is zero to the rounding of its rows."""
    zero: list[float] = []
    for i, v in enumerate(bps):
        for (_, grow), ts in zip(parts, at_bps, strict=True):
            if ts[i] > _EPS * _row_scale(grow, v):
                break
        else:
            zero.append(v)
    return zero
