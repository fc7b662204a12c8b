"""The LBSC quadratic program with soft constraint groups, solved in a numerically sound way.

The paper's QP (eq. 16/25) is

    minimize  1/2 u^T H u + K_eps eps^2 + K_eta eta^2
    s.t.      A_s u + b_s <= eps,   A_c u + b_c <= eta,   u_min <= u <= u_max,

with H = M^-2, K_eps = 1e30, K_eta = 1e20. Handed to a QP solver literally it is hopeless in
double precision (SPEC item 4): quadprog reports "constraints are inconsistent" on feasible
problems (tests/test_qp.py keeps such a case). This module solves the general problem

    minimize  J(u) = 1/2 u^T H u + sum_j K_j s_j(u)^2,   s_j(u) = max(0, max_i (A_j u + b_j)_i)
    s.t.      u_min <= u <= u_max

for any number of inputs m and of soft groups j (each group's rows share one slack, which at
the optimum equals s_j(u)), with quadprog (Goldfarb-Idnani) underneath.

Priority levels. The costs in J are ranked by their curvature in the scaled input (below):
group j has curvature between ``2 K_j min_i |a_ji D|^2`` and ``2 K_j max_i |a_ji D|^2``, the
input cost between the extreme eigenvalues of ``D H D``. Sorted by their largest curvature, the
costs are cut into levels top down: a cut goes where the ratio r = (sum of the largest
curvatures below) / (smallest curvature above) still fits, with the cuts made so far, in the
budget ``0.99 rel_accuracy``. Each level is then solved in turn (lexicographically): its
weighted slack cost is minimized (with the true relative weights of its groups) subject to not
letting the levels above exceed their optimal slacks by more than ``stage_tol`` (of the slack
plus the row's magnitude). The level holding the input cost is the last one solved: H is
positive definite, so it fixes u.

Why this is the weighted optimum to within ``rel_accuracy``. Take one cut, upper cost F with
lexicographic optimum F*, lower cost R. By duality, R(u) + lam g(u) >= R_L for the multiplier
lam of the upper level's constraint g(u) = s(u) - s* <= 0, and F(u) - F* >= K g(u)^2 (from
first-order optimality of the upper level), so the weighted optimum is at least
F* + R_L - lam^2 / (4 K). For scalar u, lam = |R'(u_L)| / |a| for the binding row a, and
|R'|^2 <= 2 L R for the smoothness L of R (sum of the largest curvatures below the cut), so
the lexicographic objective exceeds the weighted optimum by at most the fraction
r / (1 - r), r = L / (2 K a^2). Across cuts the factors 1 / (1 - r) multiply, so cuts whose r
add up to 0.99 rel_accuracy keep the total excess below ``rel_accuracy`` (default 1e-7). For
the paper's weights the safety/stability cut has r = (a_c / a_s)^2 * 1e-10, i.e. it is made
unless the CLF row is 30 times steeper than the CBF rows (|v - v_d| > ~30 m/s), and then
the two form one weighted level, as the weighted problem demands. For m > 1 the same rule is
used; the bound then also needs the binding rows of a level to be well separated (a
heuristic there, not a proof).

So the input cost is ranked like any other cost, on the common curvature scale: for the
paper's weights it lands last (1e20 * |a D|^2 dwarfs |D^2/M^2| ~ 9) and the QP behaves as a
strict safety > stability > effort priority (Remark 3), while for equal weights (LBSC-N) the
two slacks form one level traded 1:1, and small weights compete with the input cost as the
weighted problem says. Ranking it "always last" instead would be wrong by an unbounded factor
for small K. :meth:`PriorityQP.from_priorities` gives declared strict levels instead, with the
input cost always last.

Scaling. u = u_mid + D v with D = (u_max - u_min)/2, so v lies in [-1, 1]^m; hard rows are
divided by their norm in v, soft rows by the norm of the row together with its slack column;
each slack is measured in units of its group's largest row norm in v (curvatures are compared
as logarithms, so K_j |a D|^2 is never formed), and each stage's objective is divided by its
largest curvature. None of this changes the solution.

Fast path. First the QP with every soft row hard (all slacks 0): when every row's curvature is
at least 1 / (0.99 rel_accuracy) times the input cost's, the single cut "all groups | input
cost" bounds its error, so if it is feasible it is the answer. Only when it is infeasible do
the level-by-level solves run, each feasible by construction (slack variables; the earlier
levels' constraints hold at the previous solution).

Stages (quadprog). quadprog needs a positive definite Hessian, so a stage without the input
cost gets a proximal term mu |v|^2 (mu = 1e-10 of its largest curvature, of its smallest for a
weighted level). Three measures keep that term from costing accuracy: (1) a level with one
group minimizes t^2/2 + t (same minimizer as t^2) so the objective keeps slope 1 at zero slack
and mu cannot buy slack, and a weighted level takes proximal-point steps (the term re-centred
on the last solution), which converge to the unbiased minimizer; (2) a level is declared
"zero" only by a solve in which it is imposed as hard (``_solve_levels``); (3) on quadprog's
active set the stage is re-solved from its KKT system without mu (``_active_set_polish``),
because quadprog's own path goes through a 1/sqrt(mu) scaling. A decided level may be exceeded
in later stages by ``stage_tol`` (one ulp) of its slack plus its row's magnitude; a stage that
is feasible by construction but reported infeasible (a decided level can leave a set a few
ulps wide, where quadprog's absolute tolerances bite) is retried with that margin widened 1e2
and 1e4 times. For scalar u, a level with a positive slack whose active rows all depend on u
pins u, and the remaining stages are skipped.

Scalar input (``scalar_exact``, the default for m = 1). Every step above that is a convex
problem in one variable is solved in closed form on Python floats: the all-hard QP (clip the
input cost's minimizer onto the interval the rows leave), and the whole lexicographic solve
when every level above the input cost holds a single group (minimize each group's slack, a
convex piecewise-linear function, over the current interval by comparing it at the interval's
ends and at its rows' roots and crossings, then shrink the interval to its minimizers). A
weighted level (LBSC-N, comparable weights) still goes to the quadprog stages. The closed form
is exact to the rounding of the data and about ten times cheaper than quadprog called from
Python (whose wrapper alone costs ~8 us); ``scalar_exact=False`` keeps m = 1 on quadprog. Both
are checked against the exact rational reference in tests/test_qp.py.

Failures are never silent and never raise for numerical trouble: the result carries a status
("optimal", "invalid-data", "solver-failed"), the reason, and a defined fallback input (see
:class:`QPResult`). Invalid shapes, negative weights or a non positive definite H at the public
boundary raise ConfigError naming the argument.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import quadprog
from scipy.optimize import linprog

from lbsc_fmi.errors import ConfigError

__all__ = [
    "STATUS_FAILED",
    "STATUS_INVALID",
    "STATUS_OPTIMAL",
    "PriorityQP",
    "QPResult",
    "benchmark_qp",
]

FloatArray = npt.NDArray[np.float64]

STATUS_OPTIMAL = "optimal"
STATUS_INVALID = "invalid-data"
STATUS_FAILED = "solver-failed"

_solve_qp = quadprog.solve_qp
_div, _asarray, _concat, _f64 = np.divide, np.asarray, np.concatenate, np.float64

# Row norms (in v) below this are treated as rows that do not depend on u (1/norm must be
# finite).
_FLAT = 1e-300
# Relative proximal weight on v in slack-only stages (see module docstring).
_MU = 1e-10
# Smallest slack curvature relative to a stage's largest (guards G's definiteness; a level
# never spans that much by construction).
_MIN_CURV = 1e-30
_EPS = 2.0**-52
# Proximal-point steps at most for a weighted slack level.
_PROX_STEPS = 4
# Margin multipliers tried for stages that are feasible by construction.
_WIDEN = (1.0, 1e2, 1e4)
# A level whose stage slack (in units of its largest row norm) is at most this is treated as
# "zero, to be confirmed" and is imposed as hard in the next solve.
_SNAP = 1e-8


@dataclass(frozen=True)
class QPResult:
    """Outcome of one :meth:`PriorityQP.solve`.

    ``u`` is always a finite input inside the bounds. On ``status == "optimal"`` it solves the
    problem; otherwise it is the fallback: for "invalid-data" the caller's ``fallback``
    projected onto the bounds (or the projection of 0 if none or non-finite was given); for
    "solver-failed" the input minimizing the top-priority group's slack found by a linear
    program (HiGHS), or, if that fails too, the projected caller fallback. ``slacks`` are the
    group slacks max(0, max_i (A u + b)_i) at ``u``, in the groups' order; ``objective`` is the
    weighted objective 1/2 u^T H u + sum_j K_j slack_j^2 at ``u`` (NaN for invalid data).
    ``n_levels`` counts the priority levels the solve resolved (1: the fast path settled
    everything at once; levels below the one that pins u are not counted; 0 on failure),
    ``n_solves`` the quadprog calls, ``fast_path`` whether the single all-hard QP was the
    answer.
    """

    u: FloatArray
    slacks: tuple[float, ...]
    status: str
    objective: float
    n_levels: int
    n_solves: int
    message: str = ""
    group_names: tuple[str, ...] = field(default=())
    fast_path: bool = False

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OPTIMAL

    def slack(self, name: str) -> float:
        """The slack of the group called ``name``."""
        try:
            return self.slacks[self.group_names.index(name)]
        except ValueError:
            raise ConfigError(f"no soft group named {name!r} (have {self.group_names})") from None


class _Infeasible(Exception):
    """A stage QP has no solution (expected for hard probes)."""


class _Problem:
    """One solve's data, scaled: row i reads a_i u + b_i = ad_i . v + c_i, v in [-1, 1]^m.

    The staged solves work on Python lists (with a handful of rows, list arithmetic and one
    array conversion per stage beat a dozen small numpy calls), and on each group's rows
    divided by the group's largest row norm nu_j in v (the unit of its slack variable), so
    that no product K_j nu_j^2 is ever formed: curvatures are compared as logarithms."""

    __slots__ = (
        "ad",
        "adl",
        "adn",
        "c",
        "cl",
        "cn",
        "groups",
        "log_hi",
        "log_lo",
        "nl",
        "nn",
        "nu",
        "rows",
        "solves",
    )

    def __init__(
        self,
        adl: list[list[float]],
        cl: list[float],
        nl: list[float],
        groups: list[slice],
        ad: FloatArray | None = None,
        c: FloatArray | None = None,
    ) -> None:
        self.adl = adl  # rows in v (lists of m floats)
        self.cl = cl  # row values at v = 0
        self.nl = nl  # row norms in v
        self.ad = ad  # the same as arrays (m > 1 only)
        self.c = c
        self.groups = groups
        self.solves = 0
        self.rows = [range(sl.start, sl.stop) for sl in groups]
        # a group flatter than this in v is constant to all purposes (and 1/nu must exist)
        self.nu = [nu if nu > _FLAT else 0.0 for nu in (max(nl[sl], default=0.0) for sl in groups)]
        self.adn: list[list[float]] = []
        self.cn: list[float] = []
        self.nn: list[float] = []
        self.log_hi: list[float] = []
        self.log_lo: list[float] = []

    def normalize(self, weights: tuple[float, ...]) -> None:
        """Per-group normalized rows and log-curvatures log(2 K nu^2) (once per solve)."""
        if self.log_hi:
            return
        adl, cl, nl = self.adl, self.cl, self.nl
        for g, rows in enumerate(self.rows):
            nu = self.nu[g]
            scale = 1.0 / nu if nu > 0.0 else 1.0
            for i in rows:
                self.adn.append([x * scale for x in adl[i]])
                self.cn.append(cl[i] * scale)
                self.nn.append(nl[i] * scale)
            positive = [x for x in nl[self.groups[g]] if x > _FLAT] if nu else []
            log_k = math.log(2.0 * weights[g])
            self.log_hi.append(log_k + 2.0 * math.log(nu) if positive else -math.inf)
            self.log_lo.append(log_k + 2.0 * math.log(min(positive)) if positive else -math.inf)


class _Entry:
    """Per row-count layout: group slices, per-row 2*K, and the fast path's constraint
    buffer (rows 0..m-1 are quadprog's C, columns = constraints; row m is its b; the last 2m
    columns are the box -1 <= w <= 1)."""

    __slots__ = ("C", "C_rows", "b", "b_rows", "buf", "curv", "groups")

    def __init__(self, key: tuple[int, ...], m: int, weights: tuple[float, ...]) -> None:
        offsets = np.concatenate(([0], np.cumsum(key))).astype(int)
        self.groups = [slice(int(offsets[j]), int(offsets[j + 1])) for j in range(len(key))]
        k = int(offsets[-1])
        self.curv = [2.0 * w for w, kj in zip(weights, key, strict=True) for _ in range(kj)]
        buf = np.zeros((m + 1, k + 2 * m))
        eye = np.eye(m)
        buf[:m, k : k + m] = eye
        buf[:m, k + m :] = -eye
        buf[m, k:] = -1.0
        self.buf = buf
        self.C = buf[:m]
        self.b = buf[m]
        self.C_rows = buf[:m, :k]
        self.b_rows = buf[m, :k]


class PriorityQP:
    """Soft-constrained QP with priority levels (see the module docstring).

    Parameters
    ----------
    groups:
        ``(name, weight)`` per soft-constraint group, in the order :meth:`solve` receives
        their rows. Weights must be positive and finite.
    H:
        Input cost matrix (m x m, symmetric positive definite), or a positive scalar if m = 1.
        :meth:`solve` may override it per call.
    u_min, u_max:
        Finite input bounds (length m, or scalars if m = 1), ``u_min < u_max``.
    priorities:
        ``None``: levels come from the weights (the weighted problem, accurate to
        ``rel_accuracy``). Otherwise one integer per group, 0 = most important; groups with
        the same integer form one level, weighted by their weights; the input cost is last.
    rel_accuracy:
        Target relative accuracy of the weighted objective that fixes the level-cut ratio
        (``rho = number of costs / rel_accuracy``).
    stage_tol:
        How much a later stage may let an earlier level's slack exceed its optimum: relative
        to that slack plus the same fraction of the row's magnitude |a_i| |D| + |b_i|.
    scalar_exact:
        For m = 1, solve the all-hard fast path and every stage that is the input cost alone
        or one slack group alone in closed form (exact to rounding, and an order of magnitude
        cheaper than a quadprog call from Python); weighted levels still go to quadprog.
        ``False`` sends m = 1 through quadprog like m > 1 (both are tested against the exact
        reference).
    """

    def __init__(
        self,
        groups: Sequence[tuple[str, float]],
        H: npt.ArrayLike,
        u_min: npt.ArrayLike,
        u_max: npt.ArrayLike,
        *,
        priorities: Sequence[int] | None = None,
        rel_accuracy: float = 1e-7,
        stage_tol: float = 2.0**-52,
        scalar_exact: bool = True,
    ) -> None:
        names: list[str] = []
        weights: list[float] = []
        try:
            items = [(str(nm), w) for nm, w in groups]
        except (TypeError, ValueError):
            raise ConfigError(f"groups must be (name, weight) pairs, got {groups!r}") from None
        for nm, w in items:
            try:
                wf = float(w)
            except (TypeError, ValueError):
                raise ConfigError(f"groups: weight of {nm!r} must be a number, got {w!r}") from None
            if not (math.isfinite(wf) and wf > 0.0):
                raise ConfigError(
                    f"groups: weight of {nm!r} must be positive and finite, got {w!r}"
                )
            if nm in names:
                raise ConfigError(f"groups: duplicate group name {nm!r}")
            names.append(nm)
            weights.append(wf)
        lo = np.atleast_1d(np.asarray(u_min, dtype=float))
        hi = np.atleast_1d(np.asarray(u_max, dtype=float))
        if lo.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
            raise ConfigError(
                f"u_min and u_max must be vectors of one length m >= 1, got shapes "
                f"{np.shape(u_min)} and {np.shape(u_max)}"
            )
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise ConfigError(f"u_min and u_max must be finite, got {lo.tolist()}, {hi.tolist()}")
        if not (lo < hi).all():
            raise ConfigError(
                f"u_min must be < u_max componentwise, got {lo.tolist()}, {hi.tolist()}"
            )
        self.m = lo.size
        if priorities is not None:
            pr = list(priorities)
            if len(pr) != len(names) or any(
                isinstance(p, bool) or not isinstance(p, int | np.integer) or p < 0 for p in pr
            ):
                raise ConfigError(
                    f"priorities must be one integer >= 0 per group ({len(names)}), "
                    f"got {priorities!r}"
                )
            self.priorities: tuple[int, ...] | None = tuple(int(p) for p in pr)
        else:
            self.priorities = None
        if not (math.isfinite(rel_accuracy) and 0.0 < rel_accuracy < 1.0):
            raise ConfigError(f"rel_accuracy must be in (0, 1), got {rel_accuracy!r}")
        if not (math.isfinite(stage_tol) and 0.0 <= stage_tol < 1e-3):
            raise ConfigError(f"stage_tol must be in [0, 1e-3), got {stage_tol!r}")
        self.group_names = tuple(names)
        self.weights = tuple(weights)
        self.u_min = lo
        self.u_max = hi
        self.rel_accuracy = float(rel_accuracy)
        self.stage_tol = float(stage_tol)
        self.scalar_exact = bool(scalar_exact)
        self._D = 0.5 * (hi - lo)
        self._mid = 0.5 * (hi + lo)
        self._D0, self._mid0 = float(self._D[0]), float(self._mid[0])
        self._lo0, self._hi0 = float(lo[0]), float(hi[0])
        self._has_mid = bool(np.any(self._mid != 0.0))
        # the fast path's test: every row's curvature >= rho times the input cost's; then the
        # single cut "all groups | input cost" alone bounds the error by 1/rho
        self._rho = 1.0 / (0.99 * self.rel_accuracy)
        self._K = np.array(weights)
        self._set_H(H, "H")
        self._cache: dict[tuple[int, ...], _Entry] = {}
        self._box_cache: dict[tuple[int, int], tuple[list[list[float]], list[float]]] = {}

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_weights(
        cls,
        K_eps: float,
        K_eta: float,
        H: npt.ArrayLike,
        u_min: npt.ArrayLike,
        u_max: npt.ArrayLike,
        **kwargs: Any,
    ) -> PriorityQP:
        """The paper's QP: group "safety" with weight ``K_eps`` and group "stability" with
        weight ``K_eta`` (LBSC: 1e30 and 1e20; LBSC-N: both 1e30)."""
        return cls([("safety", K_eps), ("stability", K_eta)], H, u_min, u_max, **kwargs)

    @classmethod
    def from_priorities(
        cls,
        levels: Sequence[Sequence[tuple[str, float]]],
        H: npt.ArrayLike,
        u_min: npt.ArrayLike,
        u_max: npt.ArrayLike,
        **kwargs: Any,
    ) -> PriorityQP:
        """Explicit strict levels, most important first; each level lists ``(name, weight)``
        with weights relative within the level. The input cost comes last."""
        groups: list[tuple[str, float]] = []
        priorities: list[int] = []
        try:
            for rank, level in enumerate(levels):
                for nm, w in level:
                    groups.append((nm, w))
                    priorities.append(rank)
        except (TypeError, ValueError):
            raise ConfigError(
                f"levels must be a sequence of sequences of (name, weight), got {levels!r}"
            ) from None
        return cls(groups, H, u_min, u_max, priorities=priorities, **kwargs)

    # ------------------------------------------------------------------ H

    def _checked_H(self, H: npt.ArrayLike, name: str) -> FloatArray:
        Hm = np.asarray(H, dtype=float)
        if Hm.ndim == 0 and self.m == 1:
            Hm = Hm.reshape(1, 1)
        if Hm.shape != (self.m, self.m):
            raise ConfigError(f"{name} must have shape ({self.m}, {self.m}), got {Hm.shape}")
        if not np.isfinite(Hm).all():
            raise ConfigError(f"{name} must be finite, got {Hm.tolist()}")
        if not np.allclose(Hm, Hm.T, rtol=1e-12, atol=0.0):
            raise ConfigError(f"{name} must be symmetric, got {Hm.tolist()}")
        return 0.5 * (Hm + Hm.T)

    def _set_H(self, H: npt.ArrayLike, name: str) -> None:
        Hm = self._checked_H(H, name)
        vh = Hm * np.outer(self._D, self._D)
        eig = np.linalg.eigvalsh(vh)
        if not eig[0] > 0.0:
            raise ConfigError(f"{name} must be positive definite, got {Hm.tolist()}")
        self.H = Hm
        self._vh = vh
        self._h_lo = float(eig[0])
        self._h_hi = float(eig[-1])
        self._q = self._D * (Hm @ self._mid)
        # Fast-path objective in w = -v (so rows enter quadprog's C^T w >= b with positive
        # sign): 1/2 w^T G w - a^T w with G = vh / h_hi, a = q / h_hi.
        self._G_fast = vh / self._h_hi
        self._a_fast = self._q / self._h_hi
        self._h_scalar = float(Hm[0, 0]) if self.m == 1 else math.nan
        self._fast_threshold = self._rho * self._h_hi
        self._log_h_hi, self._log_h_lo = math.log(self._h_hi), math.log(self._h_lo)
        self._a_fast0 = float(self._a_fast[0])
        self._q0, self._vh0 = float(self._q[0]), float(vh[0, 0])

    # ------------------------------------------------------------------ public API

    def solve(
        self,
        rows: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]],
        *,
        H: npt.ArrayLike | None = None,
        fallback: npt.ArrayLike | None = None,
    ) -> QPResult:
        """Solve for the rows ``(A_j, b_j)`` of every group, in the constructor's order.

        ``A_j`` has shape (k_j, m) (or (k_j,) when m = 1), ``b_j`` shape (k_j,); k_j may be 0.
        ``H`` overrides the input cost for this call (and from now on). ``fallback`` is the
        input to fall back on for invalid data (see :class:`QPResult`).
        """
        if H is not None:
            self._set_H(H, "H")
        if self.m == 1:
            return self._solve_scalar(rows, fallback)
        A, b, entry = self._stack(rows)
        groups = entry.groups
        ad = A * self._D
        c = b + A.dot(self._mid) if self._has_mid else b
        n = np.sqrt(np.einsum("ij,ij->i", ad, ad))
        nl = n.tolist()
        tried = 0
        # Fast path when every row's curvature 2 K_j |a_i D|^2 is >= rho times the input
        # cost's largest (then the one cut "all groups | input cost" bounds the error by
        # 1/rho, and every row depends on u). A sum that is not finite (non-finite data, or
        # overflow) sends the data to the exact check below.
        if (
            nl
            and math.isfinite(sum(nl) + sum(c.tolist()))
            and min([kk * x * x for kk, x in zip(entry.curv, nl, strict=True)])
            >= self._fast_threshold
        ):
            w = self._fast(entry, ad, c, n)
            if w is not None:
                return self._finish(A, b, groups, -w, 1, 1, STATUS_OPTIMAL, "", True)
            tried = 1
        elif not (np.isfinite(ad).all() and np.isfinite(c).all()):
            return self._invalid(A, b, groups, fallback, "non-finite A or b")
        prob = _Problem(ad.tolist(), c.tolist(), nl, groups, ad, c)
        prob.solves = tried
        try:
            v, n_levels = self._solve_levels(prob, self._levels(prob), fast_tried=bool(tried))
        except (_Infeasible, ArithmeticError, np.linalg.LinAlgError) as exc:
            return self._failed(A, b, groups, prob, fallback, f"{type(exc).__name__}: {exc}")
        if not np.isfinite(v).all():
            return self._failed(A, b, groups, prob, fallback, "non-finite solution")
        return self._finish(A, b, groups, v, n_levels, prob.solves)

    def _solve_scalar(
        self, rows: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]], fallback: npt.ArrayLike | None
    ) -> QPResult:
        """:meth:`solve` for m = 1 on Python floats: with a handful of rows that is several
        microseconds cheaper than the same steps as small numpy operations."""
        ng = len(self.group_names)
        if len(rows) != ng:
            raise ConfigError(
                f"rows must give (A, b) for each of the {ng} groups {self.group_names}, "
                f"got {len(rows)}"
            )
        al: list[float] = []
        bl: list[float] = []
        key: list[int] = []
        for j in range(ng):
            Aj, bj = rows[j]
            a = Aj if type(Aj) is np.ndarray else _asarray(Aj, _f64)
            bb = bj if type(bj) is np.ndarray else _asarray(bj, _f64)
            sh = bb.shape
            if len(sh) != 1 or (a.shape != (sh[0], 1) and a.shape != sh):
                raise ConfigError(
                    f"rows[{j}] ({self.group_names[j]!r}): A must have shape (k, 1) or (k,) "
                    f"and b shape (k,), got {np.shape(Aj)} and {np.shape(bj)}"
                )
            al += a.ravel().tolist()
            bl += bb.tolist()
            key.append(sh[0])
        entry = self._cache.get(tuple(key)) or self._cache_entry(tuple(key))
        groups = entry.groups
        D0 = self._D0
        cl = [x * self._mid0 + y for x, y in zip(al, bl, strict=True)] if self._has_mid else bl
        # one pass: norms in v, the fast path's rows sign(a) w >= c / n (w = -v), and the
        # smallest row curvature 2 K n^2
        nl: list[float] = []
        signs: list[float] = [1.0, -1.0]  # the box -1 <= w <= 1 comes first
        rhs: list[float] = [-1.0, -1.0]
        low = math.inf
        w_lo, w_hi = -1.0, 1.0  # the interval those rows leave for w
        for x, y, kk in zip(al, cl, entry.curv, strict=False):  # equal lengths by construction
            nx = abs(x) * D0
            nl.append(nx)
            r = y / nx if nx else math.inf
            rhs.append(r)
            if x > 0.0:
                signs.append(1.0)
                w_lo = r if r > w_lo else w_lo
            else:
                signs.append(-1.0)
                w_hi = -r if -r < w_hi else w_hi
            cv = kk * nx * nx
            if cv < low:
                low = cv
        tried = 0
        try:
            finite = math.isfinite(sum(nl) + sum(cl))
        except TypeError:  # e.g. complex data
            finite = False
        if not finite and not all(map(math.isfinite, [*al, *bl])):
            A, b = np.array(al).reshape(-1, 1), np.array(bl)
            return self._invalid(A, b, groups, fallback, "non-finite A or b")
        # Fast path (see solve): all rows hard, in closed form (scalar_exact) or one quadprog
        # call, which is skipped when the rows clearly leave no room for w.
        solves = 0
        if finite and nl and low >= self._fast_threshold:
            tried = 1
            if self.scalar_exact:
                # the all-hard QP in one variable: clip the unconstrained minimizer
                if w_lo <= w_hi:
                    w0 = self._a_fast0
                    w0 = w_lo if w0 < w_lo else w_hi if w0 > w_hi else w0
                    return self._finish_scalar(al, bl, groups, -w0, 1, 0, STATUS_OPTIMAL, "", True)
            elif w_lo <= w_hi + 1e-12:
                solves = 1
                try:
                    w0 = float(
                        _solve_qp(self._G_fast, self._a_fast, np.array([signs]), np.array(rhs), 0)[
                            0
                        ][0]
                    )
                except ValueError:
                    pass
                else:
                    if math.isfinite(w0):
                        return self._finish_scalar(
                            al, bl, groups, -w0, 1, 1, STATUS_OPTIMAL, "", True
                        )
        if finite and self.scalar_exact:
            v0, n_levels = self._lex_scalar(al, cl, nl, groups)
            return self._finish_scalar(al, bl, groups, v0, n_levels, 0)
        prob = _Problem([[x * D0] for x in al], cl, nl, groups)
        prob.solves = solves
        try:
            v, n_levels = self._solve_levels(prob, self._levels(prob), fast_tried=bool(tried))
        except (_Infeasible, ArithmeticError, np.linalg.LinAlgError) as exc:
            reason = f"{type(exc).__name__}: {exc}"
        else:
            if math.isfinite(v[0]):
                return self._finish_scalar(al, bl, groups, float(v[0]), n_levels, prob.solves)
            reason = "non-finite solution"
        A, b = np.array(al).reshape(-1, 1), np.array(bl)
        return self._failed(A, b, groups, prob, fallback, reason)

    def _fast(
        self, entry: _Entry, ad: FloatArray, c: FloatArray, n: FloatArray
    ) -> FloatArray | None:
        """Every soft row hard; returns w = -v (the rows then enter quadprog's C^T w >= b as
        (ad/n) . w >= c/n without a negation), or None if infeasible (or not finite)."""
        _div(ad.T, n, entry.C_rows)
        _div(c, n, entry.b_rows)
        if not math.isfinite(sum(entry.b_rows.tolist())):
            return None
        try:
            w: FloatArray = _solve_qp(self._G_fast, self._a_fast, entry.C, entry.b, 0)[0]
        except ValueError:
            return None
        ok = math.isfinite(w[0]) if self.m == 1 else bool(np.isfinite(w).all())
        return w if ok else None

    def levels(self, rows: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]]) -> list[list[str]]:
        """The priority levels this data gives, most important first ("input" = input cost;
        groups whose rows do not depend on u are left out: their slack is fixed)."""
        A, b, entry = self._stack(rows)
        groups = entry.groups
        ad = A * self._D
        c = b + A.dot(self._mid) if self._has_mid else b
        n = np.sqrt(np.einsum("ij,ij->i", ad, ad))
        prob = _Problem(ad.tolist(), c.tolist(), n.tolist(), groups, ad, c)
        return [
            ["input" if g < 0 else self.group_names[g] for g in level]
            for level in self._levels(prob)
        ]

    # ------------------------------------------------------------------ data handling

    def _stack(
        self, rows: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]]
    ) -> tuple[FloatArray, FloatArray, _Entry]:
        ng = len(self.group_names)
        if len(rows) != ng:
            raise ConfigError(
                f"rows must give (A, b) for each of the {ng} groups {self.group_names}, "
                f"got {len(rows)}"
            )
        As: list[FloatArray] = []
        bs: list[FloatArray] = []
        key: list[int] = []
        m = self.m
        for j in range(ng):
            Aj, bj = rows[j]
            a = _asarray(Aj, _f64)
            bb = _asarray(bj, _f64)
            sh = bb.shape
            if a.shape != (*sh, m):
                if not (m == 1 and a.shape == sh and len(sh) == 1):
                    raise ConfigError(
                        f"rows[{j}] ({self.group_names[j]!r}): A must have shape (k, {m}) "
                        f"and b shape (k,), got {np.shape(Aj)} and {np.shape(bj)}"
                    )
                a = a.reshape(-1, 1)
            As.append(a)
            bs.append(bb)
            key.append(sh[0])
        entry = self._cache.get(tuple(key)) or self._cache_entry(tuple(key))
        if ng == 1:
            return As[0], bs[0], entry
        return _concat(As), _concat(bs), entry

    def _cache_entry(self, key: tuple[int, ...]) -> _Entry:
        entry = _Entry(key, self.m, self.weights)
        self._cache[key] = entry
        return entry

    # ------------------------------------------------------------------ priority levels

    def _levels(self, prob: _Problem) -> list[list[int]]:
        """Levels of cost indices (group j >= 0, input cost -1), most important first.
        Groups whose rows do not depend on u are left out (their slack is fixed)."""
        prob.normalize(self.weights)
        return self._level_structure(prob.log_hi, prob.log_lo)

    def _level_structure(self, log_hi: list[float], log_lo: list[float]) -> list[list[int]]:
        """The level rule on log-curvatures (-inf: a group that does not depend on u)."""
        groups = [j for j, lh in enumerate(log_hi) if lh > -math.inf]
        if self.priorities is not None:
            pr = self.priorities
            return [[j for j in groups if pr[j] == r] for r in sorted({pr[j] for j in groups})] + [
                [-1]
            ]
        # (log largest curvature, log smallest curvature, index), sorted by the largest
        costs = [(log_hi[j], log_lo[j], j) for j in groups]
        costs.append((self._log_h_hi, self._log_h_lo, -1))
        costs.sort(key=lambda c: (-c[0], c[2] if c[2] >= 0 else len(log_hi)))
        n = len(costs)
        suffix = [-math.inf] * (n + 1)  # log of the sum of the largest curvatures below
        for i in range(n - 1, -1, -1):
            x, y = suffix[i + 1], costs[i][0]
            suffix[i] = y if x == -math.inf else max(x, y) + math.log1p(math.exp(-abs(x - y)))
        # Cut greedily, top down, while the cuts' error fractions r = (sum of the largest
        # curvatures below) / (smallest curvature above) add up to at most the budget.
        budget = 0.99 * self.rel_accuracy
        used = 0.0
        levels = [[costs[0][2]]]
        low = costs[0][1]
        for i in range(1, n):
            _, lo_i, j = costs[i]
            r = math.exp(suffix[i] - low) if suffix[i] - low < 0.0 else math.inf
            if used + r <= budget:
                used += r
                levels.append([j])
                low = lo_i
            else:
                levels[-1].append(j)
                low = min(low, lo_i)
        return levels

    # ------------------------------------------------------------------ staged solve

    def _solve_levels(
        self, prob: _Problem, levels: list[list[int]], fast_tried: bool
    ) -> tuple[FloatArray, int]:
        """Lexicographic solve over the slack-only levels S, then the final level (input cost
        and any groups that share its level); returns v and the number of levels resolved.

        ``fixed`` maps each decided group to its allowed slack. To avoid the proximal term's
        blur on zero slacks, a level is decided as zero only by solving with it imposed as
        hard: the search for the first level f that cannot be hard (given the levels before it)
        probes "S[i..j-1] hard, S[j] soft", starting optimistically at j = i + 1.
        """
        last = next(i for i, lv in enumerate(levels) if -1 in lv)
        S = levels[:last]  # levels below the input cost's cannot move u (H is definite)
        final_soft = [g for g in levels[last] if g >= 0]
        nl = len(S)
        fixed: dict[int, float] = {}
        i = 0
        # the fast path was this very solve only when the input cost is alone in its level
        try_final = not (fast_tried and not final_soft)
        while True:
            if try_final:
                hard = [g for lv in S[i:] for g in lv]
                try:
                    return self._stage(prob, fixed, hard, final_soft, with_input=True)[0], last + 1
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
            if self.m == 1 and self._pinned(prob, v, slacks, S[f]):
                return v, f + 1

    @staticmethod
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

    def _stage(
        self,
        prob: _Problem,
        fixed: dict[int, float],
        hard: list[int],
        soft: list[int],
        *,
        with_input: bool,
    ) -> tuple[FloatArray, dict[int, float]]:
        """:meth:`_stage_once`; a stage without hard groups is feasible by construction, so
        if quadprog calls it infeasible (a decided level can leave a set of a few ulps, where
        its absolute tolerances bite) it is retried with the margin widened 1e2 and 1e4
        times."""
        if hard:
            return self._stage_once(prob, fixed, hard, soft, with_input=with_input)
        for widen in _WIDEN:
            try:
                return self._stage_once(prob, fixed, hard, soft, with_input=with_input, widen=widen)
            except _Infeasible as exc:
                last = exc
        raise last

    def _lex_scalar(
        self, al: list[float], cl: list[float], nl: list[float], groups: list[slice]
    ) -> tuple[float, int]:
        """Scalar u: the lexicographic solve on an interval of v, all in closed form (weighted
        levels by :meth:`_weighted_level_1d`). Level by level, a group's slack t(v) = max(0, max_i
        (x_i v + y_i)) is minimized over [L, U] (convex and piecewise linear: the least of its
        values at L, U, the rows' roots and the crossings of its rows), then [L, U] shrinks to
        the interval of its minimizers, spanned by the candidates attaining the minimum (to
        the rounding of t: no stage margin is needed); finally the input cost's minimizer is
        clipped onto [L, U]. Returns (v, levels resolved)."""
        D0 = self._D0
        log_hi: list[float] = []
        log_lo: list[float] = []
        for j, sl in enumerate(groups):
            pos = [x for x in nl[sl] if x > _FLAT]
            if pos:
                lk = math.log(2.0 * self.weights[j])
                log_hi.append(lk + 2.0 * math.log(max(pos)))
                log_lo.append(lk + 2.0 * math.log(min(pos)))
            else:
                log_hi.append(-math.inf)
                log_lo.append(-math.inf)
        levels = self._level_structure(log_hi, log_lo)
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
            sl = groups[level[0]]
            grow = [(x * D0, y) for x, y in zip(al[sl], cl[sl], strict=False)]
            cands = [lo, hi]
            for k, (x1, y1) in enumerate(grow):
                if x1:
                    r = -y1 / x1
                    if lo < r < hi:
                        cands.append(r)
                for x2, y2 in grow[k + 1 :]:
                    if x1 != x2:
                        r = (y2 - y1) / (x1 - x2)
                        if lo < r < hi:
                            cands.append(r)
            vals = [max(0.0, *[x * v + y for x, y in grow]) for v in cands]
            k_min = min(range(len(cands)), key=vals.__getitem__)
            t_min, v_min = vals[k_min], cands[k_min]
            # t is convex and piecewise linear, so its minimizers are the interval spanned by
            # the candidates that attain the minimum: to the rounding of t (one ulp of the
            # row terms; exact ties, t = 0 or a constant row, have no rounding at all)
            cut = t_min + _EPS * max([abs(x * v_min) + abs(y) for x, y in grow])
            at_min = [v for v, t in zip(cands, vals, strict=False) if t <= cut]
            lo, hi = min(at_min), max(at_min)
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
        parts = [
            (
                self.weights[g] / kmax,
                [(x * D0, y) for x, y in zip(al[groups[g]], cl[groups[g]], strict=False)],
            )
            for g in members
        ]
        with_input = -1 in level
        h = self._vh0 / kmax if with_input else 0.0
        q = self._q0 / kmax if with_input else 0.0
        pts = {lo, hi}
        for _, grow in parts:
            for k, (x1, y1) in enumerate(grow):
                if x1:
                    r = -y1 / x1
                    if lo < r < hi:
                        pts.add(r)
                for x2, y2 in grow[k + 1 :]:
                    if x1 != x2:
                        r = (y2 - y1) / (x1 - x2)
                        if lo < r < hi:
                            pts.add(r)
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

    def _stage_once(
        self,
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
        Objective: the soft groups' weighted slack cost plus the input cost (``with_input``)
        or the proximal term, all divided by the largest curvature. Raises _Infeasible.
        Returns v and the slacks (original units) of the ``soft`` groups at v."""
        prob.normalize(self.weights)
        m = self.m
        adn, cn, nn, rows, nu = prob.adn, prob.cn, prob.nn, prob.rows, prob.nu
        soft = [g for g in soft if nu[g] > 0.0]
        p = len(soft)
        log_curv = [prob.log_hi[g] for g in soft]
        gdiag: list[float] = []  # G's diagonal when it is diagonal (slack-only stages)
        alin: list[float] = []
        mu = _MU
        if with_input:
            log_top = max([math.log(self._h_hi), *log_curv])
            G = np.zeros((m + p, m + p))
            G[:m, :m] = self._vh * math.exp(-log_top)
            a = np.zeros(m + p)
            a[:m] = self._q * -math.exp(-log_top)
            for t, lc in enumerate(log_curv):
                G[m + t, m + t] = max(math.exp(lc - log_top), _MIN_CURV)
        else:
            if p == 1:
                # One group: minimize t^2/2 + t (same minimizer as t^2 for t >= 0) so that
                # the objective keeps slope 1 at t = 0 and the proximal term cannot buy slack.
                gdiag = [_MU] * m + [1.0]
                alin = [0.0] * m + [-1.0]
            else:
                log_top = max(log_curv)
                gam = [max(math.exp(lc - log_top), _MIN_CURV) for lc in log_curv]
                mu = _MU * min(gam)
                gdiag = [mu] * m + gam
                alin = [0.0] * (m + p)
            G = np.diag(gdiag) if m + p > 2 else np.array([[gdiag[0], 0.0], [0.0, gdiag[1]]])
            a = np.array(alin)
        # Constraints as quadprog columns: C^T z >= b. Box v >= -1 and -v >= -1, t >= 0
        # (the template's inner lists are shared, never modified).
        box_cols, box_rhs = self._box_template(m, p)
        cols = list(box_cols)
        rhs = list(box_rhs)
        pad = [0.0] * p
        tol = self.stage_tol * widen
        for g in (*fixed, *hard):
            allowed = fixed.get(g)
            scale = 1.0 / nu[g] if nu[g] > 0.0 else 1.0
            for i in rows[g]:
                ni, ci = nn[i], cn[i]
                if ni * nu[g] <= _FLAT:  # a row that does not depend on u
                    if allowed is None and ci > 0.0:
                        raise _Infeasible(f"group {self.group_names[g]!r}: violated constant row")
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
        if m == 1:
            v0 = float(z[0])
            v0 = -1.0 if v0 < -1.0 else 1.0 if v0 > 1.0 else v0
            v = np.array([v0])
            adl, cl = prob.adl, prob.cl
            slacks = {g: max(0.0, *[adl[i][0] * v0 + cl[i] for i in rows[g]]) for g in soft}
        else:
            v = np.minimum(np.maximum(z[:m], -1.0), 1.0)
            adl, cl = prob.adl, prob.cl
            vals = [
                sum(x * y for x, y in zip(r, v.tolist(), strict=True)) + ci
                for r, ci in zip(adl, cl, strict=True)
            ]
            slacks = {g: max(0.0, *vals[prob.groups[g]]) for g in soft}
        return v, slacks

    def _box_template(self, m: int, p: int) -> tuple[list[list[float]], list[float]]:
        key = (m, p)
        tpl = self._box_cache.get(key)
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
            tpl = self._box_cache[key] = (cols, rhs)
        return tpl

    # ------------------------------------------------------------------ results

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
        slacks = []
        for K, sl in zip(self.weights, groups, strict=False):
            s = max(r[sl]) if sl.stop > sl.start else 0.0
            if s > 0.0:
                J += K * s * s
                slacks.append(s)
            else:
                slacks.append(0.0)
        return QPResult(
            np.array([u0]),
            tuple(slacks),
            status,
            J,
            n_levels,
            n_solves,
            message,
            self.group_names,
            fast,
        )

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
        slacks = []
        for K, sl in zip(self.weights, groups, strict=True):
            s = max(r[sl], default=0.0)
            if s > 0.0:
                J += K * s * s
                slacks.append(s)
            else:
                slacks.append(0.0)
        return QPResult(
            u, tuple(slacks), status, J, n_levels, n_solves, message, self.group_names, fast
        )

    def _projected_fallback(self, fallback: npt.ArrayLike | None) -> FloatArray:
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
        order = sorted(range(len(groups)), key=lambda j: -self.weights[j])
        if self.priorities is not None:
            order = sorted(range(len(groups)), key=lambda j: self.priorities[j])  # type: ignore[index]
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


def benchmark_qp(
    n: int = 20000, *, K_eps: float = 1e30, K_eta: float = 1e20, seed: int = 0, **kwargs: Any
) -> dict[str, float]:
    """Median/p99 microseconds of :meth:`PriorityQP.solve` on random problems of the paper's
    shape: m = 1, 2 safety rows (second-order CBF rows for the headway bounds, slope ~1/M),
    1 stability row (CLF row, slope (v - v_d)/M with |v - v_d| <= 10 m/s), H = M^-2, bounds
    +-0.3 M g, weights K_eps, K_eta (LBSC-N: both 1e30). The rows' roots are spread over 1.5
    times the input range, so about 40 % of the problems have a conflict (safety with the
    bounds or stability with either) and take the level-by-level path; the two paths are
    also reported separately. ``kwargs`` go to :class:`PriorityQP` (e.g. scalar_exact)."""
    M, g = 1650.0, 9.81
    umax = 0.3 * M * g
    qp = PriorityQP.from_weights(K_eps, K_eta, 1.0 / M**2, -umax, umax, **kwargs)
    rng = np.random.default_rng(seed)
    problems = []
    for _ in range(n):
        r1, r2 = sorted(rng.uniform(-1.5 * umax, 1.5 * umax, size=2))
        scale = rng.uniform(0.5, 2.0)
        A_s = np.array([[-scale / M], [scale / M]])  # u >= r1 and u <= r2
        b_s = np.array([scale * r1 / M, -scale * r2 / M])
        dv = rng.uniform(-10.0, 10.0)
        A_c = np.array([[dv / M]])
        b_c = np.array([-dv * rng.uniform(-1.5 * umax, 1.5 * umax) / M])
        problems.append([(A_s, b_s), (A_c, b_c)])
    times = np.empty(n)
    fast = np.zeros(n, dtype=bool)
    clock = time.perf_counter
    for i, rows in enumerate(problems):
        t0 = clock()
        res = qp.solve(rows)
        times[i] = clock() - t0
        fast[i] = res.fast_path
    us = times * 1e6
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "fast_path_fraction": float(fast.mean()),
        "fast_path_median_us": float(np.median(us[fast])) if fast.any() else math.nan,
        "staged_median_us": float(np.median(us[~fast])) if (~fast).any() else math.nan,
        "staged_p99_us": float(np.percentile(us[~fast], 99)) if (~fast).any() else math.nan,
    }
