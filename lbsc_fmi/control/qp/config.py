"""Construction of a :class:`~lbsc_fmi.control.qp.PriorityQP`: the arguments checked, the
scaling u = u_mid + D v (see :mod:`.problem`), and the quantities derived from H (again when a
solve brings a new H).

Invalid shapes, negative weights or a non positive definite H at the public boundary raise
ConfigError naming the argument.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from lbsc_fmi.control.qp.problem import _Entry
from lbsc_fmi.control.qp.result import FloatArray
from lbsc_fmi.errors import ConfigError


def _checked_groups(groups: Sequence[tuple[str, float]]) -> tuple[list[str], list[float]]:
    """Names and weights of ``(name, weight)`` pairs: distinct names, positive finite
    weights."""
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
            raise ConfigError(f"groups: weight of {nm!r} must be positive and finite, got {w!r}")
        if nm in names:
            raise ConfigError(f"groups: duplicate group name {nm!r}")
        names.append(nm)
        weights.append(wf)
    return names, weights


def _checked_bounds(u_min: npt.ArrayLike, u_max: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The bounds as vectors of one length m >= 1, finite, u_min < u_max componentwise."""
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
    return lo, hi


def _checked_priorities(priorities: Sequence[int] | None, n: int) -> tuple[int, ...] | None:
    """One integer >= 0 per group, or None."""
    if priorities is None:
        return None
    pr = list(priorities)
    if len(pr) != n or any(
        isinstance(p, bool) or not isinstance(p, int | np.integer) or p < 0 for p in pr
    ):
        raise ConfigError(
            f"priorities must be one integer >= 0 per group ({n}), got {priorities!r}"
        )
    return tuple(int(p) for p in pr)


def _checked_H(H: npt.ArrayLike, m: int, name: str) -> FloatArray:
    """H as a finite symmetric m x m matrix (a scalar if m = 1), symmetrized exactly."""
    Hm = np.asarray(H, dtype=float)
    if Hm.ndim == 0 and m == 1:
        Hm = Hm.reshape(1, 1)
    if Hm.shape != (m, m):
        raise ConfigError(f"{name} must have shape ({m}, {m}), got {Hm.shape}")
    if not np.isfinite(Hm).all():
        raise ConfigError(f"{name} must be finite, got {Hm.tolist()}")
    if not np.allclose(Hm, Hm.T, rtol=1e-12, atol=0.0):
        raise ConfigError(f"{name} must be symmetric, got {Hm.tolist()}")
    return 0.5 * (Hm + Hm.T)


class _Config:
    """The checked arguments and what the solves derive from them once: the base of
    :class:`~lbsc_fmi.control.qp.PriorityQP`, whose docstring describes the arguments
    (attributes ending in 0 are component 0 as a float, for the m = 1 path)."""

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
        names, weights = _checked_groups(groups)
        lo, hi = _checked_bounds(u_min, u_max)
        self.m = lo.size
        self.priorities = _checked_priorities(priorities, len(names))
        if not (math.isfinite(rel_accuracy) and 0.0 < rel_accuracy < 1.0):
            raise ConfigError(f"rel_accuracy must be in (0, 1), got {rel_accuracy!r}")
        if not (math.isfinite(stage_tol) and 0.0 <= stage_tol < 1e-3):
            raise ConfigError(f"stage_tol must be in [0, 1e-3), got {stage_tol!r}")
        self.group_names = tuple(names)
        self.weights = tuple(weights)
        self._log_2k = tuple(math.log(2.0 * w) for w in weights)  # log(2 K_j)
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
        self._set_H(H, "H")
        # row layouts seen so far, by the groups' row counts
        self._cache: dict[tuple[int, ...], _Entry] = {}

    def _set_H(self, H: npt.ArrayLike, name: str) -> None:
        """Check H and derive the scaled input cost D H D, its extreme eigenvalues, the linear
        term and the fast path's objective."""
        Hm = _checked_H(H, self.m, name)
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
