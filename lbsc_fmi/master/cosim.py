"""The co-simulation master: steps a problem's plant FMU at the control period and closes the
loop.

Per step k at ``t_k = k h``: set the scenario's exogenous inputs for ``[t_k, t_k + h)``, read
the plant's outputs (they now describe the plant under the current inputs), let the sensor
model turn them into measurements, ask the controller for its decision u_k, set the input the
plant runs with, ``doStep``. The record (:class:`~lbsc_fmi.binding.RecordSchema`) keeps the
true outputs, the input the plant ran with, each barrier value, V, the slacks, the GP mean and
sigma and the true model error per channel, the QP status and the controller's compute time.

The coupling (the scenario's ``coupling``, or the ``coupling`` argument) says which input the
plant runs with over ``[t_k, t_k + h)``: ``gauss-seidel`` u_k; ``jacobi`` u_{k-1}, as in a
co-simulation engine that steps all FMUs in parallel and exchanges values only between steps
(libcosim), with the exported controller FMU deciding u_0 in initialization mode, so step 0
runs with u_0. Either way the controller is asked at every step with the outputs at t_k, and
the barrier, CLF, slack and GP columns are those of its decision at t_k.

A controller exception, a non-finite input, or an FMU that returns Discard/Error ends the run
cleanly: the status and reason are recorded with the step, and the rows so far are kept.
"""

from __future__ import annotations

import gc
import inspect
import itertools
import math
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi._blas import blas_limited
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.reference import reference_source
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.binding.session import plant_session
from lbsc_fmi.control.base import Controller, Decision
from lbsc_fmi.control.core import resolve_core
from lbsc_fmi.control.targets import recorded_errors
from lbsc_fmi.errors import ConfigError, FmuError, NonFiniteOutputError
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.sensors import SensorModel
from lbsc_fmi.master.status import RunStatus
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.record.columns import fill
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.scenario.base import ScenarioBase, coupling_problem
from lbsc_fmi.settings import RunSettings

__all__ = ["RunResult", "run_episode"]

COMPLETED: str = RunStatus.COMPLETED  # engines.run assigns plain strings beside it


@dataclass(frozen=True)
class RunResult:
    scenario: ScenarioBase
    controller: str
    trajectory: Trajectory
    status: str  # a RunStatus
    reason: str | None
    failed_step: int | None
    fmu_path: Path
    fmu_sha256: str
    fmu_token: str
    fmi_version: str
    wall_time: float
    problem: str = ""
    coupling: str = "gauss-seidel"  # the coupling the run used (see the module docstring)
    zero_first_inputs: bool = False  # step 0 ran with every plant input at 0
    clock: str = "exact"  # "nanoseconds": step sizes as libcosim's integer clock gives them
    engine: str = "native"  # "native", or the co-simulation engine that ran the exported loop

    @property
    def completed(self) -> bool:
        return self.status == RunStatus.COMPLETED


