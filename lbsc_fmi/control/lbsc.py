"""LBSC (paper eq. 16/25) and its two QP-based relatives behind one class.

* ``LBSC``: GP-learned model error, robust barriers and ES-CLF, safety strictly before
  stability (K_eps >> K_eta, realised as a priority by :mod:`lbsc_fmi.control.qp`).
* ``LBSC-N``: the ablation with K_eps = K_eta (equal priority, slacks traded 1:1).
* ``CBF-CLF-QP`` (Ames et al. 2017): the same QP on the nominal model, nothing learned.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.base import QP_STATUS, Decision
from lbsc_fmi.control.constraints import ErrorBound
from lbsc_fmi.control.learning import ChannelLearners, warm_up
from lbsc_fmi.control.problem import ControlProblem
from lbsc_fmi.control.qp import PriorityQP
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.design import GpDesign

__all__ = ["LbscController"]

FloatArray = NDArray[np.float64]


class LbscController:
    """Robust CBF-CLF-QP with GP-learned model error.

    Parameters are only stored here; :meth:`start` builds the learners and the QP for a
    problem (learned state: ``learners_``, ``qp_``, ``u_prev_``).
    """

    def __init__(
        self,
        *,
        name: str = "lbsc",
        K_eps: float = 1e30,
        K_eta: float = 1e20,
        learn: bool = True,
        gp: GpDesign | None = None,
    ) -> None:
        self.name = name
        self.K_eps = K_eps
        self.K_eta = K_eta
        self.learn = learn
        self.gp = gp

    def start(self, problem: ControlProblem) -> LbscController:
        for label, value in (("K_eps", self.K_eps), ("K_eta", self.K_eta)):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{label}: slack weight must be finite and > 0, got {value!r}")
        self.problem_ = problem
        if self.learn:
            warm_up()
        design = self.gp or GpDesign()
        self.c_delta_ = design.c_delta if self.learn else 0.0
        self.qp_ = PriorityQP.from_weights(
            self.K_eps, self.K_eta, problem.H, problem.u_min, problem.u_max
        )
        self.u_prev_ = np.zeros(len(problem.u_min))
        self.learners_: ChannelLearners | None = None
        self._nan = [math.nan] * len(problem.channel_names)
        self._zero_bound = ErrorBound.zero(len(problem.channel_names))
        return self

    def step(self, t: float, y: FloatArray) -> Decision:
        problem = self.problem_
        model = problem.model(y)
        if self.learn:
            if self.learners_ is None:
                self.learners_ = ChannelLearners(problem, self.gp or GpDesign(), y)
            learners = self.learners_
            learners.observe_and_predict(t, y, self.u_prev_, model)
            mu, sigma = learners.mu.tolist(), learners.sigma.tolist()
            bound = ErrorBound(mu, sigma, self.c_delta_)
        else:
            bound, mu, sigma = self._zero_bound, self._nan, self._nan
        x = problem.state(y)
        safety = [b.row(x, model, bound) for b in problem.barriers]
        stability = problem.clf.row(x, model, bound)
        t0 = time.perf_counter()
        A_s, b_s = np.array([r.A for r in safety]), np.array([r.b for r in safety])
        A_c, b_c = np.array([stability.A]), np.array([stability.b])
        solution = self.qp_.solve([(A_s, b_s), (A_c, b_c)], fallback=self.u_prev_)
        qp_time = time.perf_counter() - t0
        u = solution.u
        self.u_prev_ = u
        u_list = u.tolist()
        residual = max(sum(a * ui for a, ui in zip(r.A, u_list, strict=True)) + r.b for r in safety)
        return Decision(
            u=u,
            barrier_values=[r.value for r in safety],
            clf_value=stability.value,
            slack_safety=solution.slacks[0],
            slack_stability=solution.slacks[1],
            safety_residual=residual,
            mu=mu,
            sigma=sigma,
            qp_status=QP_STATUS.get(solution.status, QP_STATUS["fallback"]),
            qp_time=qp_time,
        )
