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
costs are cut into levels wherever the smallest curvature of everything above the cut is at
least ``rho`` times the sum of the largest curvatures below it; each level is then solved in
turn (lexicographically): its weighted slack cost is minimized (with the true relative weights
of its groups) subject to not letting the levels above exceed their optimal slacks by more
than ``stage_tol`` (relative, plus the same amount of the rows' own magnitude). The level that
holds the input cost is the last one solved: H is positive definite, so it fixes u.

Why this is the weighted optimum to within ``rel_accuracy``. Take one cut, upper cost F with
lexicographic optimum F*, lower cost R. By duality, R(u) + lam g(u) >= R_L for the multiplier
lam of the upper level's constraint g(u) = s(u) - s* <= 0, and F(u) - F* >= K g(u)^2 (from
first-order optimality of the upper level), so the weighted optimum is at least
F* + R_L - lam^2 / (4 K). For scalar u, lam = |R'(u_L)| / |a| for the binding row a, and
|R'|^2 <= 2 L R for the smoothness L of R (sum of the largest curvatures below the cut), so
the lexicographic objective exceeds the weighted optimum by at most the fraction
r = L / (2 K a^2) <= 1 / rho. Across the cuts the factors (1 - r)^-1 multiply. With
``rho = n_costs / rel_accuracy`` and at most n_costs - 1 cuts the total excess stays below
``rel_accuracy`` (default 1e-7). For m > 1 the same rule is used; the bound then also needs the
binding rows of a level to be well separated (it is a heuristic there, not a proof).

So the input cost is ranked like any other cost, on the common curvature scale: for the
paper's weights it lands last (1e20 * |a D|^2 dwarfs |D^2/M^2| ~ 9) and the QP behaves as a
strict safety > stability > effort priority (Remark 3), while for equal weights (LBSC-N) the
two slacks form one level traded 1:1, and small weights compete with the input cost as the
weighted problem says. Ranking it "always last" instead would be wrong by an unbounded factor
for small K. :meth:`PriorityQP.from_priorities` gives declared strict levels instead, with the
input cost always last.

Scaling. u = u_mid + D v with D = (u_max - u_min)/2, so v lies in [-1, 1]^m; each row is
divided by its norm in v (hard rows) or by the norm of the row with its slack column (soft
rows); each slack is measured in units of its group's largest row norm, and each stage's
objective is divided by its largest curvature so the Hessian entries are <= 1. None of this
changes the solution. Slack-only stages get a tiny proximal term mu * |v|^2 (mu = 1e-12 of the
smallest slack curvature) because quadprog needs a positive definite Hessian; it can bias a
slack only when that slack's optimum is zero, and such levels are confirmed as hard
constraints by the next solve (see ``_solve_levels``).

Fast path. One quadprog call with every soft row hard (all slacks 0); it is the exact answer
when the input cost is alone in the last level and the rows are jointly feasible. Only if it is
infeasible do the level-by-level solves run; each of those is feasible by construction (slack
variables, and the constraints of earlier levels are satisfied by the previous solution with
margin).

