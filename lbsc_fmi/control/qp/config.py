"""Construction of a :class:`~lbsc_fmi.control.qp.PriorityQP`: the arguments checked, and
:class:`ScaledQP`, the problem data every solve shares: the scaling u = u_mid + D v (see
:mod:`.problem`) and the quantities derived from H (replaced when a solve brings a new H).

The reference input u_ref of a solve changes only the input cost's linear term in v,
q = D H (mid - u_ref) (and the fast path's a_fast = q / h_hi): :meth:`ScaledQP.linear0` and
:meth:`ScaledQP.linear` give it per call; the stored ``q`` and ``a_fast`` are those of
u_ref = 0.

Invalid shapes, negative weights or a non positive definite H at the public boundary raise
ConfigError naming the argument.
"""

from __future__ import annotations

import math
from array import array as _doubles
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from lbsc_fmi import numerics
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


def checked_u_ref0(u_ref: float) -> float:
    """m = 1: ``u_ref`` as a float, converted as the compiled core converts it (``array("d")``:
    real numbers only, no strings); ConfigError naming it unless it is finite."""
    try:
        x = u_ref if type(u_ref) is float else _doubles("d", [u_ref])[0]
    except (TypeError, ValueError, OverflowError):
        x = math.nan
    if not math.isfinite(x):
        raise ConfigError(f"u_ref: must be a finite real number, got {u_ref!r}")
    return x


def checked_u_ref(u_ref: npt.ArrayLike, m: int) -> FloatArray:
    """``u_ref`` as a finite vector of length m (a number is accepted for m = 1); ConfigError
    naming it and its value."""
    try:
        arr = np.asarray(u_ref)
        ok = arr.dtype.kind in "biuf"
    except (TypeError, ValueError):
        ok = False
    if ok:
        arr = (
            arr.astype(np.float64).reshape(1)
            if arr.ndim == 0 and m == 1
            else arr.astype(np.float64)
        )
        ok = arr.shape == (m,) and bool(np.isfinite(arr).all())
    if not ok:
        what = (
            "a finite number or vector of length 1" if m == 1 else f"a finite vector of length {m}"
        )
        raise ConfigError(f"u_ref: must be {what}, got {u_ref!r}")
    return arr


def _overflow(u_ref: object) -> ConfigError:
    return ConfigError(
        f"u_ref: {u_ref!r} is too far from the bounds for this H (the input cost's slope overflows)"
    )


def _input_cost(
    H: npt.ArrayLike, name: str, D: FloatArray, mid: FloatArray, rho: float
) -> dict[str, Any]:
    """The fields of :class:`ScaledQP` that depend on H: the scaled input cost D H D, its
    extreme eigenvalues, the linear term and the fast path's objective."""
    m = D.size
    Hm = _checked_H(H, m, name)
    vh = Hm * np.outer(D, D)
    eig = np.linalg.eigvalsh(vh)
    if not eig[0] > 0.0:
        raise ConfigError(f"{name} must be positive definite, got {Hm.tolist()}")
    h_lo, h_hi = float(eig[0]), float(eig[-1])
    q = D * (Hm @ mid)  # for u_ref = 0 (ScaledQP.linear)
    # Fast-path objective in w = -v (so rows enter quadprog's C^T w >= b with positive
    # sign): 1/2 w^T G w - a^T w with G = vh / h_hi, a = q / h_hi.
    a_fast = q / h_hi
    return {
        "H": Hm,
        "vh": vh,
        "h_lo": h_lo,
        "h_hi": h_hi,
        "q": q,
        "G_fast": vh / h_hi,
        "a_fast": a_fast,
        "h_scalar": float(Hm[0, 0]) if m == 1 else math.nan,
        "fast_threshold": rho * h_hi,
        "log_h_hi": numerics.log(h_hi),
        "log_h_lo": numerics.log(h_lo),
        "vh0": float(vh[0, 0]),
    }


