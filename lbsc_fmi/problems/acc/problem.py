"""Adaptive cruise control as a control problem (Ames, Grizzle, Tabuada, CDC 2014).

Controller state ``x = (p, v, z, v0)``: the car's position and speed, the distance to the lead
car and the lead car's speed (``v0 = v + z_dot``, from the radar's range rate). Believed
dynamics: ``p' = v``, ``v' = (u - F_r(v)) / m``, ``z' = v0 - v``, ``v0' = 0`` (the lead's speed
is held over each control period, as the plant's input is), with the nominal m and F_r the
scenario states. One learned channel, ``ego``: the model error of v' (features t, v). The
lead's acceleration ``v0'`` is not measured: it is a bounded disturbance ``|v0'| <= a_max``
(the setting ``lead_accel_max``) that every row is made robust against.
Barrier (relative degree 1): ``h = z - T_h v - (v0 - v)^2 / (2 c_d g)``; CLF ``V = (v - v_d)^2``;
input bounds ``[-c_d m g, c_a m g]`` of the nominal mass. Reference input a scenario may name:
``rolling_resistance``, the believed ``F_r(v)`` (CBF-CLF-Helper's ACC demo filters it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.affine import ControlAffineProblem
from lbsc_fmi.control.constraints import Barrier, ControlLyapunovFunction
from lbsc_fmi.control.kernel import StepKernel, compiled_kernel
from lbsc_fmi.problems.acc.plant import ACC_OUTPUTS
from lbsc_fmi.scenario.generic import GenericScenario

__all__ = ["AccProblem"]

FloatArray = NDArray[np.float64]
P, V, Z, V0 = range(4)
_I = {name: ACC_OUTPUTS.index(name) for name in ACC_OUTPUTS}
_Y_STATE = np.array([_I["p"], _I["v"], _I["z"]])
_KERNEL_IDX = tuple(_I[k] for k in ("p", "v", "z", "a", "z_dot"))


class AccProblem(ControlAffineProblem):
    input_names: tuple[str, ...] = ("F_w",)
    channel_names: tuple[str, ...] = ("ego",)

    def __init__(self, scenario: GenericScenario) -> None:
        s = scenario.settings
        self.mass = s["nominal_m"]
        self.drag = (s["nominal_f0"], s["nominal_f1"], s["nominal_f2"])
        g, c_a, c_d = s["g"], s["c_a"], s["c_d"]
        self.u_min = np.array([-c_d * self.mass * g])
        self.u_max = np.array([c_a * self.mass * g])
        self.H = np.array([[self.mass**-2]])
        self.error_basis = np.array([[0.0], [1.0], [0.0], [0.0]])
        # the lead car's acceleration: unmeasured, bounded (the envelope's bound)
        self.disturbance_basis = np.array([[0.0], [0.0], [0.0], [1.0]])
        self.disturbance_bound = np.array([s["lead_accel_max"]])
        t_h, brake, vd = s["time_headway"], c_d * g, s["desired_speed"]
        design = scenario.design
        # what the barrier and the CLF below hold (for the step kernel)
        self.time_headway, self.brake, self.desired_speed = t_h, brake, vd

        def h(x: FloatArray) -> FloatArray:
            closing = x[..., V0] - x[..., V]
            return x[..., Z] - t_h * x[..., V] - closing * closing / (2.0 * brake)

        def grad_h(x: FloatArray) -> FloatArray:
            closing = float(x[V0] - x[V])
            return np.array([0.0, -t_h + closing / brake, 1.0, -closing / brake])

        self.barriers = (Barrier("h", h, grad_h, relative_degree=1, alpha1=design.cbf_alpha1),)

        def clf_value(x: FloatArray) -> FloatArray:
            e = x[..., V] - vd
            return e * e  # not e ** 2: a NumPy scalar's ** calls libm's pow

        self.clf = ControlLyapunovFunction(
            "V",
            clf_value,
            lambda x: np.array([0.0, 2.0 * (x[V] - vd), 0.0, 0.0]),
            rate=design.clf_rate,
        )
        self._g = np.array([[0.0], [1.0 / self.mass], [0.0], [0.0]])
        # u_ref a scenario may name: CBF-CLF-Helper's demo filters the force that holds the
        # speed against the believed resistance, F_r(v)
        v_index = _I["v"]
        self.reference_inputs = {
            "rolling_resistance": lambda t, y: (float(self._resistance(y[v_index])),),
        }

    def state(self, y: FloatArray) -> FloatArray:
        x = np.empty((*np.shape(y)[:-1], 4))
        x[..., :3] = y[..., _Y_STATE]
        x[..., V0] = y[..., _I["v"]] + y[..., _I["z_dot"]]
        return x

    def _resistance(self, v: FloatArray) -> FloatArray:
        f0, f1, f2 = self.drag
        return f0 + f1 * v + f2 * v * v

    def f(self, x: FloatArray) -> FloatArray:
        v = x[..., V]
        out = np.zeros_like(x)
        out[..., P] = v
        out[..., V] = -self._resistance(v) / self.mass
        out[..., Z] = x[..., V0] - v
        return out

    def g(self, x: FloatArray) -> FloatArray:
        return np.broadcast_to(self._g, (*np.shape(x)[:-1], 4, 1))

    def f_jacobian(self, x: FloatArray) -> FloatArray:
        _, f1, f2 = self.drag
        jac = np.zeros((4, 4))
        jac[P, V] = 1.0
        jac[V, V] = -(f1 + 2.0 * f2 * float(x[V])) / self.mass
        jac[Z, V], jac[Z, V0] = -1.0, 1.0
        return jac

    def state_features(self, t: FloatArray, x: FloatArray) -> list[FloatArray]:
        return [np.stack([t, x[..., V]], axis=-1)]

    def measured_derivative(self, y: FloatArray) -> FloatArray:
        return np.array([y[_I["v"]], y[_I["a"]], y[_I["z_dot"]], 0.0])

    def measured_derivative_batch(self, Y: FloatArray) -> FloatArray:
        out = np.zeros((len(Y), 4))
        out[:, :3] = Y[:, [_I["v"], _I["a"], _I["z_dot"]]]
        return out

    def step_kernel(
        self, c_delta: float, margins: Sequence[float], smoothing: float
    ) -> StepKernel | None:
        """The compiled per-step model, learning data and rows (h, V) of this problem
        (:mod:`lbsc_fmi.problems.acc._ckernel`), or None when it is not built or for a
        subclass (the C code knows this class's model only)."""
        assert self.disturbance_bound is not None
        return compiled_kernel(
            self,
            AccProblem,
            "lbsc_fmi.problems.acc._ckernel",
            "AccKernel",
            c_delta,
            margins,
            smoothing,
            mass=self.mass,
            drag=self.drag,
            time_headway=self.time_headway,
            brake=self.brake,
            desired_speed=self.desired_speed,
            alpha1=self.barriers[0].alpha1,
            clf_rate=self.clf.rate,
            lead_accel_max=float(self.disturbance_bound[0]),
            error_map=self.error_map[0].tolist(),
            indices=_KERNEL_IDX,
            n_outputs=len(ACC_OUTPUTS),
        )
