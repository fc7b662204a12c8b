"""The connected-cruise-control benchmark as a control problem (paper Sec. V; SPEC readings).

Controller state ``x = (p3, v3, p4, v4)``; car 2's measured position and velocity enter car 3's
believed dynamics as known signals. Learned channels: ``car4`` (model error of v4') and
``car3`` (model error of v3'), as in the paper's Fig. 3. Barriers (SPEC reading 2, relative
degree 2 by reading 3): ``h1 = (p3 - p4 - l) - headway_min``, ``h2 = headway_max - (p3 - p4 - l)``.
CLF: ``V = 1/2 (v4 - v_d)^2``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.constraints import AffineModel, Barrier, ControlLyapunovFunction
from lbsc_fmi.control.problem import ErrorModel
from lbsc_fmi.plant.parameters import OUTPUTS
from lbsc_fmi.scenario.model import Scenario

__all__ = ["CccProblem"]

FloatArray = NDArray[np.float64]

_I = {name: OUTPUTS.index(name) for name in OUTPUTS}
_STATE_IDX = np.array([_I["p3"], _I["v3"], _I["p4"], _I["v4"]])
P3, V3, P4, V4 = range(4)


class CccProblem:
    """Car 4's view of the five-car platoon, built from a scenario's nominal model and design."""

    input_names = ("u4",)
    channel_names = ("car4", "car3")

    def __init__(self, scenario: Scenario) -> None:
        plant, nominal, design = scenario.plant, scenario.nominal, scenario.design
        self.scenario = scenario
        self.mass = plant.M
        self.u_min = np.array([plant.u_min])
        self.u_max = np.array([plant.u_max])
        self.H = np.array([[plant.M**-2]])
        self.desired_velocity = design.desired_velocity
        # What car 4 believes (paper Sec. V-A): mass, gravity, force bounds and the shape of the
        # optimal-velocity law are known; resistances and the human gains are wrong.
        self._rolling = nominal.f_roll * plant.g
        self._drag = (nominal.f0 / plant.M, nominal.f1 / plant.M, nominal.f2 / plant.M)
        self._kb = nominal.k_b / plant.M
        self._kp = nominal.k_p / plant.M
        self._acc_bounds = (plant.u_min / plant.M, plant.u_max / plant.M)
        self._ov = (plant.B_st, plant.B_go, plant.v_max, plant.ov_slope, plant.car_length)

        length = plant.car_length
        lo, hi = scenario.safety.headway_min, scenario.safety.headway_max
        up, down = np.array([1.0, 0.0, -1.0, 0.0]), np.array([-1.0, 0.0, 1.0, 0.0])
        gains = {"relative_degree": 2, "alpha1": design.cbf_alpha1, "alpha2": design.cbf_alpha2}
        self.barriers = (
            Barrier("h1", lambda x: x[..., P3] - x[..., P4] - length - lo, lambda x: up, **gains),
            Barrier("h2", lambda x: hi - (x[..., P3] - x[..., P4] - length), lambda x: down, **gains),
        )
        vd = design.desired_velocity
        self.clf = ControlLyapunovFunction(
            "V",
            lambda x: 0.5 * (x[..., V4] - vd) ** 2,
            lambda x: np.array([0.0, 0.0, 0.0, x[V4] - vd]),
            rate=design.clf_rate,
        )
        self._B = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]])
        self._g = np.array([[0.0], [0.0], [0.0], [1.0 / plant.M]])

    # -- believed dynamics, array-polymorphic (scalars for control, batches for rollouts) ----

    def _resistance(self, v: Any) -> Any:
        c0, c1, c2 = self._drag
        return self._rolling + c0 + c1 * v + c2 * v * v

    def _human_acceleration(self, p_front: Any, v_front: Any, p: Any, v: Any) -> Any:
        b_st, b_go, v_max, slope, length = self._ov
        gap = p_front - p - length
        v_opt = np.where(gap <= b_st, 0.0, np.where(gap >= b_go, v_max, slope * (gap - b_st)))
        acc = np.clip(self._kb * (v_opt - v) + self._kp * (v_front - v), *self._acc_bounds)
        return acc - self._resistance(v)

    # -- ControlProblem ---------------------------------------------------------------------

    def state(self, y: FloatArray) -> FloatArray:
        return y[_STATE_IDX]

    def model(self, y: FloatArray) -> AffineModel:
        v3, v4 = float(y[_I["v3"]]), float(y[_I["v4"]])
        a3 = float(self._human_acceleration(y[_I["p2"]], y[_I["v2"]], y[_I["p3"]], v3))
        c0, c1, c2 = self._drag
        f = np.array([v3, a3, v4, -self._resistance(v4)])
        jac = np.zeros((4, 4))
        jac[P3, V3] = 1.0
        jac[P4, V4] = 1.0
        jac[V3] = self._human_jacobian(y)
        jac[V4, V4] = -(c1 + 2.0 * c2 * v4)
        return AffineModel(f=f, g=self._g, B=self._B, f_jacobian=jac)

    def _human_jacobian(self, y: FloatArray) -> FloatArray:
        """d(a3_nominal)/d(p3, v3, p4, v4), away from the law's kinks."""
        b_st, b_go, v_max, slope, length = self._ov
        p2, v2, p3, v3 = (float(y[_I[k]]) for k in ("p2", "v2", "p3", "v3"))
        gap = p2 - p3 - length
        in_ramp = b_st < gap < b_go
        v_opt = 0.0 if gap <= b_st else (v_max if gap >= b_go else slope * (gap - b_st))
        raw = self._kb * (v_opt - v3) + self._kp * (v2 - v3)
        saturated = not (self._acc_bounds[0] < raw < self._acc_bounds[1])
        _, c1, c2 = self._drag
        d_p3 = 0.0 if saturated or not in_ramp else -self._kb * slope
        d_v3 = (0.0 if saturated else -(self._kb + self._kp)) - (c1 + 2.0 * c2 * v3)
        return np.array([d_p3, d_v3, 0.0, 0.0])

    def features(self, t: float, y: FloatArray) -> list[FloatArray]:
        v2, v3, v4 = y[_I["v2"]], y[_I["v3"]], y[_I["v4"]]
        return [np.array([t, v4]), np.array([t, v3, v2 - v3])]

    def observed_error(self, y: FloatArray, u_applied: FloatArray) -> FloatArray:
        a4_nominal = u_applied[0] / self.mass - self._resistance(y[_I["v4"]])
        a3_nominal = self._human_acceleration(y[_I["p2"]], y[_I["v2"]], y[_I["p3"]], y[_I["v3"]])
        return np.array([y[_I["a4"]] - a4_nominal, y[_I["a3"]] - a3_nominal])

    def rollout(
        self, t: float, y: FloatArray, controls: FloatArray, dt: float, error_model: ErrorModel | None
    ) -> FloatArray:
        """Semi-implicit Euler on the nominal model (+ the learned mean); car 2 keeps its speed."""
        n, steps, _ = controls.shape
        out = np.empty((n, steps + 1, 4))
        p2, v2 = float(y[_I["p2"]]), float(y[_I["v2"]])
        x = np.broadcast_to(self.state(y), (n, 4)).copy()
        out[:, 0] = x
        for k in range(steps):
            tk = t + k * dt
            a3 = self._human_acceleration(p2 + v2 * k * dt, v2, x[:, P3], x[:, V3])
            a4 = controls[:, k, 0] / self.mass - self._resistance(x[:, V4])
            if error_model is not None:
                times = np.full(n, tk)
                a4 = a4 + error_model(0, np.column_stack([times, x[:, V4]]))
                a3 = a3 + error_model(1, np.column_stack([times, x[:, V3], v2 - x[:, V3]]))
            x[:, V3] += a3 * dt
            x[:, V4] += a4 * dt
            x[:, P3] += x[:, V3] * dt
            x[:, P4] += x[:, V4] * dt
            out[:, k + 1] = x
        return out
