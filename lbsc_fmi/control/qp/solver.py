"""The public :class:`PriorityQP`: its constructors and the dispatch of a solve.

A PriorityQP composes the problem data (:class:`~.config.ScaledQP`, immutable; replaced when a
solve brings a new H), its level solvers and the result builder (:class:`~.outcome.Outcomes`),
each holding that data. A solve scales the rows (:mod:`.problem`), tries the fast path, and
otherwise runs the level-by-level solve: for m = 1 on Python floats in closed form
(:class:`~.scalar.ScalarClosedForm`, unless ``scalar_exact=False``), else on quadprog stages
(:class:`~.lexicographic.QuadprogLevels`, also the closed form's fallback when its sums
overflow). ``core="compiled"`` runs that m = 1 closed form as one C call
(:class:`~.compiled.CompiledScalar`, the same results to the bit), falling back to the
reference for the calls it does not handle. A solve's reference input u_ref reaches them as
its linear term (:meth:`.ScaledQP.linear0`, per call: nothing is rebuilt).

Fast path. First the QP with every soft row hard (all slacks 0): when every row's curvature is
at least 1 / (0.99 rel_accuracy) times the input cost's, the single cut "all groups | input
cost" bounds its error, so if it is feasible it is the answer. Only when it is infeasible do
the level-by-level solves run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from lbsc_fmi.control.qp.compiled import CompiledScalar, resolve_qp_core
from lbsc_fmi.control.qp.config import ScaledQP, checked_u_ref, checked_u_ref0
from lbsc_fmi.control.qp.lexicographic import QuadprogLevels
from lbsc_fmi.control.qp.outcome import Outcomes
from lbsc_fmi.control.qp.problem import (
    _checked_flat,
    _Entry,
    _flat_rows,
    _Problem,
    _scan_scalar,
    _stacked_rows,
)
from lbsc_fmi.control.qp.result import STATUS_OPTIMAL, FloatArray, QPResult
from lbsc_fmi.control.qp.scalar import ScalarClosedForm
from lbsc_fmi.errors import ConfigError

Rows = Sequence[tuple[npt.ArrayLike, npt.ArrayLike]]


class PriorityQP:
    """Soft-constrained QP with priority levels (see :mod:`lbsc_fmi.control.qp`).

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
        Target relative accuracy of the weighted objective; it fixes the level cuts (their
        error fractions add up to at most ``0.99 rel_accuracy``, see :mod:`.levels`).
    stage_tol:
        How much a later stage may let an earlier level's slack exceed its optimum: relative
        to that slack plus the same fraction of the row's magnitude |a_i| |D| + |b_i|.
    scalar_exact:
        For m = 1, solve the all-hard fast path and every level in closed form (exact to
        rounding, and an order of magnitude cheaper than a quadprog call from Python).
        ``False`` sends m = 1 through quadprog like m > 1 (both are tested against the exact
        reference).
    core:
        ``"reference"`` (the default) or ``"compiled"``: the m = 1 closed form in C (same
        results; m > 1 and ``scalar_exact=False`` use the reference either way); None:
        compiled when it is built (:func:`.compiled.resolve_qp_core`).

    Invalid arguments raise ConfigError naming the argument (:meth:`.ScaledQP.build`).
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
        core: str | None = "reference",
    ) -> None:
        self._core = resolve_qp_core(core)
        data = ScaledQP.build(
            groups,
            H,
            u_min,
            u_max,
            priorities=priorities,
            rel_accuracy=rel_accuracy,
            stage_tol=stage_tol,
        )
        self._scalar_exact = bool(scalar_exact)
        # row layouts seen so far, by the groups' row counts
        self._cache: dict[tuple[int, ...], _Entry] = {}
        self._compose(data)

    def _compose(self, data: ScaledQP) -> None:
        """Hand ``data`` to the parts: the quadprog level solver (every m), the closed form
        (m = 1 with ``scalar_exact``) and the result builder."""
        self._data = data
        self._quadprog = QuadprogLevels(data)
        self._closed = ScalarClosedForm(data) if data.m == 1 and self._scalar_exact else None
        compiled = self._closed is not None and self._core == "compiled"
        self._compiled = CompiledScalar(data) if compiled else None
        self._outcomes = Outcomes(data)

    # ------------------------------------------------------------------ arguments, as checked

    @property
    def m(self) -> int:
        return self._data.m

    @property
    def group_names(self) -> tuple[str, ...]:
        return self._data.group_names

    @property
    def weights(self) -> tuple[float, ...]:
        return self._data.weights

    @property
    def priorities(self) -> tuple[int, ...] | None:
        return self._data.priorities

    @property
    def H(self) -> FloatArray:
        return self._data.H

    @property
    def u_min(self) -> FloatArray:
        return self._data.u_min

    @property
    def u_max(self) -> FloatArray:
        return self._data.u_max

    @property
    def rel_accuracy(self) -> float:
        return self._data.rel_accuracy

    @property
    def stage_tol(self) -> float:
        return self._data.stage_tol

    @property
    def scalar_exact(self) -> bool:
        return self._scalar_exact

    @property
    def core(self) -> str:
        return self._core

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

    # ------------------------------------------------------------------ public API

    def solve(
        self,
        rows: Rows,
        *,
        H: npt.ArrayLike | None = None,
        fallback: npt.ArrayLike | None = None,
        u_ref: npt.ArrayLike | None = None,
    ) -> QPResult:
        """Solve for the rows ``(A_j, b_j)`` of every group, in the constructor's order.

        ``A_j`` has shape (k_j, m) (or (k_j,) when m = 1), ``b_j`` shape (k_j,); k_j may be 0.
        ``H`` overrides the input cost for this call (and from now on). ``u_ref`` is the
        reference input of this call only (length m, or a number if m = 1; None: 0): the input
        cost becomes 1/2 (u - u_ref)^T H (u - u_ref) (it may lie outside the bounds; the
        bounds win). ``fallback`` is the input to fall back on for invalid data (see
        :class:`QPResult`).
        """
        if H is not None:
            self._compose(self._data.with_H(H, "H"))
        d = self._data
        ref = None if u_ref is None else checked_u_ref(u_ref, d.m)
        if d.m == 1:
            return self._solve_scalar(rows, fallback, 0.0 if ref is None else float(ref[0]))
        q, a_fast = d.linear(ref)
        A, b, entry = self._stack(rows)
        groups = entry.groups
        ad, c, n = self._scaled(A, b)
        nl = n.tolist()
        outcomes = self._outcomes
        tried = 0
        # Fast path when every row's curvature 2 K_j |a_i D|^2 is >= rho times the input
        # cost's largest (then the one cut "all groups | input cost" bounds the error by
        # 1/rho, and every row depends on u). A sum that is not finite (non-finite data, or
        # overflow) sends the data to the exact check below.
        if (
            nl
            and math.isfinite(sum(nl) + sum(c.tolist()))
            and min([kk * x * x for kk, x in zip(entry.curv, nl, strict=True)]) >= d.fast_threshold
        ):
            w = self._quadprog.fast(entry, ad, c, n, a_fast)
            if w is not None:
                return outcomes.finish(A, b, groups, -w, ref, 1, 1, 0, STATUS_OPTIMAL, "", True)
            tried = 1
        elif not (np.isfinite(ad).all() and np.isfinite(c).all()):
            return outcomes.invalid(A, b, groups, fallback, "non-finite A or b")
        prob = _Problem(ad.tolist(), c.tolist(), nl, groups, q)
        prob.solves = tried
        out = self._quadprog.solve(prob, bool(tried))
        if isinstance(out, str):
            return outcomes.failed(A, b, groups, prob.solves, fallback, out, ref)
        v, n_levels, traded = out
        return outcomes.finish(A, b, groups, v, ref, n_levels, prob.solves, traded)

    def solve_scalar(
        self,
        al: Sequence[float],
        bl: Sequence[float],
        counts: tuple[int, ...],
        fallback: float | None = None,
        u_ref: float = 0.0,
    ) -> QPResult:
        """:meth:`solve` for m = 1 with the rows given flat: ``al`` the slopes, ``bl`` the
        constants, ``counts`` the rows of each group (in order), ``u_ref`` this call's
        reference input; the per-step entry point (on the compiled core one C call).
        ConfigError naming a bad argument."""
        if self._data.m != 1:
            raise ConfigError(f"solve_scalar: needs m = 1, this QP has m = {self._data.m}")
        if self._compiled is not None:
            res = self._compiled.solve(al, bl, counts, u_ref)
            if res is not None:
                return res
        u_ref = checked_u_ref0(u_ref)
        lin = self._data.linear0(u_ref)  # before the rows, as in C (the same error first)
        al, bl, key = _checked_flat(al, bl, counts, len(self._data.group_names))
        return self._scalar_rows(al, bl, key, fallback, u_ref, lin)

    def _solve_scalar(self, rows: Rows, fallback: npt.ArrayLike | None, u_ref: float) -> QPResult:
        """:meth:`solve` for m = 1 on Python floats: with a handful of rows that is several
        microseconds cheaper than the same steps as small numpy operations."""
        names = self._data.group_names
        if len(rows) != len(names):
            raise self._row_count_error(rows)
        al, bl, key = _flat_rows(rows, names)
        if self._compiled is not None:
            res = self._compiled.solve(al, bl, key, u_ref)
            if res is not None:
                return res
        return self._scalar_rows(al, bl, key, fallback, u_ref, self._data.linear0(u_ref))

    def _scalar_rows(
        self,
        al: list[float],
        bl: list[float],
        key: tuple[int, ...],
        fallback: npt.ArrayLike | None,
        u_ref: float,
        lin: tuple[float, float],
    ) -> QPResult:
        """The reference m = 1 solve of the flat rows (``key``: the groups' row counts) for the
        reference input ``u_ref``, whose linear term is ``lin`` = (q0, a_fast0)."""
        d = self._data
        entry = self._cache.get(key) or self._cache_entry(key)
        groups = entry.groups
        D0 = d.D0
        cl = [x * d.mid0 + y for x, y in zip(al, bl, strict=True)] if d.has_mid else bl
        nl, low, w_lo, w_hi = _scan_scalar(al, cl, entry.curv, D0)
        tried = 0
        try:
            finite = math.isfinite(sum(nl) + sum(cl))
        except TypeError:  # e.g. complex data
            finite = False
        outcomes = self._outcomes
        if not finite and not all(map(math.isfinite, [*al, *bl])):
            A, b = np.array(al).reshape(-1, 1), np.array(bl)
            return outcomes.invalid(A, b, groups, fallback, "non-finite A or b")
        # Fast path (see solve): all rows hard, in closed form (scalar_exact) or one quadprog
        # call, which is skipped when the rows clearly leave no room for w.
        closed = self._closed
        solves = 0
        if finite and nl and low >= d.fast_threshold:
            tried = 1
            if closed is not None:
                w0 = closed.fast(w_lo, w_hi, lin[1])
                if w0 is not None:
                    return outcomes.finish_scalar(
                        al, bl, groups, -w0, u_ref, 1, 0, 0, STATUS_OPTIMAL, "", True
                    )
            elif w_lo <= w_hi + 1e-12:
                solves = 1
                w1 = self._quadprog.fast_scalar(al, cl, nl, np.array([lin[1]]))
                if w1 is not None:
                    return outcomes.finish_scalar(
                        al, bl, groups, -w1, u_ref, 1, 1, 0, STATUS_OPTIMAL, "", True
                    )
        if finite and closed is not None:
            v0, n_levels, traded = closed.solve(al, cl, nl, groups, lin[0])
            return outcomes.finish_scalar(al, bl, groups, v0, u_ref, n_levels, 0, traded)
        # quadprog stages: scalar_exact=False, or sums that overflow the closed form
        prob = _Problem([[x * D0] for x in al], cl, nl, groups, np.array([lin[0]]))
        prob.solves = solves
        out = self._quadprog.solve(prob, bool(tried))
        if isinstance(out, str):
            A, b = np.array(al).reshape(-1, 1), np.array(bl)
            return outcomes.failed(A, b, groups, prob.solves, fallback, out, np.array([u_ref]))
        v, n_levels, traded = out
        return outcomes.finish_scalar(
            al, bl, groups, float(v[0]), u_ref, n_levels, prob.solves, traded
        )

    def levels(self, rows: Rows) -> list[list[str]]:
        """The priority levels this data gives, most important first ("input" = input cost;
        groups whose rows do not depend on u are left out: their slack is fixed)."""
        A, b, entry = self._stack(rows)
        groups = entry.groups
        ad, c, n = self._scaled(A, b)
        prob = _Problem(ad.tolist(), c.tolist(), n.tolist(), groups, self._data.q)
        names = self._data.group_names
        return [
            ["input" if g < 0 else names[g] for g in level] for level in self._quadprog.levels(prob)
        ]

    # ------------------------------------------------------------------ data handling

    def _stack(self, rows: Rows) -> tuple[FloatArray, FloatArray, _Entry]:
        """The rows stacked (A with m columns), with the entry of their layout."""
        if len(rows) != len(self._data.group_names):
            raise self._row_count_error(rows)
        A, b, key = _stacked_rows(rows, self._data.group_names, self._data.m)
        return A, b, self._cache.get(key) or self._cache_entry(key)

    def _cache_entry(self, key: tuple[int, ...]) -> _Entry:
        entry = _Entry(key, self._data.m, self._data.weights)
        self._cache[key] = entry
        return entry

    def _scaled(self, A: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The rows in v: slopes A D, values at v = 0, and norms |a_i D|."""
        d = self._data
        ad = A * d.D
        c = b + A.dot(d.mid) if d.has_mid else b
        return ad, c, np.sqrt(np.einsum("ij,ij->i", ad, ad))

    def _row_count_error(self, rows: Rows) -> ConfigError:
        names = self._data.group_names
        return ConfigError(
            f"rows must give (A, b) for each of the {len(names)} groups {names}, got {len(rows)}"
        )
