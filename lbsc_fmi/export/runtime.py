"""The controller inside an exported FMU: one decision per control period, FMI-independent.

Timing (what an importer sees):

* **Initialization mode.** The decision for t_0 is computed from the measurements the FMU
  has been given (their start values are the plant's initial outputs for the exported
  scenario), so the plant's first step never runs with u = 0. An importer that iterates
  initial values (libcosim runs N passes) changes the inputs during initialization, and
  some of them (accelerations, wheel forces) depend on the controller's own output and on
  the other FMUs' initial outputs: an algebraic loop that N passes do not resolve. The
  decision is therefore taken at the first output read (or at exit) from the inputs then in
  effect, and retaken, from scratch (a fresh controller, no learned state), only when a
  measurement that the plant computes from its state alone changes (positions,
  velocities: no dependency on any plant input in the plant's ModelStructure, read at
  export), i.e. when the engine presents another initial state than the exported
  scenario's, or when a reference input changes (below): the nominal controller's command
  for the initial state reaches the controller an iteration after that state reaches the
  nominal controller.
* **Reference input** u_ref (the QP's cost centre, the scenario's ``[reference_input]``):
  kinds ``problem`` and ``signal`` are computed inside the FMU, as the native master does
  (:func:`lbsc_fmi.binding.reference.reference_source`, from the measurements in effect; a
  signal holds its last value after the exported scenario's end). For kind ``fmu`` the
  nominal controller is another FMU: the controller has one Real input
  ``reference_<input>`` per controlled input (start 0.0), wired to the nominal FMU's output,
  and each decision takes the values in effect as u_ref. (Not ``u_ref_<input>``: that is the
  name of the diagnostic output that reports the u_ref a decision used, as the record does.)
  A nominal controller that reads a measurement depending on the controller's own output
  (an acceleration) closes an algebraic loop in initialization that the engine's passes do
  not resolve; the decision is then from the last values in effect.
* **Steps.** The controller samples at t_k = t_start + k T (T the scenario's control period).
  ``do_step(t, h)`` decides from the current inputs when t is a sample instant not decided
  yet, and holds its outputs otherwise; an importer may step with any h <= T that divides
  the sampling grid. The outputs after ``do_step(t_k, h)`` are the decision taken at t_k: in
  a Gauss-Seidel master (controller stepped before the plant) the plant runs [t_k, t_k+1)
  with it; in a Jacobi master (libcosim) with the decision of t_{k-1}.
"""

from __future__ import annotations

import functools
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi._blas import one_blas_thread
from lbsc_fmi.control.base import Decision
from lbsc_fmi.errors import ConfigError, LbscError
from lbsc_fmi.export.config import (
    CONFIG_FILE,
    ControllerExport,
    DesignParameter,
    apply_design,
    design_parameters,
)
from lbsc_fmi.export.glue import Port
from lbsc_fmi.export.interface import JACOBI_PARAMETER, controller_variables
from lbsc_fmi.record.columns import Layout, ProblemNames, values_at
from lbsc_fmi.record.schema import diagnostics_layout

if TYPE_CHECKING:
    from lbsc_fmi.binding.reference import ReferenceSource

__all__ = [
    "JACOBI_PARAMETER",
    "REFERENCE_INPUT",
    "ControllerRuntime",
    "StepSizeError",
    "controller_ports",
    "diagnostic_names",
    "diagnostics",
    "reference_input_names",
]

#: The controller FMU's input carrying the reference input of one controlled input (for a
#: scenario whose reference input is a nominal controller FMU).
REFERENCE_INPUT = "reference_{}"


def reference_input_names(inputs: tuple[str, ...]) -> tuple[str, ...]:
    """The controller FMU's reference inputs, one per controlled input, in input order."""
    return tuple(REFERENCE_INPUT.format(name) for name in inputs)


FloatArray = NDArray[np.float64]


class StepSizeError(LbscError, ValueError):
    """The importer steps the controller with a step it cannot sample at."""