def run_episode(
    scenario: ScenarioBase,
    controller: Controller,
    *,
    problem: ProblemBinding | None = None,
    slave: FmuSlave | None = None,
    settings: RunSettings | None = None,
) -> RunResult:
    """One closed-loop episode of ``scenario`` (its ``coupling`` says Gauss-Seidel or Jacobi,
    see the module docstring). Pass ``slave`` to reuse an FMU instance across episodes;
    ``problem`` the binding already loaded (default: ``settings.problem``'s).

    ``settings`` (:class:`~lbsc_fmi.settings.RunSettings`): the FMI version, the core (how the
    plant's per-step FMI calls are made: one foreign call per step phase from C, or the ctypes
    ports; the same values) and the engine the native master emulates, which needs a Jacobi
    scenario (``settings.for_scenario``):

    * FMPy's SSP runner (``zero_first_inputs``) sets every connector to 0.0 before its loop,
      each component's ``do_step`` first sets its inputs from the connector values, and the
      connections are applied only after all components have stepped; so the plant runs its
      first step ``[t_0, t_1)`` with every input, controlled and exogenous, at 0 (the record
      holds those zeros for step 0); the controller is still asked at t_0, with the outputs
      under the scenario's exogenous inputs (what the exported controller's start values are);
    * libcosim (``clock="nanoseconds"``) keeps an integer nanosecond grid and gives each FMU
      ``t_k+1 - t_k`` as a double, a few ulp off h.

    Both reproduce an engine: they are settings of the run, not properties of the experiment.
    """
    settings = settings or RunSettings()
    binding = load_problem(problem if problem is not None else settings.problem)
    coupling = scenario.coupling
    if (wrong := coupling_problem(coupling)) is not None:
        raise ConfigError(wrong)
    if settings.jacobi and coupling != "jacobi":
        raise ConfigError(
            f"coupling: engine {settings.named_engine!r} is Jacobi, the scenario says "
            f"{coupling!r} (settings.for_scenario gives the scenario the engine runs)"
        )
    if slave is None:
        with plant_session(settings.fmi_version, problem=binding) as own:
            return run_episode(scenario, controller, problem=binding, slave=own, settings=settings)
    emulated = settings.emulation
    zero_first_inputs = emulated is not None and emulated.zero_first_inputs
    clock = emulated.clock if emulated is not None else "exact"
    core = resolve_core(settings.core)
    jacobi = coupling == "jacobi"
    control = binding.control_problem(scenario)
    n, h = scenario.n_steps, scenario.control_period
    exo = binding.exogenous_inputs(scenario)
    exo_values = exo.values
    steps = _step_sizes(n, h, clock)
    schema = RecordSchema.of(binding, control)
    traj = Trajectory(schema.columns, n)
    data = traj.data
    history = data[:, schema.outputs]  # true outputs per step, for the sensor model
    sensors = SensorModel(scenario.sensors, binding.measurements, n, h)
    names = binding.measurement_names
    reference = reference_source(  # None: u_ref = 0
        scenario, control, names, zero_first_inputs=zero_first_inputs
    )

    status, reason, failed = RunStatus.COMPLETED, None, None
    start_wall = _time.perf_counter()
    slave.initialize(binding.start_values(scenario))
    exo_port = slave.inputs(binding.exogenous_names)
    u_port = slave.inputs(binding.input_names)
    u_start = u_port.read().copy()  # the input's start value: what the plant ran with so far
    io = slave.step_io(
        binding.exogenous_names, binding.input_names, names, compiled=core == "compiled"
    )
    previous: NDArray[np.float64] | None = None  # jacobi: the decision of the step before
    exogenous = exo_values.shape[1] > 0
    decided: list[tuple[NDArray[np.float64], Decision, float, float]] = []
    u_ref: NDArray[np.float64] | None = None  # without a reference source: 0
    # a controller written without ``data_age`` gets its measurements as they are
    takes_age = "data_age" in inspect.signature(controller.step).parameters
    k = 0
    # Single-threaded BLAS: the controller's matrices are tiny, and BLAS worker threads stall
    # (hundreds of ms) whenever the other cores are busy, e.g. with parallel campaign workers.
    blas = blas_limited()
    # No cyclic garbage collection inside the loop: a full collection in a long-lived worker
    # process can take tens of milliseconds, i.e. a missed real-time deadline. The loop makes
    # no reference cycles; what it frees goes by reference counting. (No forced collection
    # before it either: that cost ~10 ms per episode; the collector runs between episodes.)
    collecting = gc.isenabled()
    gc.disable()
    try:
        controller.start(control)
        wall, cpu = _time.perf_counter, _time.thread_time
        times = exo.time.tolist()
        record = decided.append
        for k in range(n):
            # Jacobi: an engine hands over outputs between steps, computed with the inputs
            # of the step before, so step k's exogenous inputs are set after reading them
            late = jacobi and k > 0
            history[k] = io.observe(exo_values[k] if exogenous else None, not late)
            y = sensors.measure(k, history)
            if reference is not None:
                try:
                    u_ref = reference.at(k, times[k], y)
                except FmuError as exc:
                    status, reason, failed = RunStatus.FMU_ERROR, f"nominal controller: {exc}", k
                    break
                except Exception as exc:
                    status, reason, failed = (
                        RunStatus.CONTROLLER_ERROR,
                        f"reference input: {type(exc).__name__}: {exc}",
                        k,
                    )
                    break
            age = sensors.data_age(k) if takes_age else None  # None: every one fresh
            t0, c0 = wall(), cpu()
            try:
                if age is not None:
                    d = controller.step(times[k], y, u_ref, data_age=age)
                elif reference is None:
                    d = controller.step(times[k], y)
                else:
                    d = controller.step(times[k], y, u_ref)
            except Exception as exc:
                status, reason, failed = (
                    RunStatus.CONTROLLER_ERROR,
                    f"{type(exc).__name__}: {exc}",
                    k,
                )
                break
            t1, c1 = wall(), cpu()
            u = d.u
            if not all(map(math.isfinite, u.tolist())):
                status, reason, failed = (
                    RunStatus.CONTROLLER_ERROR,
                    f"non-finite input u={u.tolist()}",
                    k,
                )
                break
            # what the plant runs with over step k: this decision, or (jacobi, k >= 1) the
            # one before; the record holds it, and the next row's model error is against it
            applied = u if previous is None else previous
            if jacobi:
                previous = u.copy()
            if zero_first_inputs and k == 0:
                applied = np.zeros_like(u)
                if exogenous:
                    exo_port.values[:] = 0.0
                    exo_port.write()
            record((applied, d, t1 - t0, c1 - c0))
            io.advance(applied, steps[k])
    except NonFiniteOutputError as exc:
        status, reason, failed = RunStatus.NON_FINITE, str(exc), k
    except FmuError as exc:
        status, reason, failed = RunStatus.FMU_ERROR, str(exc), k
    finally:
        blas.restore_original_limits()
        if collecting:
            gc.enable()
        if reference is not None:
            reference.close()
    _fill_record(traj, schema, exo, decided, zero_first_inputs and exogenous)
    _record_model_errors(control, traj, schema, u_start)
    return RunResult(
        scenario=scenario,
        controller=getattr(controller, "name", type(controller).__name__),
        trajectory=traj,
        status=status,
        reason=reason,
        failed_step=failed,
        fmu_path=slave.file.path,
        fmu_sha256=slave.file.sha256,
        fmu_token=slave.file.token,
        fmi_version=slave.file.fmi_version,
        wall_time=_time.perf_counter() - start_wall,
        problem=binding.name,
        coupling=coupling,
        zero_first_inputs=zero_first_inputs,
        clock=clock,
    )


