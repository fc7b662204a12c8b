"""The reference input u_ref per control step, from the scenario's ``reference_input``
(:mod:`lbsc_fmi.scenario.reference`): a function the problem declares, a scenario signal, or
a nominal controller FMU stepped beside the plant.

The nominal FMU is a co-simulation slave of its own. Its parameters and its inputs (set from
the measurements at t_0) are set before initialization; then per control step k, with the
measurements y_k:

* ``gauss-seidel``: set its inputs to y_k, read its outputs (u_ref_k; an FMU with direct
  feedthrough computes them from y_k, one that updates its outputs only in doStep gives the
  value of its last step), step it over ``[t_k, t_k + h)``;
* ``jacobi``: read its outputs first, then set y_k and step: the value exchange of an engine
  that steps every FMU in parallel (libcosim), so u_ref_k is what the nominal FMU made of
  y_{k-1} (at k = 0: of y_0, set before initialization);
* ``zero_first_inputs`` (the native master emulating FMPy's SSP runner, whose connectors
  all start at 0 and carry nothing before the first step): u_ref_0 = 0, the nominal's inputs
  are 0 over its first step, so u_ref_1 is its command for zero measurements; then Jacobi.

An FMI error of the nominal FMU ends the run like the plant's does
(:class:`~lbsc_fmi.errors.FmuError`, its message naming the nominal FMU).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.errors import ConfigError, FmuError
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.reference import ReferenceInput
from lbsc_fmi.scenario.signals import communication_times

__all__ = [
    "NominalFmu",
    "ReferenceSource",
    "declared_references",
    "reference_problems",
    "reference_source",
]

FloatArray = NDArray[np.float64]
#: A reference input a problem declares: ``u_ref(t, y) -> (m,)`` from the measurements.
ReferenceFunction = Callable[[float, FloatArray], Any]


class ReferenceSource(Protocol):
    """u_ref per control step of one episode."""

    def at(self, k: int, t: float, y: FloatArray) -> FloatArray:
        """u_ref for step k at time t with the measurements y (shape (m,))."""
        ...

    def close(self) -> None: ...


def declared_references(problem: Any) -> Mapping[str, ReferenceFunction]:
    """The reference inputs a control problem declares (its ``reference_inputs`` mapping of
    name -> ``u_ref(t, y)``; none if it has no such attribute)."""
    declared: Mapping[str, ReferenceFunction] = getattr(problem, "reference_inputs", None) or {}
    return declared


def reference_problems(
    spec: ReferenceInput,
    *,
    problem: Any,
    input_names: Sequence[str],
    measurement_names: Sequence[str],
) -> list[str]:
    """What is wrong with ``spec`` for a problem with these names (empty: nothing); the
    nominal FMU's own variables are checked when it is opened."""
    out: list[str] = []
    where = "reference_input"
    if spec.kind == "problem":
        declared = declared_references(problem)
        if spec.name not in declared:
            out.append(
                f"{where}.name: {spec.name!r} is not a reference input of this problem "
                f"(it declares {sorted(declared) or 'none'})"
            )
    if spec.kind == "signal":
        for name in spec.signals:
            if name not in input_names:
                out.append(f"{where}.signals.{name}: not a controlled input ({list(input_names)})")
        for name in input_names:
            if name not in spec.signals:
                out.append(f"{where}.signals.{name}: required (a signal per controlled input)")
    if spec.kind == "fmu":
        for fmu_input, measured in spec.inputs.items():
            if measured not in measurement_names:
                out.append(
                    f"{where}.inputs.{fmu_input}: {measured!r} is not a measurement "
                    f"({list(measurement_names)})"
                )
        for name in spec.outputs:
            if name not in input_names:
                out.append(f"{where}.outputs.{name}: not a controlled input ({list(input_names)})")
        for name in input_names:
            if name not in spec.outputs:
                out.append(f"{where}.outputs.{name}: required (the FMU output for this input)")
        if spec.path is not None and not Path(spec.path).is_file():
            out.append(f"{where}.path: {spec.path} does not exist")
    return out