Failures are never silent and never raise for numerical trouble: the result carries a status
("optimal", "invalid-data", "solver-failed"), the reason, and a defined fallback input (see
:class:`QPResult`). Invalid shapes, negative weights or a non positive definite H at the public
boundary raise ConfigError naming the argument.
"""

from __future__ import annotations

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
_mul, _neg, _asarray, _concat, _f64 = (
    np.multiply,
    np.negative,
    np.asarray,
    np.concatenate,
    np.float64,
)

# Relative proximal weight on v in slack-only stages (see module docstring).
_MU = 1e-12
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
    """

    u: FloatArray
    slacks: tuple[float, ...]
    status: str
    objective: float
    n_levels: int
    n_solves: int
    message: str = ""
    group_names: tuple[str, ...] = field(default=())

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
    """One solve's data, scaled: rows a_i u + b_i = ad_i . v + c_i with v in [-1, 1]^m."""

    __slots__ = ("ad", "c", "groups", "hscale", "lo", "n", "q", "solves", "vh")

    def __init__(
        self,
        ad: FloatArray,
        c: FloatArray,
        n: FloatArray,
        groups: list[slice],
        vh: FloatArray,
        q: FloatArray,
    ) -> None:
        self.ad = ad  # (k, m) rows in v
        self.c = c  # (k,) row values at v = 0
        self.n = n  # (k,) row norms in v
        self.groups = groups
        self.vh = vh  # D H D
        self.q = q  # D H u_mid (linear term of the input cost in v)
        self.solves = 0
        self.lo = 0.0
        self.hscale = 0.0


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
        stage_tol: float = 1e-15,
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
            raise ConfigError(f"u_min must be < u_max componentwise, got {lo.tolist()}, {hi.tolist()}")
        self.m = lo.size
        if priorities is not None:
            pr = list(priorities)
            if len(pr) != len(names) or any(
                isinstance(p, bool) or not isinstance(p, int | np.integer) or p < 0 for p in pr
            ):
                raise ConfigError(
                    f"priorities must be one integer >= 0 per group ({len(names)}), got {priorities!r}"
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
        self._D = 0.5 * (hi - lo)
        self._mid = 0.5 * (hi + lo)
        self._D0, self._mid0 = float(self._D[0]), float(self._mid[0])
        self._lo0, self._hi0 = float(lo[0]), float(hi[0])
        self._has_mid = bool(np.any(self._mid != 0.0))
        self._rho = (len(names) + 1) / self.rel_accuracy
        self._K = np.array(weights)
        self._set_H(H, "H")
        self._cache: dict[tuple[int, ...], _Entry] = {}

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
        A, b, entry = self._stack(rows)
        groups = entry.groups
        ad = A * self._D
        c = b + A.dot(self._mid) if self._has_mid else b
        n = np.abs(ad[:, 0]) if self.m == 1 else np.sqrt(np.einsum("ij,ij->i", ad, ad))
        nl = n.tolist()
        tried = 0
        # Fast path when the input cost is certainly alone in the last level: the smallest
        # group curvature is >= rho times the input cost's largest (then every row also
        # depends on u). A sum that is not finite (non-finite data, or overflow) sends the
        # data to the exact check below.
        if (
            nl
            and math.isfinite(sum(nl) + sum(c.tolist()))
            and min([kk * x * x for kk, x in zip(entry.curv, nl)]) >= self._fast_threshold
        ):
            w = self._fast(entry, ad, c, n)
            if w is not None:
                return self._finish(A, b, groups, w, 0, 1, negate=True)
            tried = 1
        elif not (np.isfinite(ad).all() and np.isfinite(c).all()):
            return self._invalid(A, b, groups, fallback, "non-finite A or b")
        prob = _Problem(ad, c, n, groups, self._vh, self._q)
        prob.solves = tried
        levels = self._levels(prob)
        if not tried and levels[-1] == [-1] and nl and n.min() > 0.0:
            w = self._fast(entry, ad, c, n)
            if w is not None:
                return self._finish(A, b, groups, w, len(levels), 1, negate=True)
            tried = prob.solves = 1
        try:
            v = self._solve_levels(prob, levels, fast_tried=bool(tried))
        except (_Infeasible, ValueError, ArithmeticError) as exc:
            return self._failed(A, b, groups, prob, fallback, f"{type(exc).__name__}: {exc}")
        if not np.isfinite(v).all():
            return self._failed(A, b, groups, prob, fallback, "non-finite solution")
        return self._finish(A, b, groups, v, len(levels), prob.solves)

    def _fast(
        self, entry: _Entry, ad: FloatArray, c: FloatArray, n: FloatArray
    ) -> FloatArray | None:
        """Every soft row hard; returns w = -v (the rows then enter quadprog's C^T w >= b as
        (ad/n) . w >= c/n without a negation), or None if infeasible."""
        inv = 1.0 / n
        _mul(ad.T, inv, entry.C_rows)
        _mul(c, inv, entry.b_rows)
        try:
            return _solve_qp(self._G_fast, self._a_fast, entry.C, entry.b, 0)[0]  # type: ignore[no-any-return]
        except ValueError:
            return None

    def levels(self, rows: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]]) -> list[list[str]]:
        """The priority levels this data gives, most important first ("input" = input cost;
        groups whose rows do not depend on u are left out: their slack is fixed)."""
        A, b, entry = self._stack(rows)
        groups = entry.groups
        ad = A * self._D
        n = np.sqrt(np.einsum("ij,ij->i", ad, ad))
        prob = _Problem(ad, b, n, groups, self._vh, self._q)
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
        """Levels of cost indices (group j >= 0, input cost -1), most important first."""
        n2 = (prob.n * prob.n).tolist()
        costs: list[tuple[float, float, int]] = []  # (largest, smallest curvature, index)
        for j, sl in enumerate(prob.groups):
            nz = [v for v in n2[sl] if v > 0.0]
            if nz:
                kk = 2.0 * self.weights[j]
                costs.append((kk * max(nz), kk * min(nz), j))
        if self.priorities is not None:
            ranks = sorted({self.priorities[j] for _, _, j in costs})
            out = [[j for _, _, j in costs if self.priorities[j] == r] for r in ranks]
            return [*out, [-1]]
        costs.append((self._h_hi, self._h_lo, -1))
        costs.sort(key=lambda t: -t[0])
        rho = self._rho
        suffix = [0.0] * (len(costs) + 1)
        for i in range(len(costs) - 1, -1, -1):
            suffix[i] = suffix[i + 1] + costs[i][0]
        levels = [[costs[0][2]]]
        low = costs[0][1]
        for i in range(1, len(costs)):
            hi_i, lo_i, j = costs[i]
            if low >= rho * suffix[i]:
                levels.append([j])
                low = lo_i
            else:
                levels[-1].append(j)
                low = min(low, lo_i)
        return levels

    # ------------------------------------------------------------------ staged solve

    def _solve_levels(
        self, prob: _Problem, levels: list[list[int]], fast_tried: bool
    ) -> FloatArray:
        """Lexicographic solve over the slack-only levels S, then the final level (input cost
        and any groups that share its level); returns v.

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
        try_final = not fast_tried
        while True:
            if try_final:
                hard = [g for lv in S[i:] for g in lv]
                try:
                    return self._stage(prob, fixed, hard, final_soft, with_input=True)[0]
                except _Infeasible:
                    if i >= nl:
                        raise
            try_final = True
            # Known now: S[i:] cannot all be hard. Find f.
            j = i + 1 if i + 1 < nl else i
            prev: dict[int, float] | None = None
            while True:
                hard = [g for lv in S[i:j] for g in lv]
                try:
                    slacks = self._stage(prob, fixed, hard, S[j], with_input=False)[1]
                except _Infeasible:
                    if j == i:
                        raise
                    f = j - 1
                    if prev is None:  # the optimistic first probe: S[i] itself is not zero
                        slacks = self._stage(prob, fixed, [], S[i], with_input=False)[1]
                    else:  # S[j-1] looked zero but is not; its probe has its slack
                        slacks = prev
                    break
                zero = all(slacks[g] <= _SNAP * float(prob.n[prob.groups[g]].max()) for g in S[j])
                if zero and j + 1 < nl:
                    prev = slacks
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

    def _stage(
        self,
        prob: _Problem,
        fixed: dict[int, float],
        hard: list[int],
        soft: list[int],
        *,
        with_input: bool,
    ) -> tuple[FloatArray, dict[int, float]]:
        """One QP in z = (v, t): rows of ``fixed`` groups at their allowed slack (+ tolerance),
        rows of ``hard`` groups at 0, rows of ``soft`` groups with a slack variable t_j each
        (slack = nu_j t_j, nu_j = the group's largest row norm). Objective: the soft groups'
        weighted slack cost plus the input cost (``with_input``) or the proximal term, all
        divided by the largest curvature. Returns v and the slacks of ``soft`` groups at v."""
        m = self.m
        ad, c, n, groups = prob.ad, prob.c, prob.n, prob.groups
        soft = [g for g in soft if n[groups[g]].max() > 0.0]
        p = len(soft)
        nu = [float(n[groups[g]].max()) for g in soft]
        curv = [2.0 * self.weights[g] * nu_j * nu_j for g, nu_j in zip(soft, nu, strict=True)]
        top = max([*curv, self._h_hi] if with_input else curv) if (curv or with_input) else 1.0
        nz = m + p
        G = np.zeros((nz, nz))
        a = np.zeros(nz)
        if with_input:
            G[:m, :m] = prob.vh / top
            a[:m] = -prob.q / top
        else:
            G[:m, :m] = np.eye(m) * (_MU * min(curv) / top if curv else 1.0)
        for t, cj in enumerate(curv):
            G[m + t, m + t] = cj / top
        cols: list[FloatArray] = []
        rhs: list[FloatArray] = []
        # box: v >= -1, -v >= -1; slacks t >= 0
        eye = np.eye(nz)
        cols.append(eye[:, :m])
        rhs.append(-np.ones(m))
        cols.append(-eye[:, :m])
        rhs.append(-np.ones(m))
        if p:
            cols.append(eye[:, m:])
            rhs.append(np.zeros(p))
        tol = self.stage_tol
        for g in (*fixed, *hard):
            sl = groups[g]
            ng = n[sl]
            keep = ng > 0.0
            if g not in fixed and (c[sl][~keep] > 0.0).any():
                raise _Infeasible(f"group {self.group_names[g]!r} has a violated constant row")
            if not keep.any():
                continue
            allowed = fixed.get(g, 0.0)
            margin = tol * (allowed + np.abs(c[sl]) + ng) if g in fixed else 0.0
            h = (allowed + margin - c[sl])[keep] / ng[keep]
            block = np.zeros((nz, int(keep.sum())))
            block[:m] = -(ad[sl][keep] / ng[keep][:, None]).T
            cols.append(block)
            rhs.append(-h)
        for t, g in enumerate(soft):
            sl = groups[g]
            ng = n[sl]
            wgt = np.sqrt(ng * ng + nu[t] * nu[t])
            block = np.zeros((nz, ng.size))
            block[:m] = -(ad[sl] / wgt[:, None]).T
            block[m + t] = nu[t] / wgt
            cols.append(block)
            rhs.append(c[sl] / wgt)
        C = np.hstack(cols)
        bvec = np.concatenate(rhs)
        prob.solves += 1
        try:
            z = _solve_qp(G, a, C, bvec, 0)[0]
        except ValueError as exc:
            raise _Infeasible(str(exc)) from None
        v = np.clip(z[:m], -1.0, 1.0)
        vals = ad.dot(v) + c
        slacks = {g: max(0.0, float(vals[groups[g]].max())) for g in soft}
        return v, slacks

    # ------------------------------------------------------------------ results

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
        *,
        negate: bool = False,
    ) -> QPResult:
        """Map v (or -v if ``negate``) back to u, clipped to the bounds (quadprog meets them
        only to rounding), and evaluate the slacks and weighted objective on the original
        data."""
        if self.m == 1:
            u0 = float(v[0]) * (-self._D0 if negate else self._D0) + self._mid0
            u0 = self._lo0 if u0 < self._lo0 else self._hi0 if u0 > self._hi0 else u0
            u = np.array([u0])
            r = [a * u0 + bb for a, bb in zip(A.ravel().tolist(), b.tolist(), strict=True)]
            J = 0.5 * self._h_scalar * u0 * u0
        else:
            u = self._D * (-v if negate else v)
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
            u, tuple(slacks), status, J, n_levels, n_solves, message, self.group_names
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


def benchmark_qp(n: int = 20000, *, seed: int = 0) -> dict[str, float]:
    """Median/p99 microseconds of :meth:`PriorityQP.solve` on random problems of the paper's
    shape: m = 1, 2 safety rows, 1 stability row, H = M^-2, K_eps = 1e30, K_eta = 1e20, bounds
    +-0.3 M g. Rows are drawn so that about half the problems have a safety/stability or
    bound conflict (the level-by-level path); both paths are also timed separately."""
    M, g = 1650.0, 9.81
    umax = 0.3 * M * g
    qp = PriorityQP.from_weights(1e30, 1e20, 1.0 / M**2, -umax, umax)
    rng = np.random.default_rng(seed)
    problems = []
    for _ in range(n):
        # second-order CBF rows: -(1/M) u + b <= 0 (lower headway), +(1/M) u + b <= 0 (upper)
        r1, r2 = sorted(rng.uniform(-1.5 * umax, 1.5 * umax, size=2))
        A_s = np.array([[-1.0 / M], [1.0 / M]]) * rng.uniform(0.5, 2.0)
        b_s = np.array([r1 / M, -r2 / M]) * A_s[1, 0] * M
        dv = rng.uniform(-10.0, 10.0)
        A_c = np.array([[dv / M]])
        b_c = np.array([-dv * rng.uniform(-1.5 * umax, 1.5 * umax) / M])
        problems.append([(A_s, b_s), (A_c, b_c)])
    times = np.empty(n)
    solves = np.empty(n, dtype=int)
    clock = time.perf_counter
    for i, rows in enumerate(problems):
        t0 = clock()
        res = qp.solve(rows)
        times[i] = clock() - t0
        solves[i] = res.n_solves
    fast = solves == 1
    us = times * 1e6
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "fast_path_fraction": float(fast.mean()),
        "fast_path_median_us": float(np.median(us[fast])) if fast.any() else math.nan,
        "staged_median_us": float(np.median(us[~fast])) if (~fast).any() else math.nan,
        "staged_p99_us": float(np.percentile(us[~fast], 99)) if (~fast).any() else math.nan,
    }
