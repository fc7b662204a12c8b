"""Tests of lbsc_fmi.control.qp against an exact rational reference (scalar input).

For scalar u the weighted objective

    J(u) = 1/2 H u^2 + sum_j K_j max(0, max_i (a_ji u + b_ji))^2

is convex and piecewise quadratic on [u_min, u_max]; its pieces are delimited by the roots of
the rows, the crossings of rows of one group, and the bounds. The reference computes all of
them in rational arithmetic (fractions.Fraction of the exact float inputs) and minimizes J
exactly: convexity makes J(breakpoint) unimodal along the sorted breakpoints, so a binary
search finds the breakpoint with the least J and the exact minimizer lies on one of its two
adjacent pieces, where J is one quadratic with a rational vertex.
"""

from __future__ import annotations

import dataclasses
import inspect
import itertools
import math
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import quadprog
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from qp_oracles import oracle_optimum, slack_qp

import lbsc_fmi.control.qp.outcome as qp_outcome
import lbsc_fmi.control.qp.stage as qp_stage
from lbsc_fmi.bench.qp import benchmark_qp
from lbsc_fmi.control.qp import PriorityQP, QPResult
from lbsc_fmi.control.qp.result import _new_result
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.numerics import matmul

M = 1650.0
G_ACC = 9.81
U_MAX = 0.3 * M * G_ACC  # c_a M g
U_MIN = -0.3 * M * G_ACC  # -c_d M g
H_PAPER = 1.0 / M**2
EPS = 2.0**-52

Rows = list[tuple[Fraction, Fraction]]

#: (scalar_exact, core) of the m = 1 solvers: the closed form on the reference and on the
#: compiled core (lbsc_fmi/control/qp/_cscalar.c), and quadprog (the same on both cores)
MODES = pytest.mark.parametrize(
    ("scalar_exact", "core"),
    [
        pytest.param(True, "reference", id="closed-form"),
        pytest.param(False, "reference", id="quadprog"),
        pytest.param(True, "compiled", id="compiled"),
    ],
)
CORES = pytest.mark.parametrize("core", ["reference", "compiled"])


# --------------------------------------------------------------------- exact reference


def _exact(groups: list[tuple[list[float], list[float]]]) -> list[Rows]:
    return [[(Fraction(a), Fraction(b)) for a, b in zip(A, B, strict=True)] for A, B in groups]


def _slack(rows: Rows, u: Fraction) -> Fraction:
    if not rows:
        return Fraction(0)
    s = max(a * u + b for a, b in rows)
    return s if s > 0 else Fraction(0)


def _J(u: Fraction, H: Fraction, groups: list[Rows], K: list[Fraction]) -> Fraction:
    val = H * u * u / 2
    for rows, k in zip(groups, K, strict=True):
        s = _slack(rows, u)
        if s:
            val += k * s * s
    return val


def _breakpoints(groups: list[Rows], lo: Fraction, hi: Fraction) -> list[Fraction]:
    pts = {lo, hi}
    for rows in groups:
        for a, b in rows:
            if a:
                r = -b / a
                if lo < r < hi:
                    pts.add(r)
        for (a1, b1), (a2, b2) in itertools.combinations(rows, 2):
            if a1 != a2:
                r = (b2 - b1) / (a1 - a2)
                if lo < r < hi:
                    pts.add(r)
    return sorted(pts)


def _piece_min(
    p: Fraction, q: Fraction, H: Fraction, groups: list[Rows], K: list[Fraction]
) -> Fraction:
    """Exact minimizer of J on [p, q], on which every group's active row is fixed."""
    mid = (p + q) / 2
    alpha, beta = H / 2, Fraction(0)
    for rows, k in zip(groups, K, strict=True):
        if rows:
            a, b = max(rows, key=lambda r: r[0] * mid + r[1])
            if a * mid + b > 0:
                alpha += k * a * a
                beta += 2 * k * a * b
    return min(max(-beta / (2 * alpha), p), q)


def exact_weighted_min(
    H: float, groups: list[tuple[list[float], list[float]]], K: list[float], lo: float, hi: float
) -> tuple[Fraction, Fraction]:
    """(J*, u*) exactly."""
    ex = _exact(groups)
    Hf, Kf = Fraction(H), [Fraction(k) for k in K]
    pts = _breakpoints(ex, Fraction(lo), Fraction(hi))
    vals: dict[int, Fraction] = {}

    def J_at(i: int) -> Fraction:
        if i not in vals:
            vals[i] = _J(pts[i], Hf, ex, Kf)
        return vals[i]

    # first i with J(p_{i+1}) >= J(p_i): the differences change sign once (convexity)
    left, right = 0, len(pts) - 1
    while left < right:
        mid = (left + right) // 2
        if J_at(mid + 1) >= J_at(mid):
            right = mid
        else:
            left = mid + 1
    best_u = pts[left]
    best = J_at(left)
    for i in (left - 1, left):
        if 0 <= i < len(pts) - 1:
            u = _piece_min(pts[i], pts[i + 1], Hf, ex, Kf)
            val = _J(u, Hf, ex, Kf)
            if val < best:
                best, best_u = val, u
    return best, best_u


def exact_min_slack(A: list[float], b: list[float], lo: float, hi: float) -> Fraction:
    rows = _exact([(A, b)])[0]
    return min(_slack(rows, u) for u in _breakpoints([rows], Fraction(lo), Fraction(hi)))


def J_float_u(
    u: float, H: float, groups: list[tuple[list[float], list[float]]], K: list[float]
) -> Fraction:
    return _J(Fraction(u), Fraction(H), _exact(groups), [Fraction(k) for k in K])


def _as_rows(groups: list[tuple[list[float], list[float]]]) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.array(A, dtype=float).reshape(-1, 1), np.array(b, dtype=float)) for A, b in groups]