@dataclass(frozen=True, slots=True, eq=False)
class ScaledQP:
    """The checked arguments of a :class:`~lbsc_fmi.control.qp.PriorityQP` (its docstring
    describes them) and what every solve derives from them, in the scaled input v: an
    immutable value shared by the level solvers; :meth:`with_H` gives the one for a new H.
    Fields ending in 0 are component 0 as a float, for the m = 1 path."""

    m: int
    group_names: tuple[str, ...]
    weights: tuple[float, ...]
    log_2k: tuple[float, ...]  # log(2 K_j)
    priorities: tuple[int, ...] | None
    rel_accuracy: float
    stage_tol: float
    u_min: FloatArray
    u_max: FloatArray
    D: FloatArray  # u = mid + D v
    mid: FloatArray
    has_mid: bool
    D0: float
    mid0: float
    lo0: float
    hi0: float
    # the fast path's test: every row's curvature >= rho times the input cost's; then the
    # single cut "all groups | input cost" alone bounds the error by 1/rho
    rho: float
    # from H (see _input_cost)
    H: FloatArray
    vh: FloatArray  # D H D
    h_lo: float
    h_hi: float
    q: FloatArray  # D H mid: the linear term for u_ref = 0 (linear, linear0)
    G_fast: FloatArray
    a_fast: FloatArray  # q / h_hi
    h_scalar: float
    fast_threshold: float
    log_h_hi: float
    log_h_lo: float
    vh0: float

    @classmethod
    def build(
        cls,
        groups: Sequence[tuple[str, float]],
        H: npt.ArrayLike,
        u_min: npt.ArrayLike,
        u_max: npt.ArrayLike,
        *,
        priorities: Sequence[int] | None,
        rel_accuracy: float,
        stage_tol: float,
    ) -> ScaledQP:
        """Check the arguments (ConfigError naming the first bad one) and derive the data."""
        names, weights = _checked_groups(groups)
        lo, hi = _checked_bounds(u_min, u_max)
        checked_priorities = _checked_priorities(priorities, len(names))
        if not (math.isfinite(rel_accuracy) and 0.0 < rel_accuracy < 1.0):
            raise ConfigError(f"rel_accuracy must be in (0, 1), got {rel_accuracy!r}")
        if not (math.isfinite(stage_tol) and 0.0 <= stage_tol < 1e-3):
            raise ConfigError(f"stage_tol must be in [0, 1e-3), got {stage_tol!r}")
        D = 0.5 * (hi - lo)
        mid = 0.5 * (hi + lo)
        rho = 1.0 / (0.99 * float(rel_accuracy))
        return cls(
            m=lo.size,
            group_names=tuple(names),
            weights=tuple(weights),
            log_2k=tuple(numerics.log(2.0 * w) for w in weights),
            priorities=checked_priorities,
            rel_accuracy=float(rel_accuracy),
            stage_tol=float(stage_tol),
            u_min=lo,
            u_max=hi,
            D=D,
            mid=mid,
            has_mid=bool(np.any(mid != 0.0)),
            D0=float(D[0]),
            mid0=float(mid[0]),
            lo0=float(lo[0]),
            hi0=float(hi[0]),
            rho=rho,
            **_input_cost(H, "H", D, mid, rho),
        )

    def with_H(self, H: npt.ArrayLike, name: str = "H") -> ScaledQP:
        """The same problem with input cost ``H`` (checked; ConfigError naming ``name``)."""
        return replace(self, **_input_cost(H, name, self.D, self.mid, self.rho))

    def linear0(self, u_ref: float) -> tuple[float, float]:
        """m = 1: the input cost's linear term in v for the reference ``u_ref`` (a checked
        float), q0 = D H (mid - u_ref), and the fast path's a_fast0 = q0 / h_hi (the compiled
        core computes them alike; u_ref = 0 leaves mid exact, so its values are those of no
        reference). ConfigError if q0 overflows."""
        q0 = self.D0 * (self.h_scalar * (self.mid0 - u_ref))
        if not math.isfinite(q0):
            raise _overflow(u_ref)
        return q0, q0 / self.h_hi

    def linear(self, u_ref: FloatArray | None) -> tuple[FloatArray, FloatArray]:
        """:meth:`linear0` as vectors, q = D H (mid - u_ref) and a_fast = q / h_hi, for a
        checked ``u_ref`` (None: 0, the stored ``q`` and ``a_fast``; a zero vector gives the
        same bits); ConfigError if q overflows."""
        if u_ref is None:
            return self.q, self.a_fast
        with np.errstate(over="ignore", invalid="ignore"):  # checked next
            q = self.D * (self.H @ (self.mid - u_ref))
        if not np.isfinite(q).all():
            raise _overflow(u_ref.tolist())
        return q, q / self.h_hi
