"""Every quadprog call: the all-hard QP of the fast path, and one stage of the
level-by-level solve (:mod:`.lexicographic`), as functions of the problem data
(:class:`~.config.ScaledQP`) and, for a stage, of one solve's scaled rows
(:class:`~.problem._Problem`).

Stages (quadprog). quadprog needs a positive definite Hessian, so a stage without the input
cost gets a proximal term mu |v|^2 (mu = 1e-10 of its largest curvature, of its smallest for a
weighted level). Three measures keep that term from costing accuracy: (1) a level with one
group minimizes t^2/2 + t (same minimizer as t^2) so the objective keeps slope 1 at zero slack
and mu cannot buy slack, and a weighted level takes proximal-point steps (the term re-centred
on the last solution), which converge to the unbiased minimizer; (2) a level is declared
"zero" only by a solve in which it is imposed as hard (``_solve_levels``); (3) on quadprog's
active set the stage is re-solved from its KKT system without mu (``_active_set_polish``),
because quadprog's own path goes through a 1/sqrt(mu) scaling. A decided level may be exceeded
in later stages by ``stage_tol`` (one ulp) of its slack plus its row's magnitude.

Tests substitute ``_solve_qp`` here to simulate a failing quadprog.
"""

from __future__ import annotations

import math

import numpy as np
import quadprog

from lbsc_fmi import numerics
from lbsc_fmi.control.qp.config import ScaledQP
from lbsc_fmi.control.qp.polish import _active_set_polish
from lbsc_fmi.control.qp.problem import _EPS, _FLAT, _Entry, _Problem
from lbsc_fmi.control.qp.result import FloatArray

_solve_qp = quadprog.solve_qp
_div = np.divide

# Relative proximal weight on v in slack-only stages (see the module docstring).
_MU = 1e-10
# Smallest slack curvature relative to a stage's largest (guards G's definiteness; a level
# never spans that much by construction).
_MIN_CURV = 1e-30
# Proximal-point steps at most for a weighted slack level.
_PROX_STEPS = 4

# quadprog's columns and right-hand sides of the box -1 <= v <= 1, t >= 0, by (m, p) (the
# inner lists are shared, never modified)
_BOX: dict[tuple[int, int], tuple[list[list[float]], list[float]]] = {}


class _Infeasible(Exception):
    """A stage QP has no solution (expected for hard probes)."""


def _box_template(m: int, p: int) -> tuple[list[list[float]], list[float]]:
    key = (m, p)
    tpl = _BOX.get(key)
    if tpl is None:
        nz = m + p
        cols: list[list[float]] = []
        rhs: list[float] = []
        for i in range(nz):
            e = [0.0] * nz
            e[i] = 1.0
            cols.append(e)
            rhs.append(-1.0 if i < m else 0.0)
            if i < m:
                cols.append([-x for x in e])
                rhs.append(-1.0)
        tpl = _BOX[key] = (cols, rhs)
    return tpl


def _slacks_at(
    prob: _Problem, z: FloatArray, soft: list[int], m: int
) -> tuple[FloatArray, dict[int, float]]:
    """v from a stage's solution z (clipped to the box: quadprog meets it only to rounding)
    and the slacks (original units) of the ``soft`` groups there."""
    adl, cl = prob.adl, prob.cl
    if m == 1:
        v0 = float(z[0])
        v0 = -1.0 if v0 < -1.0 else 1.0 if v0 > 1.0 else v0
        rows = prob.rows
        slacks = {g: max(0.0, *[adl[i][0] * v0 + cl[i] for i in rows[g]]) for g in soft}
        return np.array([v0]), slacks
    v = np.minimum(np.maximum(z[:m], -1.0), 1.0)
    vals = [
        sum(x * y for x, y in zip(r, v.tolist(), strict=True)) + ci
        for r, ci in zip(adl, cl, strict=True)
    ]
    return v, {g: max(0.0, *vals[prob.groups[g]]) for g in soft}


def fast(
    data: ScaledQP,
    entry: _Entry,
    ad: FloatArray,
    c: FloatArray,
    n: FloatArray,
    a_fast: FloatArray,
) -> FloatArray | None:
    """m > 1, every soft row hard, with the linear term ``a_fast`` (of the solve's u_ref);
    returns w = -v (the rows then enter quadprog's C^T w >= b as (ad/n) . w >= c/n without a
    negation), or None if infeasible (or not finite)."""
    _div(ad.T, n, entry.C_rows)
    _div(c, n, entry.b_rows)
    if not math.isfinite(sum(entry.b_rows.tolist())):
        return None
    try:
        w: FloatArray = _solve_qp(data.G_fast, a_fast, entry.C, entry.b, 0)[0]
    except ValueError:
        return None
    return w if np.isfinite(w).all() else None


def fast_scalar(
    data: ScaledQP, al: list[float], cl: list[float], nl: list[float], a_fast: FloatArray
) -> float | None:
    """:func:`fast` for m = 1, the rows given by their slopes ``al`` in u, values ``cl`` at
    v = 0 and norms ``nl`` in v (they enter as sign(a) w >= c / n, after the box
    -1 <= w <= 1); returns w = -v, or None."""
    signs = [1.0, -1.0, *[1.0 if x > 0.0 else -1.0 for x in al]]
    rhs = [-1.0, -1.0, *[y / nx if nx else math.inf for y, nx in zip(cl, nl, strict=True)]]
    try:
        w0 = float(_solve_qp(data.G_fast, a_fast, np.array([signs]), np.array(rhs), 0)[0][0])
    except ValueError:
        return None
    return w0 if math.isfinite(w0) else None


