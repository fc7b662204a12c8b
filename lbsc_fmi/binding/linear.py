"""A problem's plant in python-control: the nonlinear I/O system, its linearization from the
FMU's directional derivatives, and operating points found with them.

Signals are FMU variable names: states = the FMU's continuous states (its order), inputs =
the binding's controlled inputs then its exogenous inputs, outputs = its measurements;
``params`` = the scenario's start values (``binding.start_values(scenario)``). The plant is
evaluated by a model-exchange instance of the problem's FMU
(:class:`~lbsc_fmi.plant.linear.FmuModel`)::

    sys = nonlinear_system(binding, scenario)              # control.NonlinearIOSystem
    x, u = operating_point(binding, scenario, x0, u0, free=("v", "F_w"))
    lin = linearize(binding, scenario, x, u)               # control.StateSpace, named
    control.input_output_response(sys, T, U, x0)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import control
import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import plant_fmu
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.plant.linear import as_vector, evaluator_of, fmu_linearize, fmu_system
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = [
    "OperatingPointError",
    "linearize",
    "nonlinear_system",
    "operating_point",
    "system_inputs",
]

Values = Mapping[str, float] | Sequence[float] | NDArray[np.float64]


class OperatingPointError(ConfigError):
    """No operating point: the Newton iteration did not reach the wanted derivatives."""


def system_inputs(binding: ProblemBinding) -> tuple[str, ...]:
    """The system's inputs: the controlled inputs, then the exogenous inputs."""
    return (*binding.input_names, *binding.exogenous_names)


def nonlinear_system(
    binding: ProblemBinding, scenario: ScenarioBase, fmi_version: int = 2
) -> control.NonlinearIOSystem:
    """The bound plant as a :class:`control.NonlinearIOSystem` named after the problem:
    ``updfcn(t, x, u, params)`` returns the FMU's state derivatives, ``outfcn`` its
    measurements, at time t, states x and inputs u (set on a model-exchange instance).
    ``params`` are the scenario's start values; other values re-initialize the FMU."""
    return fmu_system(
        plant_fmu(binding, fmi_version),
        inputs=system_inputs(binding),
        outputs=binding.measurement_names,
        parameters=binding.start_values(scenario),
        name=binding.name,
    )


def linearize(
    binding: ProblemBinding,
    scenario: ScenarioBase,
    x0: Values,
    u0: Values,
    fmi_version: int = 2,
    *,
    system: control.NonlinearIOSystem | None = None,
) -> control.StateSpace:
    """A, B, C, D at states ``x0`` and inputs ``u0`` (by name, or in the system's order) from
    the FMU's directional derivatives (no finite differences), with the system's signal
    names. ``system``: a :func:`nonlinear_system` of the same problem to reuse."""
    system = system if system is not None else nonlinear_system(binding, scenario, fmi_version)
    return fmu_linearize(system, x0, u0, params=binding.start_values(scenario))


def operating_point(
    binding: ProblemBinding,
    scenario: ScenarioBase,
    x0: Values,
    u0: Values,
    *,
    free: Sequence[str],
    steady: Mapping[str, float] | Sequence[str] | None = None,
    fmi_version: int = 2,
    system: control.NonlinearIOSystem | None = None,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> tuple[dict[str, float], dict[str, float]]:
    """States and inputs at which the derivatives of the ``steady`` states are zero (or the
    values a mapping gives; default: every state), solving for the ``free`` states and
    inputs from ``x0``, ``u0`` (the others stay). Gauss-Newton with the FMU's Jacobian;
    converged when every residual is below ``tol * (1 + |wanted|)``. A platoon, for
    instance, has no equilibrium in absolute positions (der(p) = v); hold only the speeds'
    derivatives. Raises :class:`OperatingPointError` when it does not converge (no
    equilibrium there, or one on another branch of a non-smooth model)."""
    system = system if system is not None else nonlinear_system(binding, scenario, fmi_version)
    ev = evaluator_of(system)
    states, inputs = list(ev.states), list(ev.input_names)
    x = as_vector(x0, states, "x0")
    u = as_vector(u0, inputs, "u0")
    wanted = _wanted(steady, states)
    unknown = [n for n in free if n not in states and n not in inputs]
    if unknown or not free:
        raise ConfigError(
            f"operating point: free must name states or inputs ({', '.join(states + inputs)})"
            + (f"; unknown {', '.join(unknown)}" if unknown else "")
        )
    rows = [ev.derivative_names[states.index(n)] for n in wanted]
    target = np.array(list(wanted.values()))
    params = binding.start_values(scenario)

    def residual() -> NDArray[np.float64]:
        dx = ev.derivatives(0.0, x, u, params)
        return np.asarray([dx[states.index(n)] for n in wanted]) - target

    for _ in range(max_iter):
        r = residual()
        if np.all(np.abs(r) <= tol * (1.0 + np.abs(target))):
            return dict(zip(states, x.tolist(), strict=True)), dict(
                zip(inputs, u.tolist(), strict=True)
            )
        jac = ev.model.jacobian(rows, list(free))
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        for name, delta in zip(free, step, strict=True):
            if name in states:
                x[states.index(name)] += delta
            else:
                u[inputs.index(name)] += delta
    raise OperatingPointError(
        f"operating point: no point with {', '.join(f'der({n}) = {v:g}' for n, v in wanted.items())}"
        f" found by varying {', '.join(free)} (residuals {residual().tolist()} after {max_iter}"
        " iterations)"
    )


def _wanted(
    steady: Mapping[str, float] | Sequence[str] | None, states: list[str]
) -> dict[str, float]:
    if steady is None:
        wanted = dict.fromkeys(states, 0.0)
    elif isinstance(steady, Mapping):
        wanted = {str(k): float(v) for k, v in steady.items()}
    else:
        wanted = dict.fromkeys(steady, 0.0)
    unknown = [n for n in wanted if n not in states]
    if unknown or not wanted:
        raise ConfigError(
            f"operating point: steady must name states ({', '.join(states)})"
            + (f"; unknown {', '.join(unknown)}" if unknown else "")
        )
    return wanted
