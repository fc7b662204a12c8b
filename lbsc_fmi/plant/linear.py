"""A model-exchange FMU as a python-control system, and its linearization from the FMU's own
directional derivatives.

:class:`FmuModel` is one model-exchange instance (FMI 2.0 or 3.0, fmpy's ``FMU2Model`` /
``FMU3Model``) with :class:`~lbsc_fmi.plant.fmu.FmuSlave`'s life cycle, named ports,
directional derivatives and its one status-checking path; instead of ``step`` it has the
model-exchange calls (set time, set continuous states, get derivatives).
:func:`fmu_system` wraps one in a :class:`control.NonlinearIOSystem` whose ``updfcn`` /
``outfcn`` set time, states and inputs and read the derivatives / outputs; its ``params`` are
the FMU's start values (changing them re-initializes the instance). :func:`fmu_linearize`
returns ``A, B, C, D`` at a point as a :class:`control.StateSpace` from
getDirectionalDerivative (no finite differences). Nothing here knows about problem bindings.
"""

from __future__ import annotations

import ctypes
import math
import weakref
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.errors import ConfigError, FmuError, FmuFileError, NonFiniteOutputError
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.plant.fmu_logging import fmi2_callbacks

__all__ = ["FmuEvaluator", "FmuModel", "as_vector", "evaluator_of", "fmu_linearize", "fmu_system"]

FloatArray = NDArray[np.float64]
_MAX_EVENT_ITERATIONS = 100


class FmuModel(FmuSlave):
    """One model-exchange instance of an FMU, in continuous-time mode after
    :meth:`initialize`. ``state_names`` are the continuous states in the FMU's order,
    ``derivative_names`` their derivatives (``der(x)``)."""

    def _instantiate(self, instance_name: str) -> None:
        md = self.file.model_description
        if md.modelExchange is None:
            raise FmuFileError(f"{self.file.path}: the FMU has no model-exchange interface")
        kwargs = {
            "guid": self.file.token,
            "unzipDirectory": self._unzipdir,
            "modelIdentifier": md.modelExchange.modelIdentifier,
            "instanceName": instance_name,
        }
        if self.file.fmi_version == "2.0":
            from fmpy.fmi2 import FMU2Model

            self._fmu = FMU2Model(**kwargs)
            self._callbacks = fmi2_callbacks(self._log)
            self._check(
                lambda: self._fmu.instantiate(callbacks=self._callbacks, loggingOn=False),
                "instantiate",
            )
            c = self._fmu.component
            get_real, set_real = self._fmu.fmi2GetReal, self._fmu.fmi2SetReal
            self._get_real = lambda refs, n, buf: get_real(c, refs, n, buf)
            self._set_real = lambda refs, n, buf: set_real(c, refs, n, buf)
            dd2 = self._fmu.fmi2GetDirectionalDerivative
            self._directional = lambda u, nu, k, nk, seed, out: dd2(c, u, nu, k, nk, seed, out)
            self._get_derivatives = self._fmu.getDerivatives
        else:
            from fmpy.fmi3 import FMU3Model

            self._fmu = FMU3Model(**kwargs)
            self._check(lambda: self._fmu.instantiate(logMessage=self._log_fmi3), "instantiate")
            c = self._fmu.component
            get64, set64 = self._fmu.fmi3GetFloat64, self._fmu.fmi3SetFloat64
            self._get_real = lambda refs, n, buf: get64(c, refs, n, buf, n)
            self._set_real = lambda refs, n, buf: set64(c, refs, n, buf, n)
            dd3 = self._fmu.fmi3GetDirectionalDerivative
            self._directional = lambda u, nu, k, nk, seed, out: dd3(
                c, u, nu, k, nk, seed, nk, out, nu
            )
            self._get_derivatives = self._fmu.getContinuousStateDerivatives
        self._do_step = self._no_step
        self._variables = {v.name: v for v in md.modelVariables}
        self.derivative_names = tuple(u.variable.name for u in md.derivatives)
        self.state_names = tuple(u.variable.derivative.name for u in md.derivatives)
        n = len(self.state_names)
        self._x = (ctypes.c_double * n)()
        self._dx = (ctypes.c_double * n)()
        self._dx_view: FloatArray = np.ctypeslib.as_array(self._dx)

    def _no_step(self, t: float, h: float) -> None:
        raise FmuError(f"{self.file.path.name}: a model-exchange instance has no doStep")

    def initialize(
        self, parameters: Mapping[str, float] | None = None, *, start_time: float = 0.0
    ) -> None:
        """Set parameters, initialize at ``start_time``, settle the (empty) event iteration
        and enter continuous-time mode."""
        super().initialize(parameters, start_time=start_time)
        update = self._fmu.updateDiscreteStates if self._is3 else self._fmu.newDiscreteStates
        for _ in range(_MAX_EVENT_ITERATIONS):
            if not self._check(update, "event iteration after initialization")[0]:
                break
        else:
            raise FmuError(f"{self.file.path.name}: the event iteration does not settle")
        self._check(self._fmu.enterContinuousTimeMode, "enterContinuousTimeMode")

    def set_time(self, t: float) -> None:
        self._check(lambda: self._fmu.setTime(t), f"setTime({t!r})")
        self.time = t

    def set_states(self, x: Sequence[float] | FloatArray) -> None:
        """Set the continuous states (in ``state_names`` order)."""
        n = len(self.state_names)
        self._x[:] = [float(v) for v in x]
        self._check(lambda: self._fmu.setContinuousStates(self._x, n), "setContinuousStates")

    def derivatives(self) -> FloatArray:
        """The state derivatives at the current time, states and inputs (a copy)."""
        n = len(self.state_names)
        self._check(lambda: self._get_derivatives(self._dx, n), "getDerivatives")
        if not np.isfinite(self._dx_view).all():
            raise NonFiniteOutputError(
                f"{self.file.path.name}: non-finite derivative at t={self.time:g} s"
            )
        return self._dx_view.copy()


