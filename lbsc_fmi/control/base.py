"""The one interface every controller offers the co-simulation master.

``controller.start(problem)`` resets all learned state (scikit-learn style: the constructor only
stores parameters; what is learned ends in ``_``) and returns the controller;
``controller.step(t, y, u_ref)`` observes the measured outputs and returns a :class:`Decision`;
``u_ref`` is the step's reference input (:mod:`lbsc_fmi.scenario.reference`), which a QP
controller's input cost ``1/2 (u - u_ref)' H (u - u_ref)`` stays closest to (None: 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.problem import ControlProblem

__all__ = ["CONTROLLERS", "PAPER_CONTROLLERS", "Controller", "Decision", "QpStatus"]

FloatArray = NDArray[np.float64]

#: The controllers by their command-line names: ``lbsc`` (the default: the paper's LBSC with
#: the design's input-rate comfort level), then the paper's comparison: its LBSC as published,
#: the equal-weight ablation, the nominal CBF-CLF-QP and the GP-MPC baseline.
CONTROLLERS = ("lbsc", "lbsc-paper", "lbsc-n", "cbf-clf-qp", "gpas")
#: The paper's own four (its Fig. 4 and Table I).
PAPER_CONTROLLERS = ("lbsc-paper", "lbsc-n", "cbf-clf-qp", "gpas")


class QpStatus(IntEnum):
    """The code recorded per step (the ``qp_status`` column): how the input was obtained."""

    OPTIMAL = 0
    FALLBACK = 1
    INVALID_DATA = 2
    NO_QP = 3

    @property
    def label(self) -> str:
        """The status as solvers name it: "optimal", "fallback", "invalid-data", "no-qp"."""
        return self.name.lower().replace("_", "-")

    @classmethod
    def from_label(cls, label: str) -> QpStatus:
        """The status a solver names; any other name (e.g. "solver-failed"): FALLBACK."""
        return _BY_LABEL.get(label, cls.FALLBACK)


_BY_LABEL = {status.label: status for status in QpStatus}


@dataclass(slots=True)
class Decision:
    """The input for the coming step and what the controller knew when it chose it."""

    u: FloatArray  # (m,)
    barrier_values: Sequence[float]  # h_i(x), one per barrier
    clf_value: float  # V(x)
    slack_safety: float  # NaN where the controller has no such slack
    slack_stability: float
    safety_residual: float  # max_i (A_i u + b_i) of the safety rows at u: >= -tol means active
    mu: Sequence[float]  # learned model error per channel (NaN if not learned)
    sigma: Sequence[float]
    qp_status: int  # a QpStatus
    qp_time: float  # s spent in the QP (or the optimizer)
    u_ref: FloatArray  # (m,) the reference input the QP stayed closest to (0: none)
    stability_traded: bool  # the stability slack was weighed against the input cost

    @property
    def intervention(self) -> FloatArray:
        """u - u_ref: how much the controller changed the reference input."""
        change: FloatArray = self.u - self.u_ref
        return change


class Controller(Protocol):
    name: str

    def start(self, problem: ControlProblem) -> Controller: ...

    def step(
        self,
        t: float,
        y: FloatArray,
        u_ref: FloatArray | None = None,
        data_age: FloatArray | None = None,
    ) -> Decision:
        """The decision at (t, y); ``u_ref`` the reference input of this step (None: 0);
        ``data_age`` each measurement's known age in s (None: all fresh; a learning controller
        takes it into account, :mod:`lbsc_fmi.control.staleness`)."""
        ...
