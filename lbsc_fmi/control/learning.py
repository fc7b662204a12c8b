"""Per-channel GP learners of the model error, shared by LBSC and GPAS."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.constraints import AffineModel
from lbsc_fmi.control.core import resolve_core
from lbsc_fmi.control.gp import SlidingWindowGP
from lbsc_fmi.control.gp.codes import RefitFlag
from lbsc_fmi.control.problem import ControlProblem, model_error
from lbsc_fmi.control.refit_budget import RefitBudget
from lbsc_fmi.control.staleness import (
    channel_ages,
    channel_dependence,
    staleness_widening,
    window_of,
)
from lbsc_fmi.control.targets import differenced_channels, midpoint_target
from lbsc_fmi.scenario.design import GpDesign

__all__ = ["ChannelLearners", "FloatList", "propagated_noise", "warm_up"]

_warm = False


def warm_up(core: str | None = None) -> None:
    """Run one GP fit and refit on synthetic data, once per process, and import the compiled
    GP when ``core`` is compiled: what a process does the first time, done before a run.

    The first L-BFGS-B call of a fresh process loads code lazily (hundreds of ms), and the
    first import of the compiled GP's module compiles it where no bytecode is cached (3 ms,
    measured: the first control step of every campaign worker); both are kept out of the
    control steps' real-time budget."""
    global _warm
    if resolve_core(core) == "compiled":
        import lbsc_fmi.control.gp.compiled  # noqa: F401
    if _warm:
        return
    gp = SlidingWindowGP(2, window=10, refit_max_iter=3)
    grid = np.linspace(0.0, 1.0, 10)
    gp.fit(np.column_stack([grid, grid**2]), np.sin(3.0 * grid))
    gp.refit()
    gp.update_predict(np.array([1.1, 1.2]), 0.5)
    gp.predict_batch(np.zeros((4, 2)))
    _warm = True


FloatArray = NDArray[np.float64]


class FloatList(list[float]):
    """The per-channel ``mu`` / ``sigma``: a plain list (cheap to write per step, and what the
    QP wants) that also has ndarray's ``tolist()``, for callers written against arrays."""

    def tolist(self) -> list[float]:
        return [float(v) for v in self]


