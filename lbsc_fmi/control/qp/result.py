"""The outcome of one solve: :class:`QPResult` and its statuses."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from lbsc_fmi.errors import ConfigError

FloatArray = npt.NDArray[np.float64]

STATUS_OPTIMAL = "optimal"
STATUS_INVALID = "invalid-data"
STATUS_FAILED = "solver-failed"


@dataclass(frozen=True)
class QPResult:
    """Outcome of one :meth:`PriorityQP.solve`.

    ``u`` is always a finite input inside the bounds. On ``status == "optimal"`` it solves the
    problem; otherwise it is the fallback: for "invalid-data" the caller's ``fallback``
    projected onto the bounds (or the projection of 0 if none or non-finite was given); for
    "solver-failed" the input minimizing the top-priority group's slack found by a linear
    program (HiGHS), or, if that fails too, the projected caller fallback. ``slacks`` are the
    group slacks max(0, max_i (A u + b)_i) at ``u``, in the groups' order; ``objective`` is the
    weighted objective 1/2 (u - u_ref)^T H (u - u_ref) + sum_j K_j slack_j^2 at ``u``, with the
    solve's reference input ``u_ref`` (0 if none was given; NaN for invalid data).
    ``n_levels`` counts the priority levels the solve resolved (1: the fast path settled
    everything at once; levels below the one that pins u are not counted; 0 on failure),
    ``n_solves`` the quadprog calls, ``fast_path`` whether the single all-hard QP was the
    answer. ``traded`` is a bitmask of the groups whose slack was weighed against the input
    cost (bit j: group j): those sharing the input cost's priority level (:mod:`.levels`),
    when that level was solved with u still free. 0 on the fast path, for declared priorities
    (the input cost alone last), when a higher level pinned u, and on failure. A positive
    slack of a traded group is the weighted optimum's deliberate compromise with the input
    cost; of any other group, a conflict with a more important one (or the bounds).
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
    traded: int = 0

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OPTIMAL

    def slack(self, name: str) -> float:
        """The slack of the group called ``name``."""
        try:
            return self.slacks[self.group_names.index(name)]
        except ValueError:
            raise ConfigError(f"no soft group named {name!r} (have {self.group_names})") from None


_new, _setattr = object.__new__, object.__setattr__


def _new_result(
    u: FloatArray,
    slacks: tuple[float, ...],
    status: str,
    objective: float,
    n_levels: int,
    n_solves: int,
    message: str,
    group_names: tuple[str, ...],
    fast_path: bool,
    traded: int,
) -> QPResult:
    """``QPResult(...)`` for the solves' hot path: a frozen dataclass's ``__init__`` sets each
    field by a separate ``object.__setattr__`` (1-2 us here, a tenth of a scalar solve); this
    sets the instance dict at once. Same object (tests/test_qp.py checks it field by field)."""
    res = _new(QPResult)
    _setattr(
        res,
        "__dict__",
        {
            "u": u,
            "slacks": slacks,
            "status": status,
            "objective": objective,
            "n_levels": n_levels,
            "n_solves": n_solves,
            "message": message,
            "group_names": group_names,
            "fast_path": fast_path,
            "traded": traded,
        },
    )
    return res