def as_vector(
    values: Mapping[str, float] | Sequence[float] | FloatArray, names: Sequence[str], what: str
) -> FloatArray:
    """``values`` by name (exactly ``names``) or in ``names`` order, as a float vector."""
    if isinstance(values, Mapping):
        missing = [n for n in names if n not in values]
        unknown = [k for k in values if k not in names]
        if missing or unknown:
            raise ConfigError(
                f"{what}: expected values for {', '.join(names)}"
                + (f"; missing {', '.join(missing)}" if missing else "")
                + (f"; unknown {', '.join(map(str, unknown))}" if unknown else "")
            )
        vector = np.array([float(values[n]) for n in names])
    else:
        vector = np.asarray(values, dtype=np.float64).reshape(-1)
        if vector.shape != (len(names),):
            raise ConfigError(
                f"{what}: {len(names)} values expected ({', '.join(names)}), got {vector.size}"
            )
    if not all(math.isfinite(v) for v in vector):
        raise ConfigError(f"{what}: values must be finite, got {vector.tolist()}")
    return vector


class FmuEvaluator:
    """``(t, x, u, params)`` -> state derivatives or outputs of one model-exchange instance:
    the ``updfcn`` and ``outfcn`` of a python-control system. ``params`` are FMU start values;
    a different set re-initializes the instance before the evaluation."""

    def __init__(
        self,
        path: str | Path,
        inputs: Sequence[str],
        outputs: Sequence[str],
        parameters: Mapping[str, float],
    ) -> None:
        self.model = FmuModel(path, instance_name="linear")
        self._finalizer = weakref.finalize(self, self.model.close)
        self.states = self.model.state_names
        self.derivative_names = self.model.derivative_names
        self.input_names = tuple(inputs)
        self.output_names = tuple(outputs)
        self._inputs = self.model.inputs(self.input_names)
        self._outputs = self.model.outputs(self.output_names)
        self._params: Mapping[str, float] | None = None
        self._configure(parameters)

    def _configure(self, params: Mapping[str, float] | None) -> None:
        if params is None or params is self._params:
            return
        if self._params is not None and dict(params) == dict(self._params):
            self._params = params
            return
        if self.model.initialized:
            self.model.reset()
        self.model.initialize(dict(params))
        self._params = params

    def set_point(self, t: float, x: Any, u: Any, params: Mapping[str, float] | None) -> None:
        self._configure(params)
        self.model.set_time(float(t))
        self.model.set_states(np.asarray(x, dtype=np.float64).reshape(-1))
        if self.input_names:
            self._inputs.values[:] = np.asarray(u, dtype=np.float64).reshape(-1)
            self._inputs.write()

    def derivatives(self, t: float, x: Any, u: Any, params: Mapping[str, float]) -> FloatArray:
        self.set_point(t, x, u, params)
        return self.model.derivatives()

    def outputs(self, t: float, x: Any, u: Any, params: Mapping[str, float]) -> FloatArray:
        self.set_point(t, x, u, params)
        return self._outputs.read().copy()

    def close(self) -> None:
        self._finalizer()