def _fill_record(
    traj: Trajectory,
    schema: RecordSchema,
    exo: Any,
    decided: list[tuple[NDArray[np.float64], Decision, float, float]],
    zero_first_exogenous: bool,
) -> None:
    """The record's columns other than the true outputs (written per step: the sensor model
    reads them) and the true model errors (:func:`_record_model_errors`), one column-wise pass
    after the run: per step a tuple was kept instead of a dozen small-array writes. The
    decision's columns are those of :data:`~lbsc_fmi.record.schema.TABLE`."""
    n = traj.n = len(decided)
    if n == 0:
        return
    data = traj.data[:n]
    data[:, schema.time] = exo.time[:n]
    data[:, schema.exogenous] = exo.values[:n]
    if zero_first_exogenous:
        data[0, schema.exogenous] = 0.0
    applied, decisions, walls, cpus = zip(*decided, strict=True)
    data[:, schema.inputs] = applied
    fill(data, schema.record, decisions, walls, cpus)


def _record_model_errors(
    control: Any, traj: Trajectory, schema: RecordSchema, u_start: NDArray[np.float64]
) -> None:
    """The record's true model error per channel, in one vectorized pass after the run: row
    k's against the input the plant ran with up to t_k (row k-1's; row 0's the input's start
    value), as the controller's model (and its QP) take u; saturation the controller does
    not know of (a heavier car's smaller force bound) is part of the error."""
    n = traj.n
    if n == 0:
        return
    data = traj.data
    U = np.empty((n, len(u_start)))
    U[0] = u_start
    U[1:] = data[: n - 1, schema.inputs]
    data[:n, schema.error] = recorded_errors(
        control, data[:n, schema.time], data[:n, schema.outputs], U
    )


def _step_sizes(n: int, h: float, clock: str) -> list[float]:
    if clock == "exact":
        return [h] * n
    ns = round(h * 1e9)
    times = [(k * ns) / 1e9 for k in range(n + 1)]  # int / int: correctly rounded
    return [b - a for a, b in itertools.pairwise(times)]