def test_reference_against_brute_force() -> None:
    """Sanity of the oracle: nothing on a grid or found by Brent's method beats it, and
    Brent's method (exact for unimodal functions up to its tolerance) comes close to it."""
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(3)
    for _ in range(20):
        groups = [
            (list(rng.normal(size=3)), list(rng.normal(size=3))),
            (list(rng.normal(size=2)), list(rng.normal(size=2))),
        ]
        K = [float(10 ** rng.uniform(-1, 2)), float(10 ** rng.uniform(-1, 2))]
        Jstar, ustar = exact_weighted_min(0.7, groups, K, -2.0, 3.0)
        assert -2.0 <= ustar <= 3.0
        assert _J(ustar, Fraction(0.7), _exact(groups), [Fraction(k) for k in K]) == Jstar

        def f(u: float, groups: list = groups, K: list = K) -> float:
            return float(J_float_u(float(u), 0.7, groups, K))

        grid = min(f(u) for u in np.linspace(-2.0, 3.0, 2001))
        brent = minimize_scalar(f, bounds=(-2.0, 3.0), method="bounded", options={"xatol": 1e-12})
        best = min(brent.fun, f(-2.0), f(3.0))  # Brent stops just short of a bound
        assert float(Jstar) <= min(grid, best) * (1 + 1e-15)
        assert best - float(Jstar) <= 1e-6 * max(1.0, float(Jstar))


# --------------------------------------------------------------------- the property test

_LOG_MAG = st.floats(min_value=-6.0, max_value=3.0)
# O(1) factors: the magnitudes come from the per-group scale, and coefficients 1e-300 below
# their neighbours are a separate test (test_extreme_magnitudes)
_UNIT = st.tuples(st.sampled_from([-1.0, 1.0]), st.floats(1e-3, 1.0)).map(lambda t: t[0] * t[1])


@st.composite
def scalar_problems(draw: st.DrawFn) -> dict:
    kind = draw(st.sampled_from(["paper", "lbsc-n", "random"]))
    n_groups = draw(st.integers(1, 3))
    if kind == "random":
        mag = 10 ** draw(st.floats(-3.0, 4.0))
        lo = -mag * draw(st.floats(0.01, 2.0))
        hi = mag * draw(st.floats(0.01, 2.0))
        H = 10 ** draw(st.floats(-8.0, 3.0))
        weights = [10 ** draw(st.floats(-3.0, 30.0)) for _ in range(n_groups)]
    else:
        lo, hi, H = U_MIN, U_MAX, H_PAPER
        weights = ([1e30, 1e20, 1e10] if kind == "paper" else [1e30] * 3)[:n_groups]
    width = hi - lo
    groups = []
    for _ in range(n_groups):
        # (the paper's CBF/CLF rows scale like (something)/M)
        scale = 10 ** draw(_LOG_MAG) if kind == "random" else 10 ** draw(st.floats(-1.0, 1.5)) / M
        A: list[float] = []
        b: list[float] = []
        for _ in range(draw(st.integers(1, 4))):
            a = 0.0 if draw(st.integers(0, 19)) == 0 else scale * draw(_UNIT)
            if a:
                root = lo + width * draw(st.floats(-0.5, 1.5))
                bb = -a * root
            else:
                bb = scale * width * draw(_UNIT)
            A.append(a)
            b.append(bb)
        groups.append((A, b))
    return {"kind": kind, "lo": lo, "hi": hi, "H": H, "weights": weights, "groups": groups}


def _paper(weights: list[float], groups: list) -> dict:
    return {
        "kind": "paper",
        "lo": U_MIN,
        "hi": U_MAX,
        "H": H_PAPER,
        "weights": weights,
        "groups": groups,
    }


# Counterexamples hypothesis found during development (each once broke a version).
_FOUND = [
    _paper([1e30], [([0.0, 0.0, 0.0006060606060606061], [-5.886, -5.886, 2.943000000000015])]),
    {
        "kind": "random",
        "lo": -0.15636094287362579,
        "hi": 1.0,
        "H": 1.0,
        "weights": [1e24],
        "groups": [([0.109375], [0.017101978126802822])],
    },
    _paper(
        [1e30, 1e20, 1e10],
        [
            ([-0.00045454545454545455], [-2.2072499999999997]),
            ([0.0], [-5.886]),
            ([0.0, 0.0, 0.0006060606060606061], [-5.886, -5.886, 2.943]),
        ],
    ),
    _paper(
        [1e30, 1e20],
        [
            (
                [6.060606060606061e-05, 0.0, 0.0, -4.7348484848484853e-07],
                [-0.2943, -0.5886, -0.5886, -0.0022992187499954017],
            ),
            ([4.734848484848485e-05, 0.0, 0.006060606060606061], [0.229921875, -58.86, -29.43]),
        ],
    ),
    _paper(
        [1e30, 1e20],
        [
            ([-0.0006060606060606061], [-2.937114]),
            (
                [0.0, -0.00045454545454545455, 6.060606060606061e-07],
                [-5.886, -2.2072499999999997, 0.002943],
            ),
        ],
    ),
    _paper(
        [1e30],
        [
            (
                [-0.00045454545454545455, 0.00030303030303030303, 0.0, -0.00030303030303030303],
                [-2.2072499999999997, -0.0, -5.886, 0.36787500000000006],
            )
        ],
    ),
    _paper(
        [1e30, 1e20],
        [
            ([0.0, 0.0, 0.0, 0.0006060606060606061], [-5.886, -5.886, -5.886, 2.9429999411399996]),
            ([-0.0006060606060606061, -6.060606060606061e-07], [-2.943, 0.0042305625]),
        ],
    ),
    _paper(
        [1e30, 1e20],
        [
            ([-0.0006060606060606061, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.4715]),
            ([0.0006060606060606061], [2.943]),
        ],
    ),
    {
        "kind": "random",
        "lo": -0.01,
        "hi": 1.5984755216277609,
        "H": 1.0,
        "weights": [1.0, 1.0],
        "groups": [([0.0], [-1.6084755216277609]), ([-0.171875], [-0.00171875])],
    },
    _paper(
        [1e30, 1e20, 1e10],
        [
            ([-6.060606060606061e-07], [-0.0014930235303001558]),
            ([0.0006060606060606061], [-2.943]),
            ([0.0], [-5.886]),
        ],
    ),
    _paper(
        [1e30, 1e20],
        [
            (
                [0.0, -6.060606060606061e-07, 0.0, 0.0006060606060606061],
                [-5.886, -0.0029429999966241655, -5.886, 2.943],
            ),
            ([0.0006060606060606061], [2.943]),
        ],
    ),
    _paper(
        [1e30, 1e20],
        [
            (
                [0.0006060606060606061, 0.0, 0.0, -1.1837121212121212e-06],
                [2.943, -5.886, -5.886, -0.005748046874699548],
            ),
            ([0.0006060606060606061], [2.943]),
        ],
    ),
    {
        "kind": "random",
        "lo": -0.5,
        "hi": 2.0,
        "H": 1.0,
        "weights": [1e15, 1.0, 1.0],
        "groups": [
            ([-1000.0, 500.0], [-500.0, 250.00000000125]),
            ([0.0], [-2.5]),
            ([-1.0], [-0.5]),
        ],
    },
    # A weighted level whose cost is a nonzero constant over an interval (g1's constant row,
    # g0 zero for u <= 0): every point of it minimizes the level, and the level below (g2)
    # must choose among them; the closed form returned a single point (found in CI).
    {
        "kind": "paper",
        "lo": -4855.95,
        "hi": 4855.95,
        "H": 3.6730945821854913e-07,
        "weights": [1e30, 1e20, 1e10],
        "groups": [
            ([1.893939393939394e-05], [-0.0]),
            ([0.0, -0.0006060606060606061], [0.1839375, -2.943]),
            ([0.006060606060606061], [29.43]),
        ],
    },
    # The same, where the flat interval ends at a crossing of g1's constant row with its
    # other row: F there exceeds the constant by the rounding of that row (an ulp of its
    # terms), so exact equality missed the interval's other end (found locally by
    # hypothesis; fixed by comparing F to the rounding of F).
    {
        "kind": "paper",
        "lo": -4855.95,
        "hi": 4855.95,
        "H": 3.6730945821854913e-07,
        "weights": [1e30, 1e20, 1e10],
        "groups": [
            ([9.46969696969697e-06], [-0.045984375]),
            ([0.0, 0.00030303030303030303], [0.1839375, 1.4715]),
            ([-0.006060606060606061], [29.43]),
        ],
    },
]


