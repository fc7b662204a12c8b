"""One solve's data in the scaled input, and the per-layout buffers.

Scaling. u = u_mid + D v with D = (u_max - u_min)/2, so v lies in [-1, 1]^m; hard rows are
divided by their norm in v, soft rows by the norm of the row together with its slack column;
each slack is measured in units of its group's largest row norm in v (curvatures are compared
as logarithms, so K_j |a D|^2 is never formed), and each stage's objective is divided by its
largest curvature. None of this changes the solution.
"""

from __future__ import annotations

import math
from array import array as _doubles
from collections.abc import Sequence
from operator import index as _index
from typing import Any

import numpy as np
import numpy.typing as npt

from lbsc_fmi import numerics
from lbsc_fmi.errors import ConfigError

# Row norms (in v) below this are treated as rows that do not depend on u (1/norm must be
# finite).
_FLAT = 1e-300
_EPS = 2.0**-52


def _log_curvature(norms: list[float], log_2k: float) -> tuple[float, float]:
    """log(2 K n^2) for a group's largest and smallest row norm n in v, given log(2 K) (rows
    flatter than ``_FLAT`` left out; -inf for both if no row depends on u)."""
    hi = max(norms, default=0.0)
    if not hi > _FLAT:
        return -math.inf, -math.inf
    lo = min(norms)
    if not lo > _FLAT:
        lo = min([x for x in norms if x > _FLAT])
    log_hi = log_2k + 2.0 * numerics.log(hi)
    return log_hi, log_hi if lo == hi else log_2k + 2.0 * numerics.log(lo)


def _flat_rows(
    rows: Sequence[tuple[Any, Any]], names: tuple[str, ...]
) -> tuple[list[float], list[float], tuple[int, ...]]:
    """For m = 1: the rows ``(A_j, b_j)`` of every group flat as Python floats (slopes,
    constants) and the groups' row counts (ConfigError naming a bad ``rows[j]``)."""
    al: list[float] = []
    bl: list[float] = []
    key: list[int] = []
    for j in range(len(names)):
        Aj, bj = rows[j]
        a = Aj if type(Aj) is np.ndarray else np.asarray(Aj, np.float64)
        bb = bj if type(bj) is np.ndarray else np.asarray(bj, np.float64)
        sh = bb.shape
        if len(sh) != 1 or (a.shape != (sh[0], 1) and a.shape != sh):
            raise ConfigError(
                f"rows[{j}] ({names[j]!r}): A must have shape (k, 1) or (k,) "
                f"and b shape (k,), got {np.shape(Aj)} and {np.shape(bj)}"
            )
        al += a.ravel().tolist()
        bl += bb.tolist()
        key.append(sh[0])
    return al, bl, tuple(key)


def _stacked_rows(
    rows: Sequence[tuple[Any, Any]], names: tuple[str, ...], m: int
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], tuple[int, ...]]:
    """The rows ``(A_j, b_j)`` stacked (A with m columns, b) and the groups' row counts
    (ConfigError naming a bad ``rows[j]``)."""
    As = []
    bs = []
    key: list[int] = []
    for j in range(len(names)):
        Aj, bj = rows[j]
        a = np.asarray(Aj, np.float64)
        bb = np.asarray(bj, np.float64)
        sh = bb.shape
        if a.shape != (*sh, m):
            if not (m == 1 and a.shape == sh and len(sh) == 1):
                raise ConfigError(
                    f"rows[{j}] ({names[j]!r}): A must have shape (k, {m}) "
                    f"and b shape (k,), got {np.shape(Aj)} and {np.shape(bj)}"
                )
            a = a.reshape(-1, 1)
        As.append(a)
        bs.append(bb)
        key.append(sh[0])
    if len(names) == 1:
        return As[0], bs[0], tuple(key)
    return np.concatenate(As), np.concatenate(bs), tuple(key)