def stage_once(
    data: ScaledQP,
    prob: _Problem,
    fixed: dict[int, float],
    hard: list[int],
    soft: list[int],
    *,
    with_input: bool,
    widen: float = 1.0,
) -> tuple[FloatArray, dict[int, float]]:
    """One QP in z = (v, t): rows of ``fixed`` groups at their allowed slack (plus
    ``stage_tol`` margin), rows of ``hard`` groups at 0, rows of ``soft`` groups with a
    slack variable t_j each (slack = nu_j t_j, nu_j = the group's largest row norm in v).
    Objective: the soft groups' weighted slack cost plus the input cost (``with_input``; its
    linear term ``prob.q``) or the proximal term, all divided by the largest curvature. Raises _Infeasible.
    Returns v and the slacks (original units) of the ``soft`` groups at v."""
    prob.normalize(data.log_2k)
    m = data.m
    soft = [g for g in soft if prob.nu[g] > 0.0]
    p = len(soft)
    log_curv = [prob.log_hi[g] for g in soft]
    gdiag: list[float] = []  # G's diagonal when it is diagonal (slack-only stages)
    alin: list[float] = []
    mu = _MU
    if with_input:
        log_top = max([data.log_h_hi, *log_curv])
        G = np.zeros((m + p, m + p))
        G[:m, :m] = data.vh * numerics.exp(-log_top)
        a = np.zeros(m + p)
        a[:m] = prob.q * -numerics.exp(-log_top)
        for t, lc in enumerate(log_curv):
            G[m + t, m + t] = max(numerics.exp(lc - log_top), _MIN_CURV)
    else:
        if p == 1:
            # One group: minimize t^2/2 + t (same minimizer as t^2 for t >= 0) so that
            # the objective keeps slope 1 at t = 0 and the proximal term cannot buy slack.
            gdiag = [_MU] * m + [1.0]
            alin = [0.0] * m + [-1.0]
        else:
            log_top = max(log_curv)
            gam = [max(numerics.exp(lc - log_top), _MIN_CURV) for lc in log_curv]
            mu = _MU * min(gam)
            gdiag = [mu] * m + gam
            alin = [0.0] * (m + p)
        G = np.diag(gdiag) if m + p > 2 else np.array([[gdiag[0], 0.0], [0.0, gdiag[1]]])
        a = np.array(alin)
    cols, rhs = _stage_constraints(data, prob, fixed, hard, soft, widen)
    C = np.array(cols).T
    bvec = np.array(rhs)
    prob.solves += 1
    try:
        out = _solve_qp(G, a, C, bvec, 0)
        if p > 1 and not with_input:
            # A weighted slack level: its quadratic slack cost is flat near zero slacks,
            # where the proximal term would bias the result by ~mu. Proximal-point steps
            # (re-centre the term on the last solution) converge to the unbiased
            # minimizer: in one step at a vertex, geometrically on a smooth piece.
            for _ in range(_PROX_STEPS):
                previous = out[0][:m]
                a[:m] = mu * previous
                prob.solves += 1
                out = _solve_qp(G, a, C, bvec, 0)
                if np.abs(out[0][:m] - previous).max() <= 4.0 * _EPS:
                    break
    except ValueError as exc:
        raise _Infeasible(str(exc)) from None
    z = out[0]
    if not with_input and len(out[5]):
        z = _active_set_polish(z, gdiag, alin, m, cols, rhs, out[5])
    if not math.isfinite(sum(z.tolist())):
        raise ArithmeticError("quadprog returned a non-finite solution")
    return _slacks_at(prob, z, soft, m)


def _stage_constraints(
    data: ScaledQP,
    prob: _Problem,
    fixed: dict[int, float],
    hard: list[int],
    soft: list[int],
    widen: float,
) -> tuple[list[list[float]], list[float]]:
    """A stage's constraints as quadprog columns (C^T z >= b): the box, the rows of
    ``fixed`` and ``hard`` groups, and the rows of ``soft`` groups with their slack
    variables. Raises _Infeasible for a violated constant row of a hard group."""
    m, p = data.m, len(soft)
    adn, cn, nn, rows, nu = prob.adn, prob.cn, prob.nn, prob.rows, prob.nu
    box_cols, box_rhs = _box_template(m, p)  # v >= -1, -v >= -1, t >= 0
    cols = list(box_cols)
    rhs = list(box_rhs)
    pad = [0.0] * p
    tol = data.stage_tol * widen
    for g in (*fixed, *hard):
        allowed = fixed.get(g)
        scale = 1.0 / nu[g] if nu[g] > 0.0 else 1.0
        for i in rows[g]:
            ni, ci = nn[i], cn[i]
            if ni * nu[g] <= _FLAT:  # a row that does not depend on u
                if allowed is None and ci > 0.0:
                    raise _Infeasible(f"group {data.group_names[g]!r}: violated constant row")
                continue
            # a.v + c <= allowed (+ margin)  <=>  (-a/n).v >= (c - allowed - margin)/n,
            # all in the group's normalized units
            if allowed is None:
                h = ci
            else:
                al = allowed * scale
                h = ci - al - tol * (al + abs(ci) + ni)
            cols.append([-x / ni for x in adn[i]] + pad)
            rhs.append(h / ni)
    for t, g in enumerate(soft):
        for i in rows[g]:
            w = math.sqrt(nn[i] * nn[i] + 1.0)
            col = [-x / w for x in adn[i]] + pad
            col[m + t] = 1.0 / w
            cols.append(col)
            rhs.append(cn[i] / w)
    return cols, rhs