class ControllerRuntime:
    """Reads the export's configuration from ``resources`` and runs its controller."""

    def __init__(self, resources: str | Path) -> None:
        from lbsc_fmi.binding.registry import load_problem

        self.resources = Path(resources)
        self.config = ControllerExport.read(self.resources / CONFIG_FILE)
        ref = self.config.problem
        if ref.startswith("file:"):
            ref = str(self.resources / ref.removeprefix("file:"))
        # one BLAS thread, as in the native master (lbsc_fmi._blas: every BLAS library of
        # the host process, whatever it imported first)
        one_blas_thread()
        self.binding = load_problem(ref)
        self.base_scenario = self.binding.scenario_from_dict(self.config.scenario, "export")
        self.parameters: tuple[DesignParameter, ...] = design_parameters(self.base_scenario.design)
        self.design_values: dict[str, Any] = {p.name: p.value for p in self.parameters}
        self.jacobi = self.base_scenario.coupling == "jacobi"
        problem = self.binding.control_problem(self.base_scenario)
        self.layout: Layout = diagnostics_layout(ProblemNames.of(self.binding, problem))
        if self.layout.names != self.config.diagnostics:
            raise ConfigError(
                f"{CONFIG_FILE}: the FMU outputs the diagnostics {list(self.config.diagnostics)}, "
                f"this lbsc-fmi computes {list(self.layout.names)}"
            )
        self.y = np.array(self.config.initial_outputs, dtype=float)
        # kind fmu: the reference inputs' values (in place: the ports hold this array)
        self.u_ref = np.zeros(len(self.config.reference_inputs))
        self._reference: ReferenceSource | None = None  # kinds problem, signal
        self._reference_steps = self.base_scenario.n_steps
        self._initial_ref: FloatArray | None = None
        n_out = len(self.config.inputs) + len(self.config.diagnostics)
        self.outputs = np.zeros(n_out)
        self.outputs[len(self.config.inputs) :] = math.nan
        self.start_time = 0.0
        self._controller: Any = None
        self._period = self.config.control_period
        self._decided_step = -1
        self._initial_y: FloatArray | None = None
        self._initializing = False
        states = set(self.config.state_outputs)
        self._watched = np.array([not states or m in states for m in self.config.measurements])

    def ports(self) -> list[Port]:
        return controller_ports(self)

    # -- life cycle --------------------------------------------------------------------------

    def setup(self, start_time: float) -> None:
        self.start_time = float(start_time)

    def enter_initialization(self) -> None:
        self._initializing = True
        self._initial_y = None
        self._decided_step = -1

    def exit_initialization(self) -> None:
        self._decide_initial()
        self._initializing = False

    def before_output_read(self) -> None:
        """Called by the FMU before an output is read: in initialization mode the outputs
        are a function of the current inputs."""
        if self._initializing:
            self._decide_initial()

    def do_step(self, current_time: float, step_size: float) -> None:
        period = self._period
        if step_size > period * (1 + 1e-9):
            raise StepSizeError(
                f"communication step {step_size} s exceeds the controller's sampling period "
                f"{period} s; step it with h <= {period} s"
            )
        if self._initial_y is None:  # an importer that skipped initialization mode
            self._decide_initial()
        offset = (current_time - self.start_time) / period
        k = round(offset)
        if k > self._decided_step and abs(offset - k) <= 1e-6:
            self._decide(k)

    # -- decisions ---------------------------------------------------------------------------

    def _scenario(self) -> Any:
        wrong = [p.problem(self.design_values[p.name]) for p in self.parameters]
        if any(wrong):
            raise ConfigError("; ".join(w for w in wrong if w))
        design = apply_design(self.base_scenario.design, self.design_values)
        coupling = "jacobi" if self.jacobi else "gauss-seidel"
        scenario = self.base_scenario.replace(design=design, coupling=coupling)
        found = self.binding.validate_scenario(scenario)
        if found:
            raise ConfigError("design parameters: " + "; ".join(found))
        return scenario

    def _decide_initial(self) -> None:
        watched = self._watched
        if (
            self._initial_y is not None
            and np.array_equal(self._initial_y[watched], self.y[watched])
            and self._initial_ref is not None
            and np.array_equal(self._initial_ref, self.u_ref)
        ):
            return
        from lbsc_fmi.binding.reference import reference_source
        from lbsc_fmi.control.registry import make_controller

        scenario = self._scenario()
        problem = self.binding.control_problem(scenario)
        self._controller = make_controller(self.config.controller, scenario)
        self._controller.start(problem)
        if self.config.reference in ("problem", "signal"):
            self._reference = reference_source(scenario, problem, self.config.measurements)
            self._reference_steps = scenario.n_steps
        self._initial_y = self.y.copy()
        self._initial_ref = self.u_ref.copy()
        self._decide(0)

    def _reference_at(self, k: int, t: float, y: FloatArray) -> FloatArray | None:
        """u_ref of step k: computed (kinds problem, signal; a signal's table holds its last
        row after the scenario's end), the reference inputs' values (kind fmu), or None."""
        if self._reference is not None:
            return self._reference.at(min(k, self._reference_steps - 1), t, y)
        if self.config.reference_inputs:
            return self.u_ref.copy()
        return None

    def _decide(self, k: int) -> None:
        t = self.start_time + k * self._period
        y = self.y.copy()
        u_ref = self._reference_at(k, t, y)
        t0, c0 = time.perf_counter(), time.thread_time()
        decision: Decision = (
            self._controller.step(t, y) if u_ref is None else self._controller.step(t, y, u_ref)
        )
        t1, c1 = time.perf_counter(), time.thread_time()
        u = np.asarray(decision.u, dtype=float)
        if not np.isfinite(u).all():
            raise ArithmeticError(f"t = {t} s: the controller returned a non-finite input {u}")
        m = len(u)
        out = self.outputs
        out[:m] = u
        out[m:] = diagnostics(decision, t1 - t0, c1 - c0, self.layout)
        self._decided_step = k