def _checked_flat(
    al: Sequence[float], bl: Sequence[float], counts: Sequence[int], ng: int
) -> tuple[list[float], list[float], tuple[int, ...]]:
    """:meth:`PriorityQP.solve_scalar`'s arguments as lists of floats and a tuple of counts
    (the checks and messages of the compiled core's: ConfigError naming the argument).
    ``array("d", ...)`` converts as the C code does (real numbers only, no strings)."""
    try:
        key: tuple[int, ...] | None = tuple(map(_index, counts))
    except TypeError:
        key = None
    if key is None or len(key) != ng or min(key, default=0) < 0:
        raise ConfigError(
            f"counts: one row count (an integer >= 0) per group ({ng} groups), got {counts!r}"
        )
    n = sum(key)
    if len(al) != n or len(bl) != n:
        raise ConfigError(
            f"al, bl: need sum(counts) = {n} values each, got {len(al)} and {len(bl)}"
        )
    out: list[list[float]] = []
    for name, seq in (("al", al), ("bl", bl)):
        try:
            out.append(_doubles("d", seq).tolist())
        except (TypeError, ValueError, OverflowError):
            for i, x in enumerate(seq):
                try:
                    _doubles("d", [x])
                except (TypeError, ValueError, OverflowError):
                    raise ConfigError(f"{name}[{i}]: must be a real number, got {x!r}") from None
            raise  # pragma: no cover (no single item fails)
    return out[0], out[1], key


def _scan_scalar(
    al: list[float], cl: list[float], curv: list[float], D0: float
) -> tuple[list[float], float, float, float]:
    """m = 1, one pass over the rows (slopes ``al`` in u, values ``cl`` at v = 0, per-row 2 K
    ``curv``): their norms in v, the smallest row curvature 2 K n^2, and the interval
    [w_lo, w_hi] the fast path's rows sign(a) w >= c / n (w = -v) leave for w."""
    nl: list[float] = []
    low = math.inf
    w_lo, w_hi = -1.0, 1.0
    for x, y, kk in zip(al, cl, curv, strict=False):  # equal lengths by construction
        nx = abs(x) * D0
        nl.append(nx)
        r = y / nx if nx else math.inf
        if x > 0.0:
            if r > w_lo:
                w_lo = r
        elif -r < w_hi:
            w_hi = -r
        cv = kk * nx * nx
        if cv < low:
            low = cv
    return nl, low, w_lo, w_hi


class _Problem:
    """One solve's data, scaled: row i reads a_i u + b_i = ad_i . v + c_i, v in [-1, 1]^m, and
    the input cost's linear term q in v (from the solve's u_ref, :meth:`.ScaledQP.linear`).

    The staged solves work on Python lists (with a handful of rows, list arithmetic and one
    array conversion per stage beat a dozen small numpy calls), and on each group's rows
    divided by the group's largest row norm nu_j in v (the unit of its slack variable), so
    that no product K_j nu_j^2 is ever formed: curvatures are compared as logarithms."""

    __slots__ = (
        "adl",
        "adn",
        "cl",
        "cn",
        "groups",
        "log_hi",
        "log_lo",
        "nl",
        "nn",
        "nu",
        "q",
        "rows",
        "solves",
    )

    def __init__(
        self,
        adl: list[list[float]],
        cl: list[float],
        nl: list[float],
        groups: list[slice],
        q: npt.NDArray[np.float64],
    ) -> None:
        self.adl = adl  # rows in v (lists of m floats)
        self.cl = cl  # row values at v = 0
        self.nl = nl  # row norms in v
        self.groups = groups
        self.q = q
        self.solves = 0
        self.rows = [range(sl.start, sl.stop) for sl in groups]
        # a group flatter than this in v is constant to all purposes (and 1/nu must exist)
        self.nu = [nu if nu > _FLAT else 0.0 for nu in (max(nl[sl], default=0.0) for sl in groups)]
        self.adn: list[list[float]] = []
        self.cn: list[float] = []
        self.nn: list[float] = []
        self.log_hi: list[float] = []
        self.log_lo: list[float] = []

    def normalize(self, log_2k: tuple[float, ...]) -> None:
        """Per-group normalized rows and log-curvatures log(2 K nu^2), given the groups'
        log(2 K) (once per solve)."""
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
            if nu:
                hi, lo = _log_curvature(nl[self.groups[g]], log_2k[g])
            else:  # the group does not depend on u
                hi = lo = -math.inf
            self.log_hi.append(hi)
            self.log_lo.append(lo)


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