class _Function:
    def __init__(self, function: ReferenceFunction, m: int, name: str) -> None:
        self._function, self._m, self._name = function, m, name

    def at(self, k: int, t: float, y: FloatArray) -> FloatArray:
        u_ref = np.asarray(self._function(t, y), dtype=np.float64).reshape(-1)
        if u_ref.shape != (self._m,):
            raise ConfigError(
                f"reference_input.name: {self._name!r} gave {u_ref.size} values, "
                f"the problem has {self._m} inputs"
            )
        return u_ref

    def close(self) -> None:
        pass


class _Table:
    def __init__(self, values: FloatArray) -> None:
        self._values = values  # (n_steps, m)

    def at(self, k: int, t: float, y: FloatArray) -> FloatArray:
        row: FloatArray = self._values[k]
        return row

    def close(self) -> None:
        pass


class NominalFmu:
    """The user's own controller as an FMU whose outputs are u_ref (module docstring)."""

    def __init__(
        self,
        spec: ReferenceInput,
        input_names: Sequence[str],
        measurement_names: Sequence[str],
        period: float,
        jacobi: bool,
        zero_first_inputs: bool = False,
    ) -> None:
        assert spec.path is not None
        try:
            self._slave = FmuSlave(spec.path, instance_name="nominal")
        except (FmuError, ConfigError) as exc:
            raise ConfigError(f"reference_input.path: {exc}") from None
        try:
            index = {name: j for j, name in enumerate(measurement_names)}
            self._wired = np.array([index[m] for m in spec.inputs.values()], dtype=np.intp)
            self._parameters = dict(spec.parameters)
            self._in_names = list(spec.inputs)
            self._in = self._slave.inputs(self._in_names) if spec.inputs else None
            self._out = self._slave.outputs([spec.outputs[name] for name in input_names])
        except BaseException:
            self._slave.close()
            raise
        self._period, self._jacobi = period, jacobi or zero_first_inputs
        self._zero_first = zero_first_inputs
        self._started = False

    def _start(self, y: FloatArray) -> None:
        measured = np.zeros(len(self._wired)) if self._zero_first else y[self._wired]
        wired = dict(zip(self._in_names, measured.tolist(), strict=True))
        self._slave.initialize({**self._parameters, **wired})
        self._started = True

    def at(self, k: int, t: float, y: FloatArray) -> FloatArray:
        if not self._started:
            self._start(y)
        elif not self._jacobi:
            self._set_inputs(y)
        u_ref = self._out.read().copy()
        if self._zero_first and k == 0:
            u_ref[:] = 0.0  # the controller's input start value: nothing has arrived yet
        if self._jacobi and k > 0:
            self._set_inputs(y)
        self._slave.step(self._period)
        return u_ref

    def _set_inputs(self, y: FloatArray) -> None:
        if self._in is not None:
            self._in.values[:] = y[self._wired]
            self._in.write()

    def close(self) -> None:
        self._slave.close()


def reference_source(
    scenario: ScenarioBase,
    problem: Any,
    measurement_names: Sequence[str],
    *,
    zero_first_inputs: bool = False,
) -> ReferenceSource | None:
    """The episode's u_ref source, or None when the scenario has no reference input
    (u_ref = 0); ``zero_first_inputs``: the native master emulates FMPy's SSP runner (see the
    module docstring). ConfigError naming the key for a reference the problem does not
    have."""
    spec = scenario.reference_input
    if spec is None or not spec.active:
        return None
    input_names = tuple(problem.input_names)
    found = reference_problems(
        spec, problem=problem, input_names=input_names, measurement_names=measurement_names
    )
    if found:
        raise ConfigError("; ".join(found))
    if spec.kind == "problem":
        assert spec.name is not None
        return _Function(declared_references(problem)[spec.name], len(input_names), spec.name)
    if spec.kind == "signal":
        time = communication_times(scenario.n_steps, scenario.control_period)[:-1]
        values = np.column_stack([spec.signals[name].sample(time) for name in input_names])
        return _Table(np.ascontiguousarray(values, dtype=np.float64))
    return NominalFmu(
        spec,
        input_names,
        measurement_names,
        scenario.control_period,
        scenario.coupling == "jacobi",
        zero_first_inputs,
    )