def diagnostics(decision: Decision, wall_s: float, cpu_s: float, layout: Layout) -> FloatArray:
    """The diagnostic outputs in ``layout``'s order (:func:`diagnostic_names`): the values the
    native master records for the step (:data:`~lbsc_fmi.record.schema.TABLE`)."""
    return values_at(layout, decision, wall_s, cpu_s)


def diagnostic_names(names: ProblemNames) -> tuple[str, ...]:
    """The record columns (:class:`~lbsc_fmi.record.schema.RecordSchema`) the FMU outputs:
    ``names`` with the controlled inputs (per input columns: ``u_ref_<input>``...)."""
    return diagnostics_layout(names).names


def controller_ports(runtime: ControllerRuntime) -> list[Port]:
    """The controller FMU's variables (:func:`~lbsc_fmi.export.interface.controller_variables`:
    measurements and reference inputs in, inputs and diagnostics out, the design values as
    parameters), each with its getter and setter on ``runtime``."""
    specs = controller_variables(
        runtime.config, set(runtime.layout.integer), runtime.parameters, runtime.jacobi
    )
    values = runtime.design_values
    ports: list[Port] = []
    for spec in specs:
        get: Any
        put: Any = None
        if spec.group == "measurement":
            get = functools.partial(_item, runtime.y, spec.index)
            put = functools.partial(_set_item, runtime.y, spec.index)
        elif spec.group == "reference":
            get = functools.partial(_item, runtime.u_ref, spec.index)
            put = functools.partial(_set_item, runtime.u_ref, spec.index)
        elif spec.group == "output":
            get = functools.partial(_output, runtime, spec.index, spec.kind == "Integer")
        elif spec.group == "jacobi":
            get = functools.partial(getattr, runtime, "jacobi")
            put = functools.partial(_set_jacobi, runtime)
        else:
            get = functools.partial(values.__getitem__, spec.name)
            put = functools.partial(values.__setitem__, spec.name)
        ports.append(
            Port(spec.name, spec.causality, spec.kind, get, put, spec.start, spec.description)
        )
    return ports


def _output(runtime: ControllerRuntime, i: int, integer: bool) -> float | int:
    runtime.before_output_read()
    value = runtime.outputs[i]
    return int(value) if integer else float(value)


def _set_jacobi(runtime: ControllerRuntime, value: Any) -> None:
    runtime.jacobi = bool(value)


def _item(values: FloatArray, j: int) -> float:
    return float(values[j])


def _set_item(values: FloatArray, j: int, value: float) -> None:
    values[j] = value