def fmu_system(
    path: str | Path,
    *,
    inputs: Sequence[str],
    outputs: Sequence[str],
    parameters: Mapping[str, float],
    name: str | None = None,
) -> control.NonlinearIOSystem:
    """The FMU as a :class:`control.NonlinearIOSystem`: states = its continuous states,
    ``inputs`` and ``outputs`` = FMU variables by name, ``params`` = ``parameters`` (start
    values). ``updfcn`` returns the derivatives, ``outfcn`` the outputs, both evaluated by a
    model-exchange instance; ``system.updfcn.__self__`` is its :class:`FmuEvaluator`."""
    evaluator = FmuEvaluator(path, inputs, outputs, parameters)
    return control.nlsys(
        evaluator.derivatives,
        evaluator.outputs,
        inputs=list(evaluator.input_names),
        outputs=list(evaluator.output_names),
        states=list(evaluator.states),
        params=dict(parameters),
        name=name,
    )


def evaluator_of(system: control.NonlinearIOSystem) -> FmuEvaluator:
    evaluator = getattr(system.updfcn, "__self__", None)
    if not isinstance(evaluator, FmuEvaluator):
        raise ConfigError("fmu_linearize: the system was not made by fmu_system")
    return evaluator


def fmu_linearize(
    system: control.NonlinearIOSystem,
    x0: Mapping[str, float] | Sequence[float] | FloatArray,
    u0: Mapping[str, float] | Sequence[float] | FloatArray,
    *,
    t: float = 0.0,
    params: Mapping[str, float] | None = None,
    name: str | None = None,
) -> control.StateSpace:
    """``A, B, C, D`` of a system made by :func:`fmu_system` at states ``x0`` and inputs
    ``u0`` (by name or in order), from the FMU's directional derivatives: A = d der(x)/dx,
    B = d der(x)/du, C = dy/dx, D = dy/du, with the system's signal names."""
    ev = evaluator_of(system)
    x = as_vector(x0, ev.states, "x0")
    u = as_vector(u0, ev.input_names, "u0")
    merged = dict(system.params) | dict(params or {})
    ev.set_point(t, x, u, merged)
    n = len(ev.states)
    jac = ev.model.jacobian([*ev.derivative_names, *ev.output_names], [*ev.states, *ev.input_names])
    return control.ss(
        jac[:n, :n],
        jac[:n, n:],
        jac[n:, :n],
        jac[n:, n:],
        states=list(ev.states),
        inputs=list(ev.input_names),
        outputs=list(ev.output_names),
        name=name or f"{system.name}$linearized",
    )
