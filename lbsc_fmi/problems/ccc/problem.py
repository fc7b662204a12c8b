"""The connected-cruise-control benchmark as a control problem (paper Sec. V; SPEC readings).

Controller state ``x = (p3, v3, p4, v4)``; car 2's measured position and velocity enter car 3's
believed dynamics as known signals. Learned channels: ``car4`` (model error of v4') and
``car3`` (model error of v3'), as in the paper's Fig. 3. Barriers (SPEC reading 2, relative
degree 2 by reading 3): ``h1 = (p3 - p4 - l) - headway_min``, ``h2 = headway_max - (p3 - p4 - l)``.
CLF: ``V = 1/2 (v4 - v_d)^2``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.constraints import (
    AffineModel,
    Barrier,
    ControlLyapunovFunction,
    StateFunction,
)
from lbsc_fmi.control.kernel import StepKernel, compiled_kernel
from lbsc_fmi.control.problem import ErrorModel
from lbsc_fmi.numerics import matmul
from lbsc_fmi.problems.ccc.plant import OUTPUTS
from lbsc_fmi.problems.ccc.scenario import CccScenario

__all__ = ["CccProblem"]

FloatArray = NDArray[np.float64]

_I = {name: OUTPUTS.index(name) for name in OUTPUTS}
_STATE_IDX = np.array([_I["p3"], _I["v3"], _I["p4"], _I["v4"]])
_DERIVATIVE_IDX = np.array([_I["v3"], _I["a3"], _I["v4"], _I["a4"]])  # measured x'
_MODEL_IDX = tuple(_I[k] for k in ("p2", "v2", "p3", "v3", "v4"))
_KERNEL_IDX = tuple(_I[k] for k in ("p2", "v2", "p3", "v3", "p4", "v4", "a3", "a4"))
P3, V3, P4, V4 = range(4)


class CccProblem:
    """Car 4's view of the five-car platoon, built from a scenario's nominal model and design."""

    input_names: tuple[str, ...] = ("u4",)
    channel_names: tuple[str, ...] = ("car4", "car3")

    def __init__(self, scenario: CccScenario) -> None:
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
        a1, a2 = design.cbf_alpha1, design.cbf_alpha2
        self._headway = (lo, hi)  # what the barriers below hold (for the step kernel)

        def headway_barrier(name: str, h: StateFunction, gradient: FloatArray) -> Barrier:
            return Barrier(name, h, lambda x: gradient, relative_degree=2, alpha1=a1, alpha2=a2)

        self.barriers: tuple[Barrier, ...] = (
            headway_barrier("h1", lambda x: x[..., P3] - x[..., P4] - length - lo, up),
            headway_barrier("h2", lambda x: hi - (x[..., P3] - x[..., P4] - length), down),
        )
        vd = design.desired_velocity

        def clf_value(x: FloatArray) -> FloatArray:
            e = x[..., V4] - vd
            return 0.5 * (e * e)  # e * e, not e ** 2: a NumPy scalar's ** calls libm's pow

        self.clf = ControlLyapunovFunction(
            "V",
            clf_value,
            lambda x: np.array([0.0, 0.0, 0.0, x[V4] - vd]),
            rate=design.clf_rate,
        )
        self._B = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]])
        self.error_map = self._B.T.copy()
        self._g = np.array([[0.0], [0.0], [0.0], [1.0 / plant.M]])
        self._fgB = np.column_stack([np.zeros(4), self._g, self._B])
        # the sensors' noise levels (their datasheet), per measurement, for a noise-aware GP
        noise = {"p": scenario.sensors.position_noise, "v": scenario.sensors.velocity_noise}
        noise["a"] = scenario.sensors.acceleration_noise
        self.measurement_noise = np.array(
            [noise[n[0]] if n[0] in noise and n[1:].isdigit() else 0.0 for n in OUTPUTS]
        )
        self._jacobian = np.zeros((4, 4))
        self._jacobian[P3, V3] = 1.0
        self._jacobian[P4, V4] = 1.0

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
        return y[..., _STATE_IDX]

    def model(self, y: FloatArray) -> AffineModel:
        # Scalar arithmetic on Python floats: this runs every control step, where NumPy's
        # per-call overhead on 0-d values would dominate. _human_acceleration is the same law
        # for batches (rollouts); tests/test_control.py checks that the two agree.
        p2, v2, p3, v3, v4 = (y[k] for k in _MODEL_IDX)
        b_st, b_go, v_max, slope, length = self._ov
        lo, hi = self._acc_bounds
        c0, c1, c2 = self._drag
        gap = p2 - p3 - length
        in_ramp = b_st < gap < b_go
        v_opt = slope * (gap - b_st) if in_ramp else (0.0 if gap <= b_st else v_max)
        raw = self._kb * (v_opt - v3) + self._kp * (v2 - v3)
        saturated = not lo < raw < hi
        a3 = min(max(raw, lo), hi) - (self._rolling + c0 + c1 * v3 + c2 * v3 * v3)
        fgB = self._fgB.copy()
        fgB[:, 0] = (v3, a3, v4, -(self._rolling + c0 + c1 * v4 + c2 * v4 * v4))
        jac = self._jacobian.copy()
        jac[V3, P3] = 0.0 if saturated or not in_ramp else -self._kb * slope
        jac[V3, V3] = (0.0 if saturated else -(self._kb + self._kp)) - (c1 + 2.0 * c2 * v3)
        jac[V4, V4] = -(c1 + 2.0 * c2 * v4)
        return AffineModel(fgB, 1, jac)

    def measured_derivative(self, y: FloatArray) -> FloatArray:
        return y[_DERIVATIVE_IDX]

    def model_error_batch(self, Y: FloatArray, U: FloatArray) -> FloatArray:
        """``model_error`` of every row of Y (n, n_y) against U (n, 1), vectorized: the
        batch law of :meth:`_human_acceleration` (the same arithmetic as :meth:`model`)."""
        p2, v2, p3, v3, v4 = (Y[:, k] for k in _MODEL_IDX)
        f = np.column_stack(
            [v3, self._human_acceleration(p2, v2, p3, v3), v4, -self._resistance(v4)]
        )
        residual = Y[:, _DERIVATIVE_IDX] - f - matmul(U, self._g.T)
        errors: FloatArray = matmul(residual, self.error_map.T)
        return errors

    def step_kernel(
        self, c_delta: float, margins: Sequence[float], smoothing: float
    ) -> StepKernel | None:
        """The compiled per-step model, learning data and rows (h1, h2, V) of this problem
        (:mod:`lbsc_fmi.problems.ccc._ckernel`), or None when it is not built or for a
        subclass (the C code knows this class's model only)."""
        b_st, b_go, v_max, slope, length = self._ov
        return compiled_kernel(
            self,
            CccProblem,
            "lbsc_fmi.problems.ccc._ckernel",
            "CccKernel",
            c_delta,
            margins,
            smoothing,
            mass=self.mass,
            rolling=self._rolling,
            drag=self._drag,
            k_b=self._kb,
            k_p=self._kp,
            acc_bounds=self._acc_bounds,
            optimal_velocity=(b_st, b_go, v_max, slope, length),
            headway_min=self._headway[0],
            headway_max=self._headway[1],
            alpha1=self.barriers[0].alpha1,
            alpha2=self.barriers[0].alpha2,
            desired_velocity=self.desired_velocity,
            clf_rate=self.clf.rate,
            indices=_KERNEL_IDX,
            n_outputs=len(OUTPUTS),
        )

    def features(self, t: float, y: FloatArray) -> list[FloatArray]:
        v2, v3, v4 = y[_I["v2"]], y[_I["v3"]], y[_I["v4"]]
        return [np.array([t, v4]), np.array([t, v3, v2 - v3])]

    def rollout(
        self,
        t: float,
        y: FloatArray,
        controls: FloatArray,
        dt: float,
        error_model: ErrorModel | None,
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
                a4 = a4 + error_model(0, k, np.column_stack([times, x[:, V4]]))
                a3 = a3 + error_model(1, k, np.column_stack([times, x[:, V3], v2 - x[:, V3]]))
            x[:, V3] += a3 * dt
            x[:, V4] += a4 * dt
            x[:, P3] += x[:, V3] * dt
            x[:, P4] += x[:, V4] * dt
            out[:, k + 1] = x
        return out