class ChannelLearners:
    """One sliding-window GP per learned channel of a problem.

    Each channel's first feature is time and the others are velocities, so the initial length
    scales are (length_scale_time, length_scale_velocity, ...). ``core`` picks the GP class:
    ``compiled`` (:class:`~lbsc_fmi.control.gp.CompiledWindowGP`, the per-step work in C),
    ``reference`` (:class:`~lbsc_fmi.control.gp.SlidingWindowGP`), None: compiled if built.
    After each observation ``mu`` and ``sigma`` hold the per-channel prediction.
    """

    def __init__(
        self,
        problem: ControlProblem,
        design: GpDesign,
        y0: FloatArray,
        core: str | None = None,
    ) -> None:
        self.problem = problem
        self.design = design
        self.core = resolve_core(core)
        gp_class: Any = SlidingWindowGP
        if self.core == "compiled":
            from lbsc_fmi.control.gp._cwindow import observe_all
            from lbsc_fmi.control.gp.compiled import CompiledWindowGP

            gp_class = CompiledWindowGP
            self._observe_all = observe_all
        self.gps: list[Any] = []
        noise = getattr(problem, "measurement_noise", None)
        # (a differenced target's noise is not propagated: the floor stays the design's)
        floors = (
            propagated_noise(problem, y0, np.asarray(noise, dtype=float))
            if design.sensor_noise_aware and noise is not None and not differenced_channels(problem)
            else np.zeros(len(problem.channel_names))
        )
        self.noise_floor = np.maximum(floors, design.noise_variance_min)
        for features, floor in zip(problem.features(0.0, y0), self.noise_floor, strict=True):
            k = len(features)
            scales = [design.length_scale_time] + [design.length_scale_velocity] * (k - 1)
            self.gps.append(
                gp_class(
                    k,
                    window=design.window,
                    signal_variance=design.signal_variance,
                    length_scales=scales,
                    noise_variance=max(design.noise_variance, float(floor)),
                    noise_variance_bounds=(float(floor), 1e3),
                    length_scale_bounds=(design.length_scale_min, 1e3),
                    refit_every=design.refit_every,
                    refit_max_iter=design.refit_max_iter,
                    refit_max_evaluations=design.refit_max_evaluations,
                    refit_max_line_search=design.refit_max_line_search,
                    refit_time_limit=design.refit_time_limit,
                ).reset()
            )
        q = len(self.gps)
        self.mu = FloatList([0.0] * q)
        self.sigma = FloatList([0.0] * q)
        self.n_surprises = 0
        self.budget = RefitBudget(q, design.refits_per_step)
        # The C windows, for one observe_all call per step (CompiledWindowGP.reset keeps them).
        self._windows = tuple(gp.core_ for gp in self.gps) if self.core == "compiled" else None
        self._band = float(design.c_delta)
        self._surprise = bool(design.surprise_refit)
        # channels learned from consecutive samples (lbsc_fmi.control.targets), and the last
        # sample (t, y) they difference against
        self._differenced = differenced_channels(problem)
        self._previous: tuple[float, FloatArray] | None = None
        # stale link data (lbsc_fmi.control.staleness): which measurements each channel
        # depends on, probed at y0 on the first stale step
        self._y0 = np.array(y0, dtype=np.float64)
        self._dependence: NDArray[np.bool_] | None = None

    def observe_and_predict(
        self,
        t: float,
        y: FloatArray,
        u_applied: FloatArray,
        model: AffineModel,
        data_age: FloatArray | None = None,
    ) -> None:
        """Add the observation at (t, y) to every channel, then predict there (into mu, sigma).

        sigma is the predictive standard deviation sqrt(latent variance + noise variance).
        If the new observation lies outside mu +- c_delta sigma, the hyper-parameters are
        refitted at once (the model error changed) and the prediction is made again.
        ``data_age``: each measurement's age (s), None when all are fresh (see
        :mod:`lbsc_fmi.control.staleness`; channels learned from differences ignore it).
        """
        features = self.problem.features(t, y)
        if self._differenced:
            self.budget.start_step()
            self._observe_differenced(t, y, u_applied, model, features)
            return
        errors = model_error(self.problem, model, y, u_applied).tolist()
        self.observe_values(features, errors, data_age)

    def _observe_differenced(
        self,
        t: float,
        y: FloatArray,
        u_applied: FloatArray,
        model: AffineModel,
        features: Sequence[FloatArray],
    ) -> None:
        """:meth:`observe_and_predict` when some channels learn from differences: those
        observe the midpoint target of the last step (none at the first step) and predict at
        (t, y), like the others."""
        previous, self._previous = self._previous, (t, np.array(y, dtype=np.float64))
        # measured_derivative is needed only when some channel learns from outputs
        differenced_only = len(self._differenced) == len(self.gps)
        errors = [] if differenced_only else model_error(self.problem, model, y, u_applied).tolist()
        if previous is not None:
            mid_errors, mid_features = midpoint_target(
                self.problem, previous[0], previous[1], t, y, u_applied
            )
        for j, gp in enumerate(self.gps):
            if j not in self._differenced:
                self._learn(j, gp, features[j], float(errors[j]))
                continue
            if previous is not None:
                self._learn(j, gp, mid_features[j], float(mid_errors[j]))
            mu, latent = gp.predict(features[j])
            self.mu[j] = float(mu)
            self.sigma[j] = math.sqrt(latent * latent + gp.noise_variance_)

    def observe_values(
        self,
        features: Sequence[Sequence[float] | FloatArray],
        errors: Sequence[float],
        data_age: FloatArray | None = None,
    ) -> None:
        """Add observation ``(features[j], errors[j])`` to channel j and predict there (into
        ``mu``, ``sigma``), refitting on the first full window or a surprise (see
        :meth:`observe_and_predict`), at most ``refits_per_step`` refits a step (the others
        wait, :mod:`lbsc_fmi.control.refit_budget`). Tuples of floats are the cheapest input.
        ``data_age``: as in :meth:`observe_and_predict`."""
        self.budget.start_step()
        if data_age is not None:
            self._observe_stale(features, errors, data_age)
            return
        if self._windows is not None:
            flags = self._observe_all(
                self._windows, features, errors, self._band, self._surprise, self.mu, self.sigma
            )
            if flags is not None or self.budget.any_owed:  # the general path for those
                for j in range(len(self.gps)):
                    flag = flags[j] if flags is not None else 0
                    if flag or self.budget.owed(j):
                        self._after_update(j, features[j], float(errors[j]), flag)
            return
        for j, (gp, x) in enumerate(zip(self.gps, features, strict=True)):
            self._learn(j, gp, x, float(errors[j]))

    def _observe_stale(
        self,
        features: Sequence[Sequence[float] | FloatArray],
        errors: Sequence[float],
        data_age: FloatArray,
    ) -> None:
        """:meth:`observe_values` when some measurements are old (module
        :mod:`lbsc_fmi.control.staleness`): a stale channel observes its target at the time it
        describes, if newer than its window's latest, and predicts for now with a widened
        band."""
        if self._dependence is None:
            self._dependence = channel_dependence(self.problem, self._y0)
        ages = channel_ages(self._dependence, data_age)
        for j, (gp, x) in enumerate(zip(self.gps, features, strict=True)):
            observed, age = float(errors[j]), ages[j]
            if not age > 0.0:
                self._learn(j, gp, x, observed)
                continue
            described = float(x[0]) - age  # the first feature is time
            seen = gp.X_[: gp.n_obs_, 0]
            if not len(seen) or described > float(seen.max()):
                past = [described, *(float(v) for v in x[1:])]
                self._learn(j, gp, past, observed)
            mu, latent = gp.predict(x)
            window, means = window_of(gp)
            widening = staleness_widening(window[:, 0].tolist(), means.tolist(), age)
            self.mu[j] = float(mu)
            self.sigma[j] = math.sqrt(latent * latent + gp.noise_variance_) + widening / self._band

    def _after_update(
        self, j: int, x: Sequence[float] | FloatArray, observed: float, flag: int
    ) -> None:
        """The rest of channel j's step after observe_all asked for a refit (``flag``, the
        RefitFlag bits) or when the channel is owed one: what :meth:`_learn` does after
        the update."""
        gp = self.gps[j]
        due = bool(flag & RefitFlag.SCHEDULE_DUE)
        if due or self.budget.owed(j):
            if due:  # observe_all left the window for the refit: factorized and predicted now
                gp.hold_refit()
            mu, latent = gp.predict(x)
            self._serve(j, gp, x, observed, mu, latent, due)
            return
        # FIRST_FULL and/or SURPRISE: observe_all already decided (and predicted)
        self.n_surprises += bool(flag & RefitFlag.SURPRISE)
        if self.budget.grant(j):
            gp.refit()
            mu, latent = gp.predict(x)
            self.mu[j], self.sigma[j] = float(mu), math.sqrt(latent * latent + gp.noise_variance_)

    def _learn(self, j: int, gp: Any, x: Sequence[float] | FloatArray, observed: float) -> None:
        """Channel j's step: observe, predict, and refit as the schedule, the first full window
        and a surprise ask, within the step's budget."""
        mu, latent = gp.update_predict(x, observed, hold=True)
        self._serve(j, gp, x, observed, mu, latent, gp.refit_due)

    def _serve(
        self,
        j: int,
        gp: Any,
        x: Sequence[float] | FloatArray,
        observed: float,
        mu: float,
        latent: float,
        due: bool,
    ) -> None:
        """After channel j's update: the scheduled (``due``) or owed refit if the budget
        grants it, then :meth:`_settle`."""
        if (due or self.budget.owed(j)) and self.budget.grant(j):
            gp.refit()
            mu, latent = gp.predict(x)
        self._settle(j, gp, x, observed, mu, latent)

    def _settle(
        self,
        j: int,
        gp: Any,
        x: Sequence[float] | FloatArray,
        observed: float,
        mu: float,
        latent: float,
    ) -> None:
        sigma = math.sqrt(latent * latent + gp.noise_variance_)
        first_full = gp.n_seen_ == gp.window  # fit the hyper-parameters to the first window
        surprised = (
            self.design.surprise_refit
            and abs(observed - mu) > self.design.c_delta * sigma
            and gp.n_obs_ >= 3
        )
        if first_full or surprised:
            self.n_surprises += surprised
            if self.budget.grant(j):
                gp.refit()
                mu, latent = gp.predict(x)
                sigma = math.sqrt(latent * latent + gp.noise_variance_)
        self.mu[j], self.sigma[j] = float(mu), sigma

    def mean(self, channel: int, step: int, features: FloatArray) -> FloatArray:
        """Batch GP mean of one channel (an ErrorModel for rollouts)."""
        return self.gps[channel].predict_batch(features)[0]


def propagated_noise(problem: ControlProblem, y0: FloatArray, noise: FloatArray) -> FloatArray:
    """Per learned channel, the variance that measurement noise (standard deviation
    ``noise[j]`` on measurement j, independent) adds to the channel's training target
    ``B^+ (x'_measured - f - g u)``: first order, by finite differences at ``y0``."""
    y0 = np.asarray(y0, dtype=float)
    u0 = np.zeros(len(problem.u_min))
    base = model_error(problem, problem.model(y0), y0, u0)
    variance = np.zeros(len(base))
    for j in np.nonzero(noise > 0)[0]:
        step = 1e-6 * max(1.0, abs(float(y0[j])))
        y = y0.copy()
        y[j] += step
        slope = (model_error(problem, problem.model(y), y, u0) - base) / step
        variance += (slope * noise[j]) ** 2
    return variance