#: How many of ``_FOUND`` the golden outputs (tests/data/qp_golden.npz) were captured with.
_FOUND_AT_CAPTURE = len(_FOUND) - 2


def _with_found(test: Callable[..., None]) -> Callable[..., None]:
    for problem in _FOUND:
        test = example(problem=problem)(test)
    return test


def _exact_optimum_test(examples: int) -> Callable[..., None]:
    @MODES
    @settings(
        max_examples=examples,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @_with_found
    @given(problem=scalar_problems())
    def test(problem: dict, scalar_exact: bool, core: str) -> None:
        lo, hi, H, K, groups = (problem[k] for k in ("lo", "hi", "H", "weights", "groups"))
        assert_near_exact_optimum(lo, hi, H, K, groups, scalar_exact, core)

    return test


def _documented(test: Callable[..., None], doc: str) -> Callable[..., None]:
    test.__doc__ = doc
    return test


_EXACT_DOC = """(a) never fails; (b) weighted objective within 1e-6 relative of the exact optimum, plus
    the floor below; (c) a lone top-priority group gets its exact minimal slack.

    Floor of (b), two parts, both about what double precision can resolve:
    1. the objective increase from moving u by 4 ulps of max(|u_min|, |u_max|) away from the
       exact minimizer (by convexity the larger of J(u* +- delta) - J*): no double u can be
       closer than half an ulp, quadprog computes the scaled input v in [-1, 1] to about an
       ulp, and u = D v + mid adds one rounding;
    2. at the solver's u, the cost of whatever slack is smaller than the rounding error of
       evaluating its own row (4 eps of |a_i u| + |b_i|): its sign is not decidable in double
       precision. A strict lower level pushes u onto the boundary of a higher level's zero
       set, where the exact slack of the rounded u is +-1e-16; with K = 1e30 that alone can
       cost more than the input cost.
    Neither part forgives a slack or input cost that is off by more than rounding. Floor of
    (c): 1e-9 of the row magnitude max_i |a_i| max(|u_min|, |u_max|) + |b_i| (the rounding of
    the row itself is 1e-16 of that).
    """
#: 1,500 hypothesis problems per mode in the default run (the explicit counterexamples first);
#: the thorough run, 10,000 per mode, is marked slow (CI runs it: ``pytest -m slow``).
test_matches_exact_weighted_optimum = _documented(_exact_optimum_test(1_500), _EXACT_DOC)
test_matches_exact_weighted_optimum_thoroughly = pytest.mark.slow(
    _documented(_exact_optimum_test(10_000), _EXACT_DOC)
)


def assert_near_exact_optimum(
    lo: float,
    hi: float,
    H: float,
    K: list[float],
    groups: list[tuple[list[float], list[float]]],
    scalar_exact: bool,
    core: str = "reference",
) -> None:
    """The assertions (a)-(c) of test_matches_exact_weighted_optimum."""
    names = [f"g{j}" for j in range(len(groups))]
    groups_k = list(zip(names, K, strict=True))
    qp = PriorityQP(groups_k, H, lo, hi, scalar_exact=scalar_exact, core=core)
    rows = _as_rows(groups)
    res = qp.solve(rows)
    assert res.status == "optimal", res.message  # (a)
    u = float(res.u[0])
    assert lo <= u <= hi
    Jstar, ustar = exact_weighted_min(H, groups, K, lo, hi)
    Ju = J_float_u(u, H, groups, K)
    Hf, ex, Kf = Fraction(H), _exact(groups), [Fraction(k) for k in K]
    # floor 1: representability of u* (4 ulps of the bound magnitude)
    delta = Fraction(4.0 * EPS * max(abs(lo), abs(hi)))
    floor = max(_J(ustar - delta, Hf, ex, Kf), _J(ustar + delta, Hf, ex, Kf)) - Jstar
    # floor 2: slack that is below the rounding of its own row at u (4 eps of the row's
    # terms) is undetectable in double precision: forgive its cost
    uf = Fraction(u)
    for (A, b), exact_rows, k in zip(groups, ex, Kf, strict=True):
        if exact_rows:
            s = _slack(exact_rows, uf)
            e = Fraction(4 * EPS * max(abs(a * u) + abs(bb) for a, bb in zip(A, b, strict=True)))
            floor += k * (s * s - max(Fraction(0), s - e) ** 2)
    assert Ju - Jstar <= Fraction(1e-6) * Jstar + floor, (  # (b)
        float(Ju),
        float(Jstar),
        u,
        float(ustar),
        qp.levels(rows),
    )
    # the reported objective is J(u) evaluated in floating point: each slack to within
    # 4 eps of its row's terms
    err = 0.0
    for (A, b), k, s in zip(groups, K, res.slacks, strict=True):
        e = 4 * EPS * max(abs(a * u) + abs(bb) for a, bb in zip(A, b, strict=True))
        err += k * (2 * s + e) * e
    assert abs(res.objective - float(Ju)) <= 1e-12 * float(Ju) + err
    if qp.levels(rows)[0] == ["g0"]:  # (c)
        A, b = groups[0]
        smin = exact_min_slack(A, b, lo, hi)
        scale = max(abs(a) * max(abs(lo), abs(hi)) + abs(bb) for a, bb in zip(A, b, strict=True))
        s_u = _slack(ex[0], Fraction(u))
        assert s_u <= smin + Fraction(1e-9) * max(smin, Fraction(scale)), (float(s_u), float(smin))


@MODES
@pytest.mark.parametrize("mag", [1e-250, 1e-150, 1e100, 1e130])
def test_extreme_magnitudes(mag: float, scalar_exact: bool, core: str) -> None:
    """Rows from 1e-250 to 1e130 (objective terms up to 1e290) and rows many orders flatter
    than their group's steepest: still exact (products K nu^2 that would under- or overflow
    are never formed)."""
    groups = [
        ([mag, -mag, 1e-9 * mag], [0.3 * mag, 0.2 * mag, 0.5 * mag]),
        ([2.0, 1e-12], [1.0, 3e-12]),
    ]
    for K in ([1e30, 1e20], [1.0, 1.0], [1e-3, 1e10]):
        assert_near_exact_optimum(-3.0, 2.0, 0.7, K, groups, scalar_exact, core)


# --------------------------------------------------------------------- explicit priorities


def exact_lexicographic(
    groups: list[tuple[list[float], list[float]]], lo: float, hi: float
) -> tuple[list[Fraction], Fraction]:
    """Strict priorities in list order, then the input cost 1/2 H u^2: each group's slack is
    minimized over the set the groups before it left, exactly."""
    L, U = Fraction(lo), Fraction(hi)
    slacks = []
    for rows in _exact(groups):
        s = min(_slack(rows, u) for u in _breakpoints([rows], L, U))
        slacks.append(s)
        for a, b in rows:  # {u: a u + b <= s}
            if a > 0:
                U = min(U, (s - b) / a)
            elif a < 0:
                L = max(L, (s - b) / a)
    return slacks, min(max(Fraction(0), L), U)


@MODES
@settings(max_examples=1000, deadline=None)
@_with_found
@given(problem=scalar_problems())
def test_explicit_priorities_are_lexicographic(
    problem: dict, scalar_exact: bool, core: str
) -> None:
    lo, hi, H, groups = problem["lo"], problem["hi"], problem["H"], problem["groups"]
    levels = [[(f"g{j}", 1.0)] for j in range(len(groups))]
    qp = PriorityQP.from_priorities(levels, H, lo, hi, scalar_exact=scalar_exact, core=core)
    res = qp.solve(_as_rows(groups))
    assert res.ok, res.message
    slacks, ustar = exact_lexicographic(groups, lo, hi)
    u = Fraction(float(res.u[0]))
    bound = max(abs(lo), abs(hi))
    slop = Fraction(4 * EPS * bound)
    for rows, s_exact, (A, b) in zip(_exact(groups), slacks, groups, strict=True):
        scale = max(abs(a) * bound + abs(bb) for a, bb in zip(A, b, strict=True))
        assert _slack(rows, u) <= s_exact + Fraction(1e-9) * max(s_exact, Fraction(scale))
        # the solver lets a decided level exceed its optimum by its rounding: up to 1e4 x 2.2e-16
        # of the group's row magnitude (any row near the optimum can carry that rounding, also
        # a steep one crossing a flat one there), which shifts u by up to that much over the
        # slope of the row that is active beside the optimum, at worst the group's flattest
        for a in A:
            if a:
                slop += Fraction(2e-15) * (s_exact + Fraction(scale)) / Fraction(abs(a))
    # and the input cost (1/2 H u^2, monotone in |u|) is no worse than the exact
    # lexicographic one (the position of u itself is not asserted: it can be undetermined)
    assert abs(u) <= abs(ustar) + slop


# --------------------------------------------------------------------- regression: literal QP


def _paper_rows() -> list[tuple[np.ndarray, np.ndarray]]:
    # safety (second-order CBF rows): 1000 N <= u <= 3000 N, both satisfiable;
    # stability (CLF row with v - v_d = 5 m/s): wants u <= -2000 N, conflicting with safety.
    A_s = np.array([[-1.0 / M], [1.0 / M]])
    b_s = np.array([1000.0 / M, -3000.0 / M])
    A_c = np.array([[5.0 / M]])
    b_c = np.array([5.0 * 2000.0 / M])
    return [(A_s, b_s), (A_c, b_c)]


@CORES
def test_literal_paper_qp_fails_where_ours_is_right(core: str) -> None:
    """The paper's QP handed to quadprog literally (variables u, eps, eta; G = diag(M^-2,
    2e30, 2e20)) is declared "constraints are inconsistent" on this feasible problem (CVXOPT
    ends with status 'unknown' on it); ours returns the exact answer: u on the safety boundary
    1000 N, safety slack 0, stability slack 5 * 3000 / M."""
    (A_s, b_s), (A_c, b_c) = _paper_rows()
    G = np.diag([H_PAPER, 2e30, 2e20])
    C = np.array(
        [
            [-A_s[0, 0], 1.0, 0.0],
            [-A_s[1, 0], 1.0, 0.0],
            [-A_c[0, 0], 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
        ]
    ).T
    bvec = np.array([b_s[0], b_s[1], b_c[0], U_MIN, -U_MAX])
    with pytest.raises(ValueError, match="inconsistent"):
        quadprog.solve_qp(G, np.zeros(3), C, bvec, 0)

    qp = PriorityQP.from_weights(1e30, 1e20, H_PAPER, U_MIN, U_MAX, core=core)
    res = qp.solve(_paper_rows())
    assert res.ok
    assert res.u[0] == pytest.approx(1000.0, abs=1e-9)
    assert res.slack("safety") <= 1e-15
    assert res.slack("stability") == pytest.approx(5.0 * 3000.0 / M, rel=1e-12)
    groups = [([-1.0 / M, 1.0 / M], [1000.0 / M, -3000.0 / M]), ([5.0 / M], [5.0 * 2000.0 / M])]
    Jstar, ustar = exact_weighted_min(H_PAPER, groups, [1e30, 1e20], U_MIN, U_MAX)
    # the weighted optimum gives up 7.5e-6 N of safety margin; the lexicographic answer is
    # within the bound r = (2 K_eta a_c^2) / (2 K_eps a_s^2) = 25e-10 of its objective
    assert float(ustar) == pytest.approx(1000.0, abs=1e-5)
    assert 0 <= res.objective / float(Jstar) - 1 <= 2.5e-9 * 1.0001


@CORES
def test_lbsc_n_trades_safety_for_stability(core: str) -> None:
    """Equal weights (LBSC-N) make one level: both slacks end up positive, as the weighted
    problem says; the paper's weights keep safety exact."""
    rows = [
        (np.array([[-1.0 / M]]), np.array([1000.0 / M])),
        (np.array([[1.0 / M]]), np.array([1000.0 / M])),
    ]
    n = PriorityQP.from_weights(1e30, 1e30, H_PAPER, U_MIN, U_MAX, core=core)
    assert n.levels(rows) == [["safety", "stability"], ["input"]]
    res = n.solve(rows)
    assert res.u[0] == pytest.approx(0.0, abs=1e-9)
    assert res.slack("safety") == pytest.approx(1000.0 / M, rel=1e-9)
    assert res.slack("stability") == pytest.approx(1000.0 / M, rel=1e-9)
    paper = PriorityQP.from_weights(1e30, 1e20, H_PAPER, U_MIN, U_MAX, core=core).solve(rows)
    assert paper.slack("safety") <= 1e-15
    assert paper.u[0] == pytest.approx(1000.0, abs=1e-9)


# --------------------------------------------------------------------- m = 2 against CVXOPT


@pytest.mark.numerics
def test_two_inputs_against_cvxopt() -> None:
    cvxopt = pytest.importorskip("cvxopt")
    options = {"show_progress": False, "abstol": 1e-9, "reltol": 1e-9, "feastol": 1e-9}
    rng = np.random.default_rng(11)
    discarded: list[str] = []  # both oracles failed: not the project's fault, not counted
    for _ in range(200):
        R = rng.normal(size=(2, 2))
        H = R @ R.T + np.eye(2)
        lo = -rng.uniform(1.0, 5.0, size=2)
        hi = rng.uniform(1.0, 5.0, size=2)
        K = rng.uniform(1.0, 100.0, size=2)
        data = []
        for _ in range(2):
            k = int(rng.integers(1, 4))
            data.append((rng.normal(size=(k, 2)), rng.normal(size=k) * 3.0))
        qp = PriorityQP([("a", K[0]), ("b", K[1])], H, lo, hi)
        res = qp.solve(data)
        assert res.ok
        # reference: variables (u1, u2, s1, s2), explicit slacks
        P, p, G, h = slack_qp(data, H, K, lo, hi)
        x, status = oracle_optimum(cvxopt, P, p, G, h, options)
        if x is None:  # both oracles failed (not the solver)
            discarded.append(status)
            continue
        ref_obj = 0.5 * x @ P @ x  # at the oracle's (interior-point, approximate) optimum
        assert res.objective <= ref_obj * (1 + 1e-8) + 1e-9
        assert res.objective >= ref_obj * (1 - 1e-6) - 1e-9
        assert np.allclose(res.u, x[:2], atol=1e-4)
    assert len(discarded) <= 4, f"both oracles failed on {len(discarded)} of 200: {discarded}"


def test_two_inputs_strict_priority() -> None:
    """m = 2 with the paper's weight ratio: the top group gets its minimal slack (an LP
    solved by scipy gives the reference), the second group the least given the first."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(5)
    for _ in range(100):
        H = np.diag(rng.uniform(0.5, 2.0, size=2))
        data = []
        for _ in range(2):
            A = rng.normal(size=(3, 2))
            A *= (rng.uniform(0.5, 2.0, size=3) / np.linalg.norm(A, axis=1))[:, None]
            data.append((A, rng.normal(size=3) * 2.0))
        qp = PriorityQP([("safety", 1e30), ("stability", 1e20)], H, [-1.0, -1.0], [1.0, 1.0])
        assert qp.levels(data) == [["safety"], ["stability"], ["input"]]
        res = qp.solve(data)
        assert res.ok
        A, b = data[0]
        lp = linprog(
            [0.0, 0.0, 1.0],
            A_ub=np.hstack([A, -np.ones((3, 1))]),
            b_ub=-b,
            bounds=[(-1.0, 1.0), (-1.0, 1.0), (0.0, None)],
        )
        assert res.slacks[0] <= lp.x[2] + 1e-9 * (1.0 + lp.x[2])


# --------------------------------------------------------------------- failures and fallbacks


def _paper_qp(scalar_exact: bool = True, core: str = "reference") -> PriorityQP:
    kw = {"scalar_exact": scalar_exact, "core": core}
    return PriorityQP.from_weights(1e30, 1e20, H_PAPER, U_MIN, U_MAX, **kw)


@pytest.mark.parametrize("where", ["A", "b"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@CORES
def test_non_finite_data_gives_invalid_status_and_fallback(
    where: str, bad: float, core: str
) -> None:
    rows = _paper_rows()
    A, b = rows[1]
    A, b = A.copy(), b.copy()
    if where == "A":
        A[0, 0] = bad
    else:
        b[0] = bad
    rows[1] = (A, b)
    res = _paper_qp(core=core).solve(rows, fallback=[1e6])
    assert res.status == "invalid-data"
    assert not res.ok
    assert "stability" in res.message
    assert res.u[0] == U_MAX  # the fallback, projected onto the bounds
    assert all(math.isnan(s) for s in res.slacks)
    res = _paper_qp(core=core).solve(rows)
    assert res.status == "invalid-data" and res.u[0] == 0.0


def test_solver_failure_is_reported_with_safe_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*args: object) -> None:
        raise ValueError("matrix G is not positive definite")

    monkeypatch.setattr(qp_stage, "_solve_qp", broken)
    # safety needs u >= 1000 and u <= 3000; the fallback must respect it (quadprog path)
    res = _paper_qp(scalar_exact=False).solve(_paper_rows(), fallback=[-4000.0])
    assert res.status == "solver-failed"
    assert "positive definite" in res.message and "LP" in res.message
    assert 1000.0 - 1e-6 <= res.u[0] <= 3000.0 + 1e-6
    assert res.slack("safety") <= 1e-9


def test_solver_failure_with_lp_failure_uses_projected_fallback(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def nan_solution(G: np.ndarray, *args: object) -> tuple:
        n = G.shape[0]
        return (
            np.full(n, math.nan),
            math.nan,
            np.zeros(n),
            np.zeros(2),
            np.zeros(0),
            np.zeros(0, int),
        )

    monkeypatch.setattr(qp_stage, "_solve_qp", nan_solution)

    class Failed:
        status = 2
        x = np.array([math.nan, math.nan])

    monkeypatch.setattr(qp_outcome, "linprog", lambda *a, **k: Failed())
    res = _paper_qp(scalar_exact=False).solve(_paper_rows(), fallback=[-1e9])
    assert res.status == "solver-failed"
    assert res.u[0] == U_MIN
    assert "fallback" in res.message


@CORES
def test_infeasible_safety_minimizes_safety_violation(core: str) -> None:
    """Safety asks for u >= 1.2 u_max: the input saturates at u_max (the least violation)."""
    rows = [
        (np.array([[-1.0 / M]]), np.array([1.2 * U_MAX / M])),
        (np.array([[1.0 / M]]), np.array([0.0])),
    ]
    res = _paper_qp(core=core).solve(rows)
    assert res.ok
    assert res.u[0] == U_MAX
    assert res.slack("safety") == pytest.approx(0.2 * U_MAX / M, rel=1e-12)


@CORES
def test_empty_groups_and_constant_rows(core: str) -> None:
    qp = _paper_qp(core=core)
    res = qp.solve([(np.zeros((0, 1)), np.zeros(0)), (np.zeros((0, 1)), np.zeros(0))])
    assert res.ok and res.u[0] == 0.0 and res.slacks == (0.0, 0.0)
    # a constant violated row fixes that slack; the other rows still act
    # (the row u >= 500 stays below that slack near u = 0, so the input cost wins: u = 0)
    rows = [
        (np.array([[0.0], [-1.0 / M]]), np.array([2.0, 500.0 / M])),
        (np.zeros((0, 1)), np.zeros(0)),
    ]
    res = qp.solve(rows)
    assert res.ok
    assert res.slack("safety") == 2.0
    assert res.u[0] == pytest.approx(0.0, abs=1e-9)
    rows[0] = (np.array([[0.0], [-1.0 / M]]), np.array([2.0, 8000.0 / M]))
    res = qp.solve(rows)  # slack 2 for u >= 8000 - 2 M only: the least input there
    assert res.u[0] == pytest.approx(8000.0 - 2.0 * M, abs=1e-9)
    rows[0] = (np.array([[0.0], [-1.0 / M]]), np.array([2.0, 9000.0 / M]))
    res = qp.solve(rows)  # now the row dominates everywhere: least slack at u = u_max
    assert res.u[0] == pytest.approx(U_MAX, rel=1e-14)  # within the stage margin
    assert res.slack("safety") == pytest.approx((9000.0 - U_MAX) / M, rel=1e-12)


# --------------------------------------------------------------------- argument validation


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"groups": [("safety", -1.0)]}, "safety"),
        ({"groups": [("safety", math.nan)]}, "safety"),
        ({"groups": [("a", 1.0), ("a", 2.0)]}, "duplicate"),
        ({"H": -1.0}, "H"),
        ({"H": [[1.0, 0.0], [0.0, 1.0]]}, "H"),
        ({"u_min": 5.0, "u_max": 1.0}, "u_min"),
        ({"u_min": -math.inf}, "u_min"),
        ({"priorities": [0, 1]}, "priorities"),
        ({"rel_accuracy": 0.0}, "rel_accuracy"),
        ({"stage_tol": -1.0}, "stage_tol"),
    ],
)
def test_bad_arguments_raise_config_error(kwargs: dict, name: str) -> None:
    args = {"groups": [("safety", 1e30)], "H": H_PAPER, "u_min": U_MIN, "u_max": U_MAX}
    args.update(kwargs)
    groups = args.pop("groups")
    with pytest.raises(ConfigError, match=name):
        PriorityQP(groups, **args)


def test_non_positive_definite_matrix_h() -> None:
    with pytest.raises(ConfigError, match="H"):
        PriorityQP([("a", 1.0)], [[1.0, 2.0], [2.0, 1.0]], [-1, -1], [1, 1])
    with pytest.raises(ConfigError, match="H"):
        PriorityQP([("a", 1.0)], [[1.0, 0.5], [0.0, 1.0]], [-1, -1], [1, 1])


@CORES
def test_bad_rows_raise_config_error(core: str) -> None:
    qp = _paper_qp(core=core)
    with pytest.raises(ConfigError, match="rows"):
        qp.solve([_paper_rows()[0]])
    with pytest.raises(ConfigError, match=r"rows\[1\]"):
        qp.solve([_paper_rows()[0], (np.ones((2, 1)), np.ones(3))])
    with pytest.raises(ConfigError, match="H"):
        qp.solve(_paper_rows(), H=0.0)


def test_result_accessors_and_benchmark_smoke() -> None:
    res = _paper_qp().solve(_paper_rows())
    assert res.slack("stability") == res.slacks[1]
    with pytest.raises(ConfigError, match="nope"):
        res.slack("nope")
    # the solves build results with _new_result (no frozen-dataclass __init__): the same
    # object as the constructor's, field for field, and still frozen
    names = [f.name for f in dataclasses.fields(QPResult)]
    assert list(inspect.signature(_new_result).parameters) == names
    u = np.array([1.5])
    made = QPResult(u, (0.0, 2.0), "optimal", 3.5, 3, 1, "msg", ("a", "b"), True, 2)
    built = _new_result(u, (0.0, 2.0), "optimal", 3.5, 3, 1, "msg", ("a", "b"), True, 2)
    assert type(built) is QPResult and built == made and repr(built) == repr(made)
    assert [getattr(built, nm) for nm in names] == [getattr(made, nm) for nm in names]
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.status = "x"  # type: ignore[misc]
    assert dataclasses.replace(built, status="x").status == "x"
    stats = benchmark_qp(200)
    assert {"median_us", "p99_us", "fast_path_median_us", "staged_median_us"} <= set(stats)


# --------------------------------------------------------------------- golden outputs

GOLDEN = Path(__file__).parent / "data" / "qp_golden.npz"
_RESULT_FIELDS = ("objective", "n_levels", "n_solves", "fast_path")


def golden_cases() -> list[tuple[dict, list, dict]]:
    """~250 seeded problems over every path of the solver: (constructor kwargs, rows, solve
    kwargs). m = 1 of the paper's shape (LBSC, LBSC-N), random magnitudes and weights,
    declared priorities, both ``scalar_exact``; m = 2 and 3 with weighted and strict levels;
    non-finite and overflowing data; a per-call H."""
    rng = np.random.default_rng(20240611)
    cases: list[tuple[dict, list, dict]] = []

    def col(x: np.ndarray) -> np.ndarray:
        return x.reshape(-1, 1)

    for i in range(100):  # the paper's shape (benchmark_qp's problems, with a zero row or two)
        exact = i % 3 != 2
        K_eta = 1e30 if i % 5 == 0 else 1e20
        r1, r2 = sorted(rng.uniform(-1.5 * U_MAX, 1.5 * U_MAX, size=2))
        s = rng.uniform(0.5, 2.0)
        dv = rng.uniform(-10.0, 10.0) if i % 7 else 0.0
        A_s, b_s = np.array([-s / M, s / M]), np.array([s * r1 / M, -s * r2 / M])
        A_c, b_c = np.array([dv / M]), np.array([-dv * rng.uniform(-1.5, 1.5) * U_MAX / M])
        if i % 11 == 0:
            A_c, b_c = np.r_[A_c, 0.0], np.r_[b_c, rng.normal()]
        kw = {"groups": [("safety", 1e30), ("stability", K_eta)], "scalar_exact": exact}
        kw |= {"H": H_PAPER, "u_min": U_MIN, "u_max": U_MAX}
        rows = [(col(A_s) if i % 2 else A_s, b_s), (col(A_c), b_c)]
        cases.append((kw, rows, {"fallback": [100.0]} if i % 4 == 0 else {}))
    for i in range(50):  # random magnitudes, weights, row counts; some priorities
        ng = int(rng.integers(1, 4))
        mag = 10 ** rng.uniform(-3.0, 4.0)
        lo, hi = -mag * rng.uniform(0.01, 2.0), mag * rng.uniform(0.01, 2.0)
        rows = []
        for _ in range(ng):
            k = int(rng.integers(0 if i % 9 == 0 else 1, 5))
            a = 10 ** rng.uniform(-6.0, 3.0) * rng.choice([-1.0, 1.0], size=k)
            a[rng.uniform(size=k) < 0.1] = 0.0
            b = -a * (lo + (hi - lo) * rng.uniform(-0.5, 1.5, size=k)) + 1e-3 * rng.normal(size=k)
            rows.append((col(a), b))
        weights = 10 ** rng.uniform(-3.0, 30.0, size=ng)
        kw = {"groups": [(f"g{j}", float(w)) for j, w in enumerate(weights)]}
        kw |= {"H": 10 ** rng.uniform(-8.0, 3.0), "u_min": lo, "u_max": hi}
        kw["scalar_exact"] = bool(i % 2)
        if i % 5 == 0:
            kw["priorities"] = [int(p) for p in rng.integers(0, 2, size=ng)]
        cases.append((kw, rows, {}))
    for i in range(80):  # m = 2, 3
        m = 2 if i < 60 else 3
        R = rng.normal(size=(m, m))
        H = matmul(R, R.T) + np.eye(m)  # not R @ R.T: BLAS rounds per CPU, the inputs would too
        lo, hi = -rng.uniform(1.0, 5.0, size=m), rng.uniform(1.0, 5.0, size=m)
        if i % 4 == 1:
            lo, hi = lo + 3.0, hi + 3.0
        K = [1e30, 1e20] if i % 3 == 0 else list(rng.uniform(1.0, 100.0, size=2))
        rows = []
        for _ in range(2):
            k = int(rng.integers(1, 4))
            rows.append((rng.normal(size=(k, m)), rng.normal(size=k) * (3.0 if i % 2 else 0.5)))
        kw = {"groups": [("a", float(K[0])), ("b", float(K[1]))], "H": H}
        kw |= {"u_min": lo, "u_max": hi}
        if i % 10 == 7:
            kw["priorities"] = [0, 1]
        cases.append((kw, rows, {"H": H + np.eye(m)} if i % 13 == 5 else {}))
    for i in range(60):  # three strict levels (m = 1 on quadprog, m = 2), one group (m = 2)
        m = 1 if i < 30 else 2
        ng = 1 if i >= 52 else 3
        rows = []
        for _ in range(ng):
            k = int(rng.integers(1, 4))
            A = rng.normal(size=(k, m)) * 10 ** rng.uniform(-1.0, 1.0) / M
            A[rng.uniform(size=k) < 0.2] = 0.0
            roots = rng.uniform(-1.5, 1.5, size=(k, m)) * U_MAX
            rows.append((A, -np.einsum("ij,ij->i", A, roots) - 1e-3 * rng.uniform(size=k)))
        kw = {"groups": [("a", 1e30), ("b", 1e20), ("c", 1e10)][:ng], "H": np.eye(m) * H_PAPER}
        kw |= {"u_min": np.full(m, U_MIN), "u_max": np.full(m, U_MAX), "scalar_exact": False}
        cases.append((kw, rows, {}))
    # the counterexamples hypothesis had found when the golden outputs were captured (later
    # ones are checked against the exact reference, not against pre-refactor outputs)
    for problem in _FOUND[:_FOUND_AT_CAPTURE]:
        for exact in (True, False):
            kw = {"groups": [(f"g{j}", w) for j, w in enumerate(problem["weights"])]}
            kw |= {"H": problem["H"], "u_min": problem["lo"], "u_max": problem["hi"]}
            cases.append(({**kw, "scalar_exact": exact}, _as_rows(problem["groups"]), {}))
    paper = {"groups": [("safety", 1e30), ("stability", 1e20)], "H": H_PAPER}
    paper |= {"u_min": U_MIN, "u_max": U_MAX}
    rows2 = [(np.ones((2, 2)), np.array([0.5, math.nan])), (np.ones((1, 2)), np.zeros(1))]
    cases.append(({**paper, "H": np.eye(2), "u_min": [-1.0, -1.0], "u_max": [1.0, 1.0]}, rows2, {}))
    for exact in (True, False):
        for bad in (math.nan, math.inf):  # invalid data
            (A_s, b_s), (A_c, b_c) = _paper_rows()
            cases.append(({**paper, "scalar_exact": exact}, [(A_s, b_s), (A_c, b_c * bad)], {}))
        for mag in (1e-250, 1e100, 1e130, 1e200):  # sums that overflow or underflow
            rows = [(np.array([[mag], [-mag], [1e-9 * mag]]), np.array([0.3, 0.2, 0.5]) * mag)]
            rows.append((np.array([[2.0], [1e-12]]), np.array([1.0, 3e-12])))
            kw = {"groups": [("a", 1e30), ("b", 1e20)], "H": 0.7, "u_min": -3.0, "u_max": 2.0}
            cases.append(({**kw, "scalar_exact": exact}, rows, {}))
        cases.append(({**paper, "scalar_exact": exact}, _paper_rows(), {"H": 2.0 * H_PAPER}))
    return cases


def golden_results(core: str = "reference") -> dict[str, np.ndarray]:
    """The solver's outputs on :func:`golden_cases` (on ``core``), as flat arrays."""
    out: dict[str, list] = {k: [] for k in ("u", "u_len", "slacks", "slacks_len", "status")}
    out |= {k: [] for k in _RESULT_FIELDS}
    for kw, rows, solve_kw in golden_cases():
        kw = dict(kw)
        kw["core"] = core
        res = PriorityQP(kw.pop("groups"), kw.pop("H"), kw.pop("u_min"), kw.pop("u_max"), **kw)
        res = res.solve(rows, **solve_kw)
        out["u"] += res.u.tolist()
        out["u_len"].append(res.u.size)
        out["slacks"] += list(res.slacks)
        out["slacks_len"].append(len(res.slacks))
        out["status"].append(res.status)
        for k in _RESULT_FIELDS:
            out[k].append(getattr(res, k))
    return {k: np.array(v, dtype=str if k == "status" else None) for k, v in out.items()}


#: quadprog's outputs (m >= 2, scalar_exact False) against the golden file: NumPy builds its
#: matrices with BLAS, whose kernels round differently per CPU (measured: 4.3e-15 relative
#: at most between OpenBLAS Haswell and Prescott); the closed form is scalar arithmetic and
#: deterministic functions (lbsc_fmi.numerics): the same bits on every CPU.
GOLDEN_QUADPROG_REL = 1e-12


def golden_mismatches(got: dict[str, np.ndarray], want: Any) -> list[str]:
    """What differs between ``got`` and the golden outputs: bit for bit where a case is
    solved in closed form, u and the slacks within GOLDEN_QUADPROG_REL of max(|value|, 1)
    where quadprog solves it (not its objective there: slack weights up to 1e30 times
    rounding-level slacks of 1e-16 move it by 1e-2), the statuses, level and solve counts
    and the fast-path flag exactly."""
    found = []
    exact_case = np.array(
        [kw.get("scalar_exact", True) and np.size(kw["u_min"]) == 1 for kw, _, _ in golden_cases()]
    )
    for key, lengths in (("u", got["u_len"]), ("slacks", got["slacks_len"]), ("objective", None)):
        per = np.ones(len(exact_case), dtype=int) if lengths is None else lengths.astype(int)
        exact = np.repeat(exact_case, per)
        v, w = got[key], want[key]
        same_bits = v.view(np.uint64) == w.view(np.uint64)
        both_nan = np.isnan(v) & np.isnan(w)
        with np.errstate(invalid="ignore"):
            near = np.abs(v - w) <= GOLDEN_QUADPROG_REL * np.maximum(np.abs(w), 1.0)
        ok = same_bits | (~exact & (near | both_nan | (key == "objective")))
        if not ok.all():
            bad = np.flatnonzero(~ok)[:5]
            found.append(f"{key}[{bad.tolist()}]: {v[bad].tolist()} != {w[bad].tolist()}")
    for key in ("u_len", "slacks_len", "status", *_RESULT_FIELDS[1:]):
        if not np.array_equal(got[key], want[key]):
            found.append(f"{key} differs")
    return found


@pytest.mark.numerics
@CORES
def test_golden_outputs_are_unchanged(core: str) -> None:
    """u, slacks and the rest of every result are those the solver gave before it was
    restructured (tests/data/capture_qp_golden.py wrote them, at commit 02b757d), on both
    cores: bit for bit in closed form, to rounding where quadprog solves (golden_mismatches)."""
    want = np.load(GOLDEN)
    got = golden_results(core)
    assert set(got) == set(want.files)
    assert len(got["status"]) >= 200
    for k, v in got.items():
        assert v.dtype == want[k].dtype and v.shape == want[k].shape, k
    assert golden_mismatches(got, want) == []


@pytest.mark.numerics
def test_the_golden_comparison_catches_a_real_change(monkeypatch: pytest.MonkeyPatch) -> None:
    """A change of one line, the input cost scaled by 1 + 1e-9 in every problem, is caught
    in closed form and where quadprog solves."""
    original = PriorityQP.__init__

    def scaled(self, groups, H, *args, **kw):  # type: ignore[no-untyped-def]
        original(self, groups, np.asarray(H, dtype=float) * (1 + 1e-9), *args, **kw)

    monkeypatch.setattr(PriorityQP, "__init__", scaled)
    found = golden_mismatches(golden_results("reference"), np.load(GOLDEN))
    assert any(f.startswith("u[") for f in found) and any(f.startswith("objective[") for f in found)
