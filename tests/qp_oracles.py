"""The independent reference for two-input QPs (tests/test_qp.py, tests/test_qp_reference.py):
the weighted problem written with explicit slacks, solved by CVXOPT, and by SciPy's SLSQP
where CVXOPT reports no optimum (seen: "unknown" under another CPU's BLAS)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def slack_qp(
    data: Sequence[tuple[np.ndarray, np.ndarray]],
    H: np.ndarray,
    K: Sequence[float],
    lo: np.ndarray,
    hi: np.ndarray,
    u_ref: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """min 1/2 x'Px + p'x s.t. Gx <= h over x = (u1, u2, s_1, .., s_g): the input cost
    1/2 (u - u_ref)'H(u - u_ref) less its constant 1/2 u_ref'H u_ref, K_j s_j^2, each group's
    rows A u + b <= s_j, s_j >= 0 and the box."""
    g = len(data)
    n = 2 + g
    P = np.zeros((n, n))
    P[:2, :2] = H
    for j in range(g):
        P[2 + j, 2 + j] = 2 * K[j]
    p = np.zeros(n)
    if u_ref is not None:
        p[:2] = -H @ u_ref
    Gi, h = [], []
    for j, (A, b) in enumerate(data):
        for r in range(A.shape[0]):
            row = np.zeros(n)
            row[:2], row[2 + j] = A[r], -1.0
            Gi.append(row)
            h.append(-b[r])
    for j in range(g):
        row = np.zeros(n)
        row[2 + j] = -1.0
        Gi.append(row)
        h.append(0.0)
    for c in range(2):
        e = np.zeros(n)
        e[c] = 1.0
        Gi += [e, -e]
        h += [hi[c], -lo[c]]
    return P, p, np.array(Gi), np.array(h)


def second_oracle(P: np.ndarray, p: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """min 1/2 x'Px + p'x s.t. Gx <= h by SciPy's SLSQP (tight tolerances), None if it fails."""
    from scipy.optimize import minimize

    res = minimize(
        lambda x: 0.5 * x @ P @ x + p @ x,
        np.zeros(P.shape[0]),
        jac=lambda x: P @ x + p,
        constraints=[{"type": "ineq", "fun": lambda x: h - G @ x, "jac": lambda x: -G}],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    return np.asarray(res.x) if res.success and np.all(G @ res.x <= h + 1e-9) else None


def oracle_optimum(
    cvxopt: Any, P: np.ndarray, p: np.ndarray, G: np.ndarray, h: np.ndarray, options: dict
) -> tuple[np.ndarray | None, str]:
    """CVXOPT's optimum, or SLSQP's where CVXOPT reports none; None if both fail (with
    CVXOPT's status)."""
    sol = cvxopt.solvers.qp(
        cvxopt.matrix(P), cvxopt.matrix(p), cvxopt.matrix(G), cvxopt.matrix(h), options=options
    )
    if sol["status"] == "optimal":
        return np.array(sol["x"]).ravel(), sol["status"]
    return second_oracle(P, p, G, h), sol["status"]
