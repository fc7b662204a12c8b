"""Per-channel GP learners of the model error, shared by LBSC and GPAS."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.gp import SlidingWindowGP
from lbsc_fmi.control.problem import ControlProblem
from lbsc_fmi.scenario.model import GpDesign

__all__ = ["ChannelLearners"]

FloatArray = NDArray[np.float64]


class ChannelLearners:
    """One sliding-window GP per learned channel of a problem.

    Each channel's first feature is time and the others are velocities, so the initial length
    scales are (length_scale_time, length_scale_velocity, ...).
    """

    def __init__(self, problem: ControlProblem, design: GpDesign, y0: FloatArray) -> None:
        self.problem = problem
        self.design = design
        self.gps = []
        for features in problem.features(0.0, y0):
            k = len(features)
            scales = [design.length_scale_time] + [design.length_scale_velocity] * (k - 1)
            self.gps.append(
                SlidingWindowGP(
                    k,
                    window=design.window,
                    signal_variance=design.signal_variance,
                    length_scales=scales,
                    noise_variance=design.noise_variance,
                    refit_every=design.refit_every,
                    refit_max_iter=design.refit_max_iter,
                ).reset()
            )
        q = len(self.gps)
        self.mu = np.zeros(q)
        self.sigma = np.zeros(q)

    def observe_and_predict(self, t: float, y: FloatArray, u_applied: FloatArray) -> None:
        """Add the observation at (t, y) to every channel, then predict there (into mu, sigma)."""
        errors = self.problem.observed_error(y, u_applied)
        for j, (gp, x) in enumerate(zip(self.gps, self.problem.features(t, y), strict=True)):
            gp.update(x, float(errors[j]))
            self.mu[j], self.sigma[j] = gp.predict(x)

    def mean(self, channel: int, features: FloatArray) -> FloatArray:
        """Batch GP mean of one channel (the ErrorModel of rollouts)."""
        return self.gps[channel].predict_batch(features)[0]
