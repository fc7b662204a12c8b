"""The active-set polish: a slack stage re-solved on quadprog's active set without the
proximal term (measure (3) in :mod:`.stage`)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from lbsc_fmi.control.qp.problem import _EPS
from lbsc_fmi.control.qp.result import FloatArray


def _active_set_polish(
    z: FloatArray,
    gdiag: list[float],
    alin: list[float],
    m: int,
    cols: list[list[float]],
    rhs: list[float],
    active: npt.NDArray[np.int32],
) -> FloatArray:
    """Re-solve a slack stage on quadprog's active set without the proximal term.

    quadprog needs the term mu |v|^2 (G definite), which costs accuracy: its path goes through
    a 1/sqrt(mu) scaling (errors ~eps/sqrt(mu)) and the term biases smooth optima by ~mu. On
    the active set found, the stage's own KKT system (diagonal G without mu, linear term
    without the proximal centre; active constraints as equalities) is small and well
    conditioned when the active set determines the solution. The result is kept if it is
    finite, feasible to rounding, has non-negative multipliers (so it meets the stage's KKT
    conditions) and is not worse than quadprog's point; else quadprog's point stays (e.g. when
    the objective is flat along the active face and any point there is optimal)."""
    idx = (active - 1).tolist()  # quadprog numbers constraints from 1
    nz = len(gdiag)
    d = [0.0] * m + gdiag[m:]
    lin = [0.0] * m + alin[m:]
    if nz == 2 and len(idx) == 2:  # scalar input, one slack, a vertex: Cramer's rule
        (p1, q1), (p2, q2) = cols[idx[0]], cols[idx[1]]
        r1, r2 = rhs[idx[0]], rhs[idx[1]]
        det = p1 * q2 - q1 * p2
        if not det:
            return z
        zl = [(r1 * q2 - q1 * r2) / det, (p1 * r2 - r1 * p2) / det]
        # multipliers from N lam = gradient (N = [[p1, p2], [q1, q2]]), which must be >= 0
        g0, g1 = 0.0, d[1] * zl[1] - lin[1]
        l1, l2 = (g0 * q2 - p2 * g1) / det, (p1 * g1 - q1 * g0) / det
        if min(l1, l2) < -1e-12 * (1.0 + abs(g1)):
            return z
    else:
        na = len(idx)
        N = np.array([cols[i] for i in idx]).T  # (nz, na)
        kkt = np.zeros((nz + na, nz + na))
        kkt[:nz, :nz] = np.diag(d)
        kkt[:nz, nz:] = -N
        kkt[nz:, :nz] = N.T
        try:
            sol = np.linalg.solve(kkt, np.array(lin + [rhs[i] for i in idx]))
        except np.linalg.LinAlgError:
            return z
        if not np.isfinite(sol).all():
            return z
        lam = sol[nz:]
        if (lam < -1e-12 * (1.0 + np.abs(lam).max())).any():
            return z
        zl = sol[:nz].tolist()
    if not all(math.isfinite(x) for x in zl):
        return z
    zq = z.tolist()
    slack = 4.0 * _EPS * (1.0 + max(map(abs, rhs)))
    if nz == 2:
        (x0, x1), (y0, y1) = zl, zq
        worst_p = max([r - c0 * x0 - c1 * x1 for (c0, c1), r in zip(cols, rhs, strict=False)])
        worst = max([r - c0 * y0 - c1 * y1 for (c0, c1), r in zip(cols, rhs, strict=False)])
    else:
        Cm, bv = np.array(cols), np.array(rhs)
        worst_p = float((bv - Cm.dot(zl)).max())
        worst = float((bv - Cm.dot(zq)).max())
    if worst_p > slack:
        return z
    if worst <= slack:
        # Both feasible: keep quadprog's point only if it is better beyond the rounding of the
        # objective (gradient times a few ulps of z) -- tiny slacks are differences of O(1)
        # row terms, which a KKT solve resolves no better than quadprog does.
        f_p = sum([0.5 * di * x * x - li * x for di, li, x in zip(d, lin, zl, strict=False)])
        f_q = sum([0.5 * di * x * x - li * x for di, li, x in zip(d, lin, zq, strict=False)])
        noise = (
            4.0
            * _EPS
            * sum(
                [
                    (abs(di * x) + abs(li)) * (1.0 + abs(x))
                    for di, li, x in zip(d, lin, zq, strict=False)
                ]
            )
        )
        if f_p > f_q + noise:
            return z
    return np.array(zl)
