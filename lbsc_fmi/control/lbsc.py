"""LBSC (paper eq. 16/25) and its two QP-based relatives behind one class.

* ``LBSC-paper``: GP-learned model error, robust barriers and ES-CLF, safety strictly before
  stability (K_eps >> K_eta, realised as a priority by :mod:`lbsc_fmi.control.qp`): the
  paper's formulation.
* ``LBSC`` (the default): the same with a comfort level between safety and stability when
  the design states ``input_rate_max``: each input moves by at most ``input_rate_max * h``
  per step unless safety needs more (strict priorities: safety > input rate > stability >
  input cost). The paper's min-norm cost makes the input jump by about 2 c_delta sigma M
  whenever the robust CLF row's ``|L_sigma V|`` term changes sign (v4 crossing v_d); the rate
  level removes that chatter without touching the safety rows. With ``accel_max`` /
  ``decel_max`` the same strict level (its own group ``accel``, weighted as the rate rows)
  also bounds each learned channel's predicted acceleration ``a = B^+ (f + g u) + mu`` (the
  nominal model plus the GP's mean error) to ``[-decel_max, accel_max]``: a ride-comfort
  bound (ISO 15622's 2-s mean acceleration) that a barrier still overrides.
* ``LBSC-N``: the ablation with K_eps = K_eta (equal priority, slacks traded 1:1).
* ``CBF-CLF-QP`` (Ames et al. 2017): the same QP on the nominal model, nothing learned.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.accel import acceleration_rows
from lbsc_fmi.control.base import Decision, QpStatus
from lbsc_fmi.control.constraints import ErrorBound
from lbsc_fmi.control.core import resolve_core
from lbsc_fmi.control.kernel import StepKernel, step_kernel_of
from lbsc_fmi.control.learning import ChannelLearners, warm_up
from lbsc_fmi.control.problem import ControlProblem
from lbsc_fmi.control.qp import PriorityQP, QPResult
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
        input_rate_max: float | None = None,
        period: float | None = None,
        accel_max: float | None = None,
        decel_max: float | None = None,
        barrier_margins: dict[str, float] | None = None,
        input_delay: int = 0,
        clf_smoothing: float | None = None,
        input_cost: Sequence[float] | None = None,
        clf_row: bool = True,
        core: str | None = None,
    ) -> None:
        self.name = name
        self.K_eps = K_eps
        self.K_eta = K_eta
        self.learn = learn
        self.gp = gp
        self.input_rate_max = input_rate_max
        self.period = period
        self.accel_max = accel_max
        self.decel_max = decel_max
        self.barrier_margins = barrier_margins
        self.input_delay = input_delay
        self.clf_smoothing = clf_smoothing
        self.input_cost = input_cost
        self.clf_row = clf_row
        self.core = core

    def start(self, problem: ControlProblem) -> LbscController:
        for label, value in (("K_eps", self.K_eps), ("K_eta", self.K_eta)):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{label}: slack weight must be finite and > 0, got {value!r}")
        self.problem_ = problem
        self.core_ = resolve_core(self.core)
        m = len(problem.u_min)
        self.H_ = self._input_cost(problem)
        if self.learn:
            warm_up(self.core_)
        design = self.gp or GpDesign()
        self.c_delta_ = design.c_delta if self.learn else 0.0
        self.error_map_ = np.asarray(problem.error_map, dtype=np.float64)
        self.error_rows_ = self.error_map_.tolist()  # by rows, for the acceleration rows
        self.qp_ = self._build_qp(problem)
        self.u_zero_ = np.zeros(m)
        margins = dict(self.barrier_margins or {})
        names = [b.name for b in problem.barriers]
        unknown = sorted(set(margins) - set(names))
        if unknown:
            raise ConfigError(f"barrier_margins: no barrier {unknown} (barriers: {names})")
        for name, value in margins.items():
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"barrier_margins.{name}: must be finite and >= 0, got {value!r}")
        self.margins_ = [float(margins.get(name, 0.0)) for name in names]
        smoothing = self.clf_smoothing
        if smoothing is not None and not (math.isfinite(smoothing) and smoothing > 0):
            raise ConfigError(f"clf_smoothing: must be finite and > 0, got {smoothing!r}")
        self.smoothing_ = float(smoothing or 0.0)
        if self.input_delay not in (0, 1):
            raise ConfigError(f"input_delay: 0 or 1 steps, got {self.input_delay!r}")
        self.u_prev_ = np.zeros(len(problem.u_min))
        self.u_applied_ = self.u_prev_  # what the plant ran the last step with
        self.learners_: ChannelLearners | None = None
        self._nan = [math.nan] * len(problem.channel_names)
        self._zero_bound = ErrorBound.zero(len(problem.channel_names))
        self._zeros = [0.0] * len(problem.channel_names)
        # the compiled core's lean step: the problem's compiled constraint assembly (the
        # built-in problems have one; a user's problem assembles its rows in Python, with
        # the compiled GP and QP all the same)
        self.kernel_: StepKernel | None = (
            step_kernel_of(problem, self.c_delta_, self.margins_, self.smoothing_)
            if self.core_ == "compiled" and len(problem.u_min) == 1
            else None
        )
        return self

    def _input_cost(self, problem: ControlProblem) -> FloatArray:
        """H: the problem's, or the design's ``input_cost`` diagonal (checked)."""
        m = len(problem.u_min)
        if self.input_cost is None:
            return np.asarray(problem.H, dtype=np.float64)
        cost = [float(w) for w in self.input_cost]
        if len(cost) != m or not all(math.isfinite(w) and w > 0.0 for w in cost):
            raise ConfigError(f"input_cost: one positive finite weight per input ({m}), got {cost}")
        return np.diag(cost)

    def _build_qp(self, problem: ControlProblem) -> PriorityQP:
        """The QP's groups: safety, the optional comfort level (input rate, acceleration),
        stability (without a CLF row: a pure safety filter of u_ref); ``stability_bit_``
        marks the stability group in a solution's ``traded`` mask."""
        stability = [[("stability", self.K_eta)]] if self.clf_row else []
        comfort = self._comfort_groups(problem)
        if not comfort:
            self.stability_bit_ = (1 << 1) if self.clf_row else 0
            groups = [("safety", self.K_eps), *(level[0] for level in stability)]
            return PriorityQP(groups, self.H_, problem.u_min, problem.u_max, core=self.core_)
        # strict levels, declared (weights alone let the QP merge the safety and rate rows
        # into one level when their curvatures are alike: measured, an ACC scenario left the
        # safe set by 5 mm); the paper's weights within them keep the QP's fast path for the
        # steps where every row can hold
        self.stability_bit_ = (1 << (1 + len(comfort))) if self.clf_row else 0
        return PriorityQP.from_priorities(
            [[("safety", self.K_eps)], comfort, *stability],
            self.H_,
            problem.u_min,
            problem.u_max,
            core=self.core_,
        )

    def _comfort_groups(self, problem: ControlProblem) -> list[tuple[str, float]]:
        """The comfort level's groups (checked): ``input_rate`` when the rate is bounded,
        ``accel`` when an acceleration bound is; both weighted alike, so a conflict between
        them is shared (both rows are in the input's unit)."""
        weight = math.sqrt(self.K_eps * self.K_eta)
        groups: list[tuple[str, float]] = []
        rate = self.input_rate_max
        if rate is not None:
            period = self.period
            if not (math.isfinite(rate) and rate > 0):
                raise ConfigError(f"input_rate_max: must be finite and > 0, got {rate!r}")
            if period is None or not (math.isfinite(period) and period > 0):
                raise ConfigError(
                    f"period: the rate level needs the control period, got {period!r}"
                )
            self.step_change_ = rate * period
            eye = np.eye(len(problem.u_min))
            self.rate_A_ = np.vstack([eye, -eye])  # the rows' matrix: the same every step
            groups.append(("input_rate", weight))
        self.accel_bounds_: list[tuple[float, float]] = []
        for label, value, sign in (
            ("accel_max", self.accel_max, 1.0),
            ("decel_max", self.decel_max, -1.0),
        ):
            if value is None:
                continue
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{label}: must be finite and > 0, got {value!r}")
            self.accel_bounds_.append((sign, float(value)))
        if self.accel_bounds_:
            groups.append(("accel", weight))
        return groups

    def step(
        self,
        t: float,
        y: FloatArray,
        u_ref: FloatArray | None = None,
        data_age: FloatArray | None = None,
    ) -> Decision:
        """The decision at (t, y) with the reference input ``u_ref`` (None: 0) and the
        measurements' ages ``data_age`` (None: fresh): :meth:`_lean_step` on the compiled
        core with a problem kernel, else :meth:`_step` (the rows assembled in Python)."""
        if self.kernel_ is not None:
            return self._lean_step(t, y, u_ref, data_age)
        ref = self.u_zero_ if u_ref is None else np.asarray(u_ref, np.float64)
        return self._step(t, y, ref, data_age)

    def _lean_step(
        self, t: float, y: FloatArray, u_ref: FloatArray | None, data_age: FloatArray | None
    ) -> Decision:
        """One decision in a few foreign calls (m = 1): the kernel's model, learning data
        and rows, the compiled GPs, one compiled QP solve; the same decision as
        :meth:`_step` (tests/test_core_agreement.py)."""
        kernel = self.kernel_
        assert kernel is not None
        kernel.at(y)
        if self.learn:
            learners = self.learners_
            if learners is None:
                learners = self.learners_ = ChannelLearners(
                    self.problem_, self.gp or GpDesign(), y, core="compiled"
                )
            errors, features = kernel.learning_data(t, float(self.u_applied_[0]))
            learners.observe_values(features, errors, data_age)
            mu, sigma = learners.mu.tolist(), learners.sigma.tolist()
            A, b, values = kernel.rows(mu, sigma)
        else:
            mu, sigma = self._nan, self._nan
            A, b, values = kernel.rows(self._zeros, self._zeros)
        nb = len(values) - 1
        if u_ref is None:
            ref, ref0 = self.u_zero_, 0.0
        else:
            ref = np.asarray(u_ref, dtype=np.float64)
            ref0 = float(ref[0])
        accel = None
        if self.accel_bounds_:  # the acceleration rows: the kernel's f and g at this y
            f, g, _B, _J = kernel.model_parts()
            accel = acceleration_rows(self.error_rows_, self.accel_bounds_, f, g, self._learned(mu))
        t0 = time.perf_counter()
        u_prev = float(self.u_prev_[0])
        if accel is not None:
            solution = self._lean_comfort_solve(accel, A, b, nb, u_prev, ref0)
        elif self.input_rate_max is None:
            if self.clf_row:
                counts: tuple[int, ...] = (nb, 1)
                al, bl = A, b
            else:
                counts, al, bl = (nb,), A[:nb], b[:nb]
            solution = self.qp_.solve_scalar(al, bl, counts, u_prev, ref0)
        else:
            step = self.step_change_
            lo, hi = -u_prev - step, u_prev - step
            if self.clf_row:
                counts = (nb, 2, 1)
                al, bl = (*A[:nb], 1.0, -1.0, A[nb]), (*b[:nb], lo, hi, b[nb])
            else:
                counts, al, bl = (nb, 2), (*A[:nb], 1.0, -1.0), (*b[:nb], lo, hi)
            solution = self.qp_.solve_scalar(al, bl, counts, u_prev, ref0)
        qp_time = time.perf_counter() - t0
        ui = float(solution.u[0])
        residual = max([A[i] * ui + b[i] for i in range(nb)])
        return self._decision(solution, values[:nb], values[nb], residual, mu, sigma, qp_time, ref)

    def _lean_comfort_solve(
        self,
        accel: tuple[list[list[float]], list[float]],
        A: Sequence[float],
        b: Sequence[float],
        nb: int,
        u_prev: float,
        ref0: float,
    ) -> QPResult:
        """:meth:`_lean_step`'s solve with the acceleration rows ``accel`` (and the rate rows
        when the rate is bounded): the rows as flat floats and counts, the groups in the QP's
        order."""
        acc_A, acc_b = accel
        al: list[float] = list(A[:nb])
        bl: list[float] = list(b[:nb])
        counts = [nb]
        if self.input_rate_max is not None:
            step = self.step_change_
            al += [1.0, -1.0]
            bl += [-u_prev - step, u_prev - step]
            counts.append(2)
        al += [row[0] for row in acc_A]
        bl += acc_b
        counts.append(len(acc_b))
        if self.clf_row:
            al.append(A[nb])
            bl.append(b[nb])
            counts.append(1)
        return self.qp_.solve_scalar(al, bl, tuple(counts), u_prev, ref0)

    def _learned(self, mu: Sequence[float]) -> Sequence[float]:
        """The GP's mean error per channel, 0 when nothing is learned (mu is then NaN)."""
        return mu if self.learn else self._zeros

    def _step(
        self, t: float, y: FloatArray, u_ref: FloatArray, data_age: FloatArray | None
    ) -> Decision:
        problem = self.problem_
        model = problem.model(y)
        if self.learn:
            if self.learners_ is None:
                self.learners_ = ChannelLearners(problem, self.gp or GpDesign(), y, core=self.core_)
            learners = self.learners_
            learners.observe_and_predict(t, y, self.u_applied_, model, data_age)
            mu, sigma = learners.mu.tolist(), learners.sigma.tolist()
            bound = ErrorBound(mu, sigma, self.c_delta_)
        else:
            bound, mu, sigma = self._zero_bound, self._nan, self._nan
        x = problem.state(y)
        safety = [
            b.row(x, model, bound, margin)
            for b, margin in zip(problem.barriers, self.margins_, strict=True)
        ]
        stability = problem.clf.row(x, model, bound, self.smoothing_)
        t0 = time.perf_counter()
        A_s, b_s = np.array([r.A for r in safety]), np.array([r.b for r in safety])
        rows = [(A_s, b_s)]
        if self.input_rate_max is not None:
            rows.append(self._rate_rows())
        if self.accel_bounds_:
            acc_A, acc_b = acceleration_rows(
                self.error_rows_,
                self.accel_bounds_,
                model.f.tolist(),
                model.g.tolist(),
                self._learned(mu),
            )
            m = len(problem.u_min)
            rows.append((np.array(acc_A, dtype=np.float64).reshape(-1, m), np.array(acc_b)))
        if self.clf_row:
            rows.append((np.array([stability.A]), np.array([stability.b])))
        solution = self.qp_.solve(rows, fallback=self.u_prev_, u_ref=u_ref)
        qp_time = time.perf_counter() - t0
        u_list = solution.u.tolist()
        residual = max(sum(a * ui for a, ui in zip(r.A, u_list, strict=True)) + r.b for r in safety)
        barrier_values = [r.value for r in safety]
        return self._decision(
            solution, barrier_values, stability.value, residual, mu, sigma, qp_time, u_ref
        )

    def _decision(
        self,
        solution: QPResult,
        barrier_values: Sequence[float],
        clf_value: float,
        residual: float,
        mu: Sequence[float],
        sigma: Sequence[float],
        qp_time: float,
        u_ref: FloatArray,
    ) -> Decision:
        """The step's Decision from its QP solution; the input is remembered: the plant runs
        the coming step with this decision, or (input_delay 1: a Jacobi engine) with the
        previous one, and the learner's next target is against that."""
        u = solution.u
        self.u_applied_ = self.u_prev_ if self.input_delay else u
        self.u_prev_ = u
        return Decision(
            u=u,
            barrier_values=barrier_values,
            clf_value=clf_value,
            slack_safety=solution.slacks[0],
            slack_stability=solution.slacks[-1] if self.clf_row else math.nan,
            safety_residual=residual,
            mu=mu,
            sigma=sigma,
            qp_status=QpStatus.from_label(solution.status),
            qp_time=qp_time,
            u_ref=u_ref,
            stability_traded=bool(solution.traded & self.stability_bit_),
        )

    def _rate_rows(self) -> tuple[FloatArray, FloatArray]:
        """``|u - u_prev| <= input_rate_max h`` per input; the first decision moves from 0
        (the input's start value: the controller engages gently, as an ACC does)."""
        step = self.step_change_
        return self.rate_A_, np.concatenate([-self.u_prev_ - step, self.u_prev_ - step])
