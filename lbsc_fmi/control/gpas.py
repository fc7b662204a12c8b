"""GPAS: GP-based adaptive-sampling MPC with the cross-entropy method (paper baseline [3]).

Every ``replan_every`` control steps it samples input sequences (one input per prediction
step) from a Gaussian, rolls them out (vectorized) on the nominal model plus the GP mean,
scores them by a cost that trades tracking (sum of V) against barrier violation (sum of
squared negative h_i) and input smoothness, refits the Gaussian to the elite fraction, and
applies the first input of the final mean until the next replan; the plan is warm-started by
shifting it one prediction step. The GP mean along the horizon is predicted once per replan,
along the incumbent plan's rollout, and added to every sample's rollout: the samples differ
little from the incumbent, and predicting 64 x horizon points per iteration would cost ten
times the whole step. The GPs learn from every control step.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.base import Decision, QpStatus
from lbsc_fmi.control.learning import ChannelLearners, warm_up
from lbsc_fmi.control.problem import ControlProblem
from lbsc_fmi.scenario.design import GpasDesign, GpDesign

__all__ = ["GpasController"]

FloatArray = NDArray[np.float64]


class GpasController:
    name = "gpas"

    def __init__(
        self,
        *,
        design: GpasDesign | None = None,
        gp: GpDesign | None = None,
        period: float = 0.02,
        core: str | None = None,
    ) -> None:
        self.design = design
        self.gp = gp
        self.period = period
        self.core = core  # the GPs' (lbsc_fmi.control.core); the rollouts are NumPy either way

    def start(self, problem: ControlProblem) -> GpasController:
        d = self.design or GpasDesign()
        self.problem_ = problem
        warm_up(self.core)
        self.design_ = d
        m = len(problem.u_min)
        self.rng_ = np.random.default_rng(d.seed)
        self.plan_ = np.zeros((d.horizon, m))
        self.spread0_ = (problem.u_max - problem.u_min) / 4.0
        self.u_prev_ = np.zeros(m)
        self.learners_: ChannelLearners | None = None
        self.n_elite_ = max(2, round(d.elite_fraction * d.samples))
        self.replan_every_ = max(1, round(d.step / self.period))
        self._since_plan = -1
        self._planned = False
        return self

    def _cost(self, states: FloatArray, controls: FloatArray) -> FloatArray:
        problem, d = self.problem_, self.design_
        future = states[:, 1:]
        cost = d.tracking_weight * problem.clf.V(future).sum(axis=1)
        for barrier in problem.barriers:
            violation = np.minimum(barrier.h(future), 0.0)
            cost += d.barrier_weight * (violation**2).sum(axis=1)
        scale = 1.0 / (problem.u_max - problem.u_min)
        previous = np.broadcast_to(self.u_prev_, (len(controls), 1, len(scale)))
        steps = np.diff(np.concatenate([previous, controls], axis=1), axis=1)
        cost += d.smoothness_weight * ((steps * scale) ** 2).sum(axis=(1, 2))
        return cost

    def step(
        self,
        t: float,
        y: FloatArray,
        u_ref: FloatArray | None = None,
        data_age: FloatArray | None = None,
    ) -> Decision:
        """The plan's first input. GPAS is not a QP filter: a reference input is recorded
        (for the report's comparison) but does not enter its sampled cost."""
        problem = self.problem_
        if self.learners_ is None:
            self.learners_ = ChannelLearners(problem, self.gp or GpDesign(), y, core=self.core)
        learners = self.learners_
        learners.observe_and_predict(t, y, self.u_prev_, problem.model(y), data_age)
        t0 = time.perf_counter()
        if self._since_plan >= self.replan_every_ or self._since_plan < 0:
            self._replan(t, y)
            self._since_plan = 0
        self._since_plan += 1
        u = np.clip(self.plan_[0], problem.u_min, problem.u_max)
        solve_time = time.perf_counter() - t0
        self.u_prev_ = u
        x = problem.state(y)
        return Decision(
            u=u,
            barrier_values=[float(b.h(x)) for b in problem.barriers],
            clf_value=float(problem.clf.V(x)),
            slack_safety=float("nan"),
            slack_stability=float("nan"),
            safety_residual=float("nan"),
            mu=learners.mu.tolist(),
            sigma=learners.sigma.tolist(),
            qp_status=QpStatus.NO_QP,
            qp_time=solve_time,
            u_ref=np.zeros_like(u) if u_ref is None else np.asarray(u_ref, dtype=np.float64),
            stability_traded=False,
        )

    def _replan(self, t: float, y: FloatArray) -> None:
        problem, d = self.problem_, self.design_
        learners = self.learners_
        assert learners is not None
        lo, hi = problem.u_min, problem.u_max
        mean = np.concatenate([self.plan_[1:], self.plan_[-1:]]) if self._planned else self.plan_
        self._planned = True
        # the learned error along the incumbent's rollout, one value per channel and step
        learned = np.zeros((len(learners.gps), d.horizon))

        def along_incumbent(channel: int, step: int, features: FloatArray) -> FloatArray:
            learned[channel, step] = learners.mean(channel, step, features)[0]
            return learned[channel, step : step + 1]

        problem.rollout(t, y, mean[None], d.step, along_incumbent)

        def from_incumbent(channel: int, step: int, features: FloatArray) -> FloatArray:
            return learned[channel, step : step + 1]

        spread = np.broadcast_to(self.spread0_, mean.shape).copy()
        for _ in range(d.iterations):
            samples = mean + spread * self.rng_.standard_normal((d.samples, *mean.shape))
            samples[0] = mean  # keep the incumbent
            samples = np.clip(samples, lo, hi)
            states = problem.rollout(t, y, samples, d.step, from_incumbent)
            elite = samples[np.argsort(self._cost(states, samples))[: self.n_elite_]]
            mean = elite.mean(axis=0)
            spread = elite.std(axis=0) + 1e-3 * self.spread0_
        self.plan_ = mean
