"""PriorityQP with a reference input u_ref against independent references.

The objective is J(u) = 1/2 (u - u_ref)^T H (u - u_ref) + sum_j K_j s_j(u)^2 over the box.
For scalar u it is convex and one quadratic between consecutive breakpoints (the bounds, the
rows' roots, the crossings of two rows of one group); :func:`exact_min` enumerates every
breakpoint and every piece's vertex in rational arithmetic (fractions.Fraction of the exact
float inputs) and keeps the least, sanity-checked against a fine grid with a local polish.
For m = 2 the oracle is CVXOPT on the explicit-slack QP with the linear term -H u_ref (SciPy's
SLSQP when CVXOPT fails), as in tests/test_qp.py. Also: ``traded`` on the paper's and on
CBF-CLF-Helper's ACC weights, and the boundary checks of u_ref.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from qp_oracles import oracle_optimum, slack_qp
from test_qp import CORES, MODES  # the m = 1 solvers and the cores, as test_qp runs them

from lbsc_fmi.control.qp import PriorityQP, QPResult
from lbsc_fmi.errors import ConfigError

M = 1650.0
G_ACC = 9.81
U_MAX = 0.3 * M * G_ACC
U_MIN = -U_MAX
H_PAPER = 1.0 / M**2
H_HELPER = 2.0 / M**2  # CBF-CLF-Helper's ACC: weight.input = 2 / m^2
K_HELPER = 0.01  # its CLF slack weight
EPS = 2.0**-52

Groups = list[tuple[list[float], list[float]]]
ExactRows = list[tuple[Fraction, Fraction]]


# --------------------------------------------------------------------- exact reference, m = 1


def _exact(groups: Groups) -> list[ExactRows]:
    return [[(Fraction(a), Fraction(b)) for a, b in zip(A, B, strict=True)] for A, B in groups]


def _slack(rows: ExactRows, u: Fraction) -> Fraction:
    s = max((a * u + b for a, b in rows), default=Fraction(0))
    return s if s > 0 else Fraction(0)


def _J(
    u: Fraction, H: Fraction, u_ref: Fraction, groups: list[ExactRows], K: list[Fraction]
) -> Fraction:
    e = u - u_ref
    return H * e * e / 2 + sum(
        (k * _slack(r, u) ** 2 for r, k in zip(groups, K, strict=True)), Fraction(0)
    )


def _breakpoints(groups: list[ExactRows], lo: Fraction, hi: Fraction) -> list[Fraction]:
    pts = {lo, hi}
    for rows in groups:
        pts.update(-b / a for a, b in rows if a)
        pts.update(
            (b2 - b1) / (a1 - a2)
            for (a1, b1), (a2, b2) in itertools.combinations(rows, 2)
            if a1 != a2
        )
    return sorted(p for p in pts if lo <= p <= hi)


def exact_min(
    H: float, u_ref: float, groups: Groups, K: list[float], lo: float, hi: float
) -> tuple[Fraction, Fraction]:
    """(J*, u*) exactly: the least J over every breakpoint and every piece's vertex (on a
    piece each group's active row is fixed, so J is H/2 (u - u_ref)^2 + sum K (a u + b)^2
    over the groups whose active row is positive there, with a rational vertex)."""
    ex, Hf, rf = _exact(groups), Fraction(H), Fraction(u_ref)
    Kf = [Fraction(k) for k in K]
    pts = _breakpoints(ex, Fraction(lo), Fraction(hi))
    cands = list(pts)
    for p, q in itertools.pairwise(pts):
        mid = (p + q) / 2
        num, den = Hf * rf, Hf
        for rows, k in zip(ex, Kf, strict=True):
            if rows:
                a, b = max(rows, key=lambda r, mid=mid: r[0] * mid + r[1])
                if a * mid + b > 0:
                    num -= 2 * k * a * b
                    den += 2 * k * a * a
        cands.append(min(max(num / den, p), q))
    return min((_J(u, Hf, rf, ex, Kf), u) for u in cands)


def exact_lexicographic(
    groups: Groups, u_ref: float, lo: float, hi: float
) -> tuple[list[Fraction], Fraction]:
    """Strict priorities in list order, then the input cost: each group's least slack over
    the set the groups before it left, then u_ref clipped onto what is left."""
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
    return slacks, min(max(Fraction(u_ref), L), U)


def _rows(groups: Groups) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.array(A, dtype=float).reshape(-1, 1), np.array(b, dtype=float)) for A, b in groups]


def _qp(problem: dict, scalar_exact: bool = True, core: str = "reference") -> PriorityQP:
    groups = [(f"g{j}", k) for j, k in enumerate(problem["weights"])]
    lo, hi = problem["lo"], problem["hi"]
    return PriorityQP(groups, problem["H"], lo, hi, scalar_exact=scalar_exact, core=core)


def _J_float(u: np.ndarray, H: float, u_ref: float, groups: Groups, K: list[float]) -> np.ndarray:
    """J at every point of ``u`` in floating point (the sanity check's brute force)."""
    val = 0.5 * H * (u - u_ref) ** 2
    for (A, b), k in zip(groups, K, strict=True):
        s = np.max([a * u + bb for a, bb in zip(A, b, strict=True)], axis=0)
        val += k * np.maximum(s, 0.0) ** 2
    return val


def test_reference_against_grid_and_polish() -> None:
    """Sanity of the oracle: no point of a fine grid beats it, and a golden-section polish
    of the best grid cell (J is convex) reaches it (also with u_ref outside the box)."""
    rng = np.random.default_rng(17)
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    for i in range(40):
        groups = [
            (list(rng.normal(size=3)), list(rng.normal(size=3))),
            (list(rng.normal(size=2)), list(rng.normal(size=2))),
        ]
        K = [float(10 ** rng.uniform(-1, 2)), float(10 ** rng.uniform(-1, 2))]
        H = float(10 ** rng.uniform(-1, 1))
        u_ref = float(rng.uniform(-2.0, 3.0) if i % 2 else rng.uniform(-8.0, 9.0))
        Jstar, ustar = exact_min(H, u_ref, groups, K, -2.0, 3.0)
        assert -2.0 <= ustar <= 3.0
        grid = np.linspace(-2.0, 3.0, 20001)
        vals = _J_float(grid, H, u_ref, groups, K)
        k = int(np.argmin(vals))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        for _ in range(100):
            c, d = b - golden * (b - a), a + golden * (b - a)
            fc, fd = _J_float(np.array([c, d]), H, u_ref, groups, K)
            a, b = (a, d) if fc <= fd else (c, b)
        best = float(_J_float(np.array([a, b]), H, u_ref, groups, K).min())
        assert float(Jstar) <= vals.min() * (1 + 1e-12)
        assert abs(best - float(Jstar)) <= 1e-10 * max(1.0, float(Jstar)), (best, float(Jstar))
        assert abs(a - float(ustar)) <= 1e-6


# --------------------------------------------------------------------- the property test, m = 1

_UNIT = st.tuples(st.sampled_from([-1.0, 1.0]), st.floats(1e-3, 1.0)).map(lambda t: t[0] * t[1])


@st.composite
def problems(draw: st.DrawFn) -> dict:
    """Problems of the paper's shape (LBSC weights), of CBF-CLF-Helper's (a small stability
    weight that competes with H), with weights drawn to compete with H, and random ones; and
    a u_ref inside the box or up to 10 box widths outside."""
    kind = draw(st.sampled_from(["paper", "helper", "competing", "random"]))
    n_groups = draw(st.integers(1, 3))
    if kind in ("random", "competing"):
        mag = 10 ** draw(st.floats(-3.0, 4.0))
        lo, hi = -mag * draw(st.floats(0.01, 2.0)), mag * draw(st.floats(0.01, 2.0))
        H = 10 ** draw(st.floats(-8.0, 3.0))
    else:
        lo, hi = U_MIN, U_MAX
        H = H_PAPER if kind == "paper" else H_HELPER
    width = hi - lo
    groups: Groups = []
    weights: list[float] = []
    for j in range(n_groups):
        scale = (
            10 ** draw(st.floats(-1.0, 1.5)) / M
            if kind in ("paper", "helper")
            else 10 ** draw(st.floats(-6.0, 3.0))
        )
        if kind == "paper":
            weights.append([1e30, 1e20, 1e10][j])
        elif kind == "helper":
            weights.append(1e30 if j == 0 else K_HELPER)
        elif kind == "competing":  # 2 K (scale D)^2 within a factor 100 of H D^2
            weights.append(H / (2.0 * scale**2) * 10 ** draw(st.floats(-2.0, 2.0)))
        else:
            weights.append(10 ** draw(st.floats(-3.0, 30.0)))
        A: list[float] = []
        b: list[float] = []
        for _ in range(draw(st.integers(1, 4))):
            a = 0.0 if draw(st.integers(0, 19)) == 0 else scale * draw(_UNIT)
            A.append(a)
            if a:
                b.append(-a * (lo + width * draw(st.floats(-0.5, 1.5))))
            else:
                b.append(scale * width * draw(_UNIT))
        groups.append((A, b))
    if draw(st.booleans()):
        u_ref = lo + width * draw(st.floats(0.0, 1.0))
    else:
        out = width * 10 ** draw(st.floats(-3.0, 1.0))
        u_ref = lo - out if draw(st.booleans()) else hi + out
    return {"lo": lo, "hi": hi, "H": H, "weights": weights, "groups": groups, "u_ref": u_ref}


def assert_near_exact_optimum(problem: dict, scalar_exact: bool, core: str) -> None:
    """(a) optimal; (b) J(u) within 1e-6 relative of the exact optimum plus what double
    precision cannot resolve (tests/test_qp.py's floor: moving u by 4 ulps of the largest of
    the bounds and u_ref, and each slack below the rounding of its own row); (c) the reported
    objective is J at u, to rounding; (d) a lone top-priority group gets its least slack."""
    lo, hi, H, K, groups, u_ref = (
        problem[k] for k in ("lo", "hi", "H", "weights", "groups", "u_ref")
    )
    qp = _qp(problem, scalar_exact, core)
    rows = _rows(groups)
    res = qp.solve(rows, u_ref=u_ref)
    assert res.status == "optimal", res.message  # (a)
    u = float(res.u[0])
    assert lo <= u <= hi
    Jstar, ustar = exact_min(H, u_ref, groups, K, lo, hi)
    ex, Hf, rf, Kf, uf = (
        _exact(groups),
        Fraction(H),
        Fraction(u_ref),
        [Fraction(k) for k in K],
        Fraction(u),
    )
    Ju = _J(uf, Hf, rf, ex, Kf)
    delta = Fraction(4.0 * EPS * max(abs(lo), abs(hi), abs(u_ref)))
    floor = max(_J(ustar - delta, Hf, rf, ex, Kf), _J(ustar + delta, Hf, rf, ex, Kf)) - Jstar
    err = 0.0
    for (A, b), rows_j, k in zip(groups, ex, K, strict=True):
        e = 4 * EPS * max(abs(a * u) + abs(bb) for a, bb in zip(A, b, strict=True))
        s = _slack(rows_j, uf)
        floor += Fraction(k) * (s * s - max(Fraction(0), s - Fraction(e)) ** 2)
        err += k * (2 * float(s) + e) * e
    assert Ju - Jstar <= Fraction(1e-6) * Jstar + floor, (
        float(Ju),
        float(Jstar),
        u,
        float(ustar),
    )  # (b)
    assert abs(res.objective - float(Ju)) <= 1e-12 * float(Ju) + err  # (c)
    if qp.levels(rows)[0] == ["g0"]:  # (d)
        A, b = groups[0]
        smin = min(_slack(ex[0], p) for p in _breakpoints([ex[0]], Fraction(lo), Fraction(hi)))
        scale = max(abs(a) * max(abs(lo), abs(hi)) + abs(bb) for a, bb in zip(A, b, strict=True))
        assert _slack(ex[0], uf) <= smin + Fraction(1e-9) * max(smin, Fraction(scale))


def _exact_optimum_test(examples: int) -> Callable[..., None]:
    @MODES
    @settings(
        max_examples=examples,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(problem=problems())
    def test(problem: dict, scalar_exact: bool, core: str) -> None:
        assert_near_exact_optimum(problem, scalar_exact, core)

    return test


test_matches_exact_optimum_with_u_ref = _exact_optimum_test(300)
test_matches_exact_optimum_with_u_ref_thoroughly = pytest.mark.slow(_exact_optimum_test(5_000))


@MODES
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=problems())
def test_strict_levels_with_u_ref_are_lexicographic(
    problem: dict, scalar_exact: bool, core: str
) -> None:
    """Declared priorities: each group's slack is the least given the groups before it, and
    the input is no farther from u_ref than the exact lexicographic answer (u_ref clipped onto
    what the groups leave), up to the solver's stage margin; the input is traded with none."""
    lo, hi, H, groups, u_ref = (problem[k] for k in ("lo", "hi", "H", "groups", "u_ref"))
    levels = [[(f"g{j}", 1.0)] for j in range(len(groups))]
    qp = PriorityQP.from_priorities(levels, H, lo, hi, scalar_exact=scalar_exact, core=core)
    res = qp.solve(_rows(groups), u_ref=u_ref)
    assert res.ok, res.message
    assert res.traded == 0
    slacks, ustar = exact_lexicographic(groups, u_ref, lo, hi)
    u = Fraction(float(res.u[0]))
    bound = max(abs(lo), abs(hi))
    slop = Fraction(4 * EPS * max(bound, abs(u_ref)))
    for rows, s_exact, (A, b) in zip(_exact(groups), slacks, groups, strict=True):
        scale = max(abs(a) * bound + abs(bb) for a, bb in zip(A, b, strict=True))
        assert _slack(rows, u) <= s_exact + Fraction(1e-9) * max(s_exact, Fraction(scale))
        for a in A:  # a decided level may be exceeded by its rounding (see tests/test_qp.py)
            if a:
                slop += Fraction(2e-15) * (s_exact + Fraction(scale)) / Fraction(abs(a))
    assert abs(u - Fraction(u_ref)) <= abs(ustar - Fraction(u_ref)) + slop


# --------------------------------------------------------------------- exact special cases


@MODES
def test_u_equals_u_ref_when_no_row_binds(scalar_exact: bool, core: str) -> None:
    """u_ref inside the box and every row slack there: u is u_ref to a few ulps, every slack
    0, the objective 0 (to rounding); outside the box: the nearer bound (quadprog's stages
    meet it to 1e-12 relative: a weighted level's solve, its tolerances)."""
    rng = np.random.default_rng(23)
    for i in range(200):
        lo, hi = -rng.uniform(0.1, 2.0) * U_MAX, rng.uniform(0.1, 2.0) * U_MAX
        u_ref = float(rng.uniform(lo, hi))
        K = [1e30, 1e20] if i % 2 else [1.0, K_HELPER]
        groups = []
        for _ in range(2):  # rows a u + b <= 0 that hold at u_ref with a margin
            a = rng.normal(size=2) / M
            b = -a * u_ref - np.abs(a) * rng.uniform(1.0, 100.0, size=2)
            groups.append((a.tolist(), b.tolist()))
        problem = {"lo": lo, "hi": hi, "H": H_PAPER, "weights": K, "groups": groups}
        qp = _qp(problem, scalar_exact, core)
        res = qp.solve(_rows(groups), u_ref=u_ref)
        ulps = 8 * EPS * max(abs(lo), abs(hi))
        assert res.ok and res.slacks == (0.0, 0.0)
        assert abs(float(res.u[0]) - u_ref) <= ulps, (res.u[0], u_ref)
        assert res.objective <= 0.5 * H_PAPER * ulps**2
        tol = ulps if scalar_exact else 1e-12 * max(abs(lo), abs(hi))
        for outside, bound in ((hi + 10.0, hi), (lo - 1e6, lo)):
            res = qp.solve(_rows([(a, [x - 1e3 for x in b]) for a, b in groups]), u_ref=outside)
            assert abs(float(res.u[0]) - bound) <= tol


def _helper_rows(v: float) -> tuple[list[float], list[float], float]:
    """CBF-CLF-Helper's ACC at speed v (v_d = 24 m/s, clf_rate 5): its CBF row (headway
    z - 1.8 v at z = 100 m, front car at 14 m/s; slack here), its CLF row, and u_ref = the
    rolling resistance F_r = f0 + f1 v + f2 v^2."""
    f0, f1, f2, vd, v0, z = 0.1, 5.0, 0.25, 24.0, 14.0, 100.0
    Fr = f0 + f1 * v + f2 * v * v
    h = z - 1.8 * v
    # CBF: -(Lf h + Lg h u) - gamma h <= 0 with Lf h = (v0 - v) + 1.8 Fr / M, Lg h = -1.8 / M
    a_s, b_s = 1.8 / M, -((v0 - v) + 1.8 * Fr / M) - 5.0 * h
    e = v - vd  # CLF V = e^2: Lf V + Lg V u + 5 V <= eta, Lf V = -2 e Fr / M, Lg V = 2 e / M
    a_c, b_c = 2.0 * e / M, -2.0 * e * Fr / M + 5.0 * e * e
    return [a_s, a_c], [b_s, b_c], Fr


@CORES
def test_traded_on_the_paper_and_helper_weights(core: str) -> None:
    """With the paper's weights the stability slack is never weighed against the input cost
    (its curvature 2e20 |a D|^2 dwarfs H D^2: the CLF row is met, or conflicts with the
    bounds, whatever the input costs); with CBF-CLF-Helper's (stability weight 0.01) it is,
    and the CLF row binds at u_ref (v < v_d), so the weighted optimum gives it a positive
    slack; declared priorities never trade; the fast path (no row binds) gives 0. Both
    cores, solve and solve_scalar, the same."""
    paper = PriorityQP.from_weights(1e30, 1e20, H_PAPER, U_MIN, U_MAX, core=core)
    helper = PriorityQP.from_weights(1e30, K_HELPER, H_HELPER, U_MIN, U_MAX, core=core)
    strict = PriorityQP.from_priorities(
        [[("safety", 1e30)], [("stability", K_HELPER)]], H_HELPER, U_MIN, U_MAX, core=core
    )
    stability = 1 << 1
    for v in np.linspace(14.0, 23.8, 15):
        al, bl, Fr = _helper_rows(float(v))
        groups = [([al[0]], [bl[0]]), ([al[1]], [bl[1]])]
        safety, last = helper.levels(_rows(groups))
        assert safety == ["safety"] and sorted(last) == ["input", "stability"]
        for qp, want in ((paper, 0), (helper, stability), (strict, 0)):
            res = qp.solve_scalar(al, bl, (1, 1), None, Fr)
            assert res.ok and res.traded == want, (v, qp.weights, res)
            assert qp.solve(_rows(groups), u_ref=Fr) == res
        res = helper.solve_scalar(al, bl, (1, 1), None, Fr)
        assert res.slack("stability") > 0.0 and res.slack("safety") == 0.0
        # the helper's weighted optimum, exactly
        Jstar, ustar = exact_min(H_HELPER, Fr, groups, [1e30, K_HELPER], U_MIN, U_MAX)
        assert float(res.u[0]) == pytest.approx(float(ustar), rel=1e-12, abs=1e-9)
        assert res.objective == pytest.approx(float(Jstar), rel=1e-12)
    # at v = v_d the CLF row does not depend on u: in no level, nothing traded, u = u_ref
    al, bl, Fr = _helper_rows(24.0)
    for qp in (paper, helper):
        res = qp.solve_scalar(al, bl, (1, 1), None, Fr)
        assert res.traded == 0 and res.slacks == (0.0, 0.0)
        assert res.u[0] == pytest.approx(Fr, rel=1e-14)
    # a CLF row that holds at u_ref (v > v_d, its constant loosened): with the paper's weights
    # the all-hard fast path (0); with the helper's it is weighed in the input's level, at
    # zero slack (the bit is set: ``traded`` says which slacks were weighed, not which are > 0)
    al, bl, Fr = _helper_rows(26.0)
    bl[1] -= 40.0
    for qp, fast, want in ((paper, True, 0), (helper, False, stability)):
        res = qp.solve_scalar(al, bl, (1, 1), None, Fr)
        assert res.fast_path is fast and res.traded == want and res.slacks == (0.0, 0.0)
        assert res.u[0] == pytest.approx(Fr, rel=1e-14)


def _same(got: QPResult, want: QPResult) -> bool:
    """Every field the same, u to the bit (QPResult's == compares u as an array)."""
    return np.array_equal(got.u, want.u) and dataclasses.replace(got, u=want.u) == want


def test_traded_on_two_inputs() -> None:
    """m = 2 on quadprog: comparable weights share the input cost's level (both bits, also
    when their slacks end up zero), the paper's are alone above it (0), and take the fast
    path when no row binds (0)."""
    H = np.array([[2.0, 0.3], [0.3, 1.0]])
    rows = [(np.array([[1.0, 0.5]]), np.array([1.0])), (np.array([[-0.2, 1.0]]), np.array([0.8]))]
    u_ref = [0.5, -0.2]
    weighted = PriorityQP([("a", 3.0), ("b", 5.0)], H, [-1.0, -1.0], [1.0, 1.0])
    res = weighted.solve(rows, u_ref=u_ref)
    assert sorted(weighted.levels(rows)[-1]) == ["a", "b", "input"] and res.traded == 0b11
    assert res.slacks[0] > 0.0 and res.slacks[1] > 0.0
    paper = PriorityQP([("a", 1e30), ("b", 1e20)], H, [-1.0, -1.0], [1.0, 1.0])
    assert paper.solve(rows, u_ref=u_ref).traded == 0
    slack_rows = [(A, b - 10.0) for A, b in rows]
    res = weighted.solve(slack_rows, u_ref=u_ref)
    assert not res.fast_path and res.traded == 0b11 and res.slacks == (0.0, 0.0)
    assert np.allclose(res.u, u_ref, rtol=0.0, atol=1e-12)
    res = paper.solve(slack_rows, u_ref=u_ref)
    assert res.fast_path and res.traded == 0 and res.slacks == (0.0, 0.0)
    assert np.allclose(res.u, u_ref, rtol=0.0, atol=1e-14)


@MODES
@pytest.mark.parametrize(("lo", "hi", "u_ref"), [(-1.0, 1.0, -1.0), (0.0, 2.0, 0.0)])
def test_weighted_level_near_a_u_ref_far_from_the_centre(
    lo: float, hi: float, u_ref: float, scalar_exact: bool, core: str
) -> None:
    """The input cost shares a level with a group whose row binds 4e-9 inside the bound
    where u_ref sits (found by hypothesis): the closed form compares the level's cost about
    the input's own minimizer, so the 1e-17 between the vertex and the bound is resolved
    (as h/2 v^2 + q v it was lost in the rounding of -h/2 v_ref^2, v_ref = -1; with u_ref = 0
    the same on a box [0, 2], before u_ref existed)."""
    qp = PriorityQP([("g0", 0.5), ("g1", 0.5)], 1.0, lo, hi, scalar_exact=scalar_exact, core=core)
    root = lo + 2e-8  # the row u >= root
    groups = [([-0.5], [0.5 * root]), ([0.0], [-2.0])]
    res = qp.solve(_rows(groups), u_ref=u_ref)
    Jstar, ustar = exact_min(1.0, u_ref, groups, [0.5, 0.5], lo, hi)
    assert float(res.u[0]) == pytest.approx(float(ustar), rel=0.0, abs=1e-15)
    assert res.objective == pytest.approx(float(Jstar), rel=1e-9)
    assert res.traded == 0b01


# --------------------------------------------------------------------- m = 2 against CVXOPT


@pytest.mark.numerics
def test_two_inputs_with_u_ref_against_cvxopt() -> None:
    """Weighted levels (weights 0.01..100 against H ~ 1) with u_ref inside and outside the
    box: the objective and u of CVXOPT's optimum of the explicit-slack QP with the linear
    term -H u_ref (constant 1/2 u_ref' H u_ref added)."""
    cvxopt = pytest.importorskip("cvxopt")
    options = {"show_progress": False, "abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10}
    rng = np.random.default_rng(29)
    discarded: list[str] = []
    for i in range(150):
        R = rng.normal(size=(2, 2))
        H = R @ R.T + np.eye(2)
        lo, hi = -rng.uniform(1.0, 5.0, size=2), rng.uniform(1.0, 5.0, size=2)
        u_ref = lo + (hi - lo) * (
            rng.uniform(0.0, 1.0, size=2) if i % 2 else rng.uniform(-2.0, 3.0, size=2)
        )
        K = 10 ** rng.uniform(-2.0, 2.0, size=2)
        data = []
        for _ in range(2):
            k = int(rng.integers(1, 4))
            data.append((rng.normal(size=(k, 2)), rng.normal(size=k) * 3.0))
        res = PriorityQP([("a", K[0]), ("b", K[1])], H, lo, hi).solve(data, u_ref=u_ref)
        assert res.ok
        P, p, G, h = slack_qp(data, H, K, lo, hi, u_ref)
        x, status = oracle_optimum(cvxopt, P, p, G, h, options)
        if x is None:
            discarded.append(status)
            continue
        ref_obj = 0.5 * x @ P @ x + p @ x + 0.5 * u_ref @ H @ u_ref
        scale = 1.0 + 0.5 * u_ref @ H @ u_ref
        assert res.objective <= ref_obj + 1e-8 * scale
        assert res.objective >= ref_obj - 1e-6 * scale
        assert np.allclose(res.u, x[:2], atol=1e-4)
    assert len(discarded) <= 3, f"both oracles failed on {len(discarded)} of 150: {discarded}"


def test_two_inputs_strict_priority_with_u_ref() -> None:
    """m = 2, the paper's weight ratio, u_ref anywhere: the top group gets its least slack
    (an LP by scipy), and the input cost never beats the one of the all-hard answer (u_ref
    clipped) when that is feasible."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(31)
    for _ in range(60):
        H = np.diag(rng.uniform(0.5, 2.0, size=2))
        data = []
        for _ in range(2):
            A = rng.normal(size=(3, 2))
            A *= (rng.uniform(0.5, 2.0, size=3) / np.linalg.norm(A, axis=1))[:, None]
            data.append((A, rng.normal(size=3) * 2.0))
        u_ref = rng.uniform(-3.0, 3.0, size=2)
        qp = PriorityQP([("safety", 1e30), ("stability", 1e20)], H, [-1.0, -1.0], [1.0, 1.0])
        res = qp.solve(data, u_ref=u_ref)
        assert res.ok and res.traded == 0
        A, b = data[0]
        lp = linprog(
            [0.0, 0.0, 1.0],
            A_ub=np.hstack([A, -np.ones((3, 1))]),
            b_ub=-b,
            bounds=[(-1.0, 1.0), (-1.0, 1.0), (0.0, None)],
        )
        assert res.slacks[0] <= lp.x[2] + 1e-9 * (1.0 + lp.x[2])
        clipped = np.clip(u_ref, -1.0, 1.0)
        if all((Aj @ clipped + bj < -1e-9).all() for Aj, bj in data):
            assert np.allclose(res.u, clipped, atol=1e-12) and res.slacks == (0.0, 0.0)


# --------------------------------------------------------------------- identities and checks


def _seeded_scalar(rng: np.random.Generator) -> dict:
    ng = int(rng.integers(1, 4))
    lo, hi = -rng.uniform(0.1, 2.0) * 4000.0, rng.uniform(0.1, 2.0) * 4000.0
    groups = []
    for _ in range(ng):
        a = rng.normal(size=int(rng.integers(1, 4))) * 10 ** rng.uniform(-1.0, 1.0) / M
        groups.append((a.tolist(), (-a * rng.uniform(1.5 * lo, 1.5 * hi, size=a.size)).tolist()))
    weights = [[1e30, 1e20, 1e10][:ng], [1e30] * ng, [K_HELPER] * ng][int(rng.integers(0, 3))]
    return {"lo": lo, "hi": hi, "H": H_HELPER, "weights": weights, "groups": groups}


def test_zero_u_ref_is_no_u_ref_to_the_bit() -> None:
    """u_ref = 0 (a number, a vector, a NumPy scalar) gives the very result of no u_ref, for
    m = 1 on every mode and for m = 2; the stored linear term of u_ref = 0 is the one the
    per-call formula gives."""
    rng = np.random.default_rng(37)
    for _ in range(100):
        p = _seeded_scalar(rng)
        rows = _rows(p["groups"])
        for exact, core in ((True, "reference"), (False, "reference"), (True, "compiled")):
            qp = _qp(p, exact, core)
            want = qp.solve(rows)
            for zero in (0.0, -0.0, [0.0], np.float64(0.0), 0):
                assert qp.solve(rows, u_ref=zero) == want
            al = [x for A, _ in p["groups"] for x in A]
            bl = [x for _, b in p["groups"] for x in b]
            counts = tuple(len(A) for A, _ in p["groups"])
            assert (
                qp.solve_scalar(al, bl, counts, None, 0.0)
                == qp.solve_scalar(al, bl, counts)
                == want
            )
        d = qp._data
        assert (d.q[0], d.a_fast[0]) == d.linear0(0.0)
    for i in range(40):
        R = rng.normal(size=(2, 2))
        lo, hi = -rng.uniform(1.0, 5.0, size=2) + (i % 3), rng.uniform(1.0, 5.0, size=2) + (i % 3)
        qp = PriorityQP(
            [("a", 1e30), ("b", float(rng.uniform(1, 100)))], R @ R.T + np.eye(2), lo, hi
        )
        rows2 = [(rng.normal(size=(2, 2)), rng.normal(size=2) * 2.0) for _ in range(2)]
        assert _same(qp.solve(rows2, u_ref=np.zeros(2)), qp.solve(rows2))


def test_u_ref_is_per_call_and_h_is_kept() -> None:
    """u_ref applies to its call only (H given with it stays); both cores agree."""
    for core in ("reference", "compiled"):
        qp = PriorityQP.from_weights(1e30, K_HELPER, H_HELPER, U_MIN, U_MAX, core=core)
        fresh = PriorityQP.from_weights(1e30, K_HELPER, 2.0 * H_HELPER, U_MIN, U_MAX, core=core)
        al, bl, Fr = _helper_rows(22.0)
        rows = _rows([([al[0]], [bl[0]]), ([al[1]], [bl[1]])])
        with_ref = qp.solve(rows, H=2.0 * H_HELPER, u_ref=Fr)
        assert with_ref == fresh.solve(rows, u_ref=Fr) != fresh.solve(rows)
        assert qp.solve(rows) == fresh.solve(rows)
        assert qp.solve_scalar(al, bl, (1, 1), None, Fr) == with_ref


@CORES
@pytest.mark.parametrize(
    "bad", [math.nan, math.inf, -math.inf, "1.0", None, [1.0, 2.0], 1e400, complex(1.0, 0.0)]
)
def test_bad_u_ref_raises_config_error_naming_it(core: str, bad: object) -> None:
    qp = PriorityQP.from_weights(1e30, 1e20, H_PAPER, U_MIN, U_MAX, core=core)
    al, bl, counts = [-1.0 / M, 1.0 / M, 5.0 / M], [1e3 / M, -3e3 / M, 1e4 / M], (2, 1)
    if bad is not None:  # None means "no reference" for solve
        with pytest.raises(ConfigError, match="u_ref") as info:
            qp.solve(_rows([(al[:2], bl[:2]), (al[2:], bl[2:])]), u_ref=bad)  # type: ignore[arg-type]
        assert repr(bad)[:6] in str(info.value) or "inf" in str(info.value)
    with pytest.raises(ConfigError, match=r"u_ref: must be a finite real number, got") as info:
        qp.solve_scalar(al, bl, counts, None, bad)  # type: ignore[arg-type]
    assert repr(bad) in str(info.value)


def test_bad_u_ref_for_two_inputs_and_overflow() -> None:
    qp = PriorityQP([("a", 1.0)], np.eye(2), [-1.0, -1.0], [1.0, 1.0])
    rows = [(np.ones((1, 2)), np.zeros(1))]
    for bad in ([1.0], [[1.0, 2.0]], [math.nan, 0.0], "ab", 3.0):
        with pytest.raises(ConfigError, match=r"u_ref.*length 2"):
            qp.solve(rows, u_ref=bad)  # type: ignore[arg-type]
    big = PriorityQP([("a", 1.0)], 1e200 * np.eye(2), [-1e10, -1e10], [1e10, 1e10])
    with pytest.raises(ConfigError, match=r"u_ref.*too far"):
        big.solve(rows, u_ref=[1e300, 0.0])
    messages = []
    for core in ("reference", "compiled"):  # the same message from both cores
        qp1 = PriorityQP([("a", 1.0)], 1e200, -1e10, 1e10, core=core)
        with pytest.raises(ConfigError, match=r"u_ref: 1e\+300 is too far") as info:
            qp1.solve_scalar([1.0], [0.0], (1,), None, 1e300)
        messages.append(str(info.value))
        with pytest.raises(ConfigError, match="too far"):
            qp1.solve([([1.0], [0.0])], u_ref=1e300)
    assert messages[0] == messages[1]
