"""The exported loop in other co-simulation engines, recorded like a native run.

``run_in_engine(scenario, controller, engine=...)`` exports the scenario's closed loop as an
SSP archive (:func:`lbsc_fmi.export.loop.export_loop`), runs it in libcosim
(``CosimExecution.from_ssp_file``, the step from the archive's OSP annotation) or in FMPy's
SSP runner (``fmpy.ssp.simulation.simulate_ssp``), and turns what the engine observed into
the same :class:`~lbsc_fmi.master.cosim.RunResult` the native master returns, so every
monitor, summary and report applies unchanged.

Both engines are Jacobi: all FMUs step in parallel and exchange values only between steps.
What each shows of a step, measured (``tests/test_engines.py``):

* libcosim, last-value observer after step j: the plant's outputs at t_j+1, the inputs it ran
  step j with, the controller's decision at t_j. Row 0 holds the plant's outputs at t_0
  before the controller acts, as in the native record (and as the exported controller's
  start values): after libcosim's initialization the outputs that depend directly on the
  input (acceleration, wheel force) already show the first decision. libcosim keeps time on an
  integer nanosecond grid and hands each FMU ``t_j+1 - t_j`` as a double, so the step sizes
  differ from h by a few ulp (the native master's ``clock="nanoseconds"`` does the same).
* FMPy, row j of its result: the outputs after step j and, for every input connector, the
  value it will set at step j+1; every connector starts at 0, so the plant runs step 0 with
  all inputs 0 (the native master's ``zero_first_inputs``).

With a nominal controller FMU as the reference input (component ``nominal``), libcosim's
initialization passes carry the plant's initial outputs to it and its command to the
controller before the first decision, and its steps exchange as the native Jacobi master's
``NominalFmu`` does: u_ref_0 = nominal(y_0), u_ref_k = nominal(y_k-1). FMPy exchanges nothing
before its first step: the controller's first decision has its reference inputs' start
values (0), the second the nominal's command for all its inputs 0, and from the third on
u_ref_k = nominal(y_k-1); FMPy ignores ParameterBindings, so the nominal's parameters are
passed as its ``parameter_set``.
"""

from __future__ import annotations

import tempfile
import time as _time
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.control.targets import recorded_errors
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.loop import NOMINAL, export_loop
from lbsc_fmi.master.cosim import COMPLETED, RunResult
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.plant.fmu_file import FmuFile, open_fmu
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.settings import LIBCOSIM, Engine, engine_named

__all__ = ["EngineObservation", "record_observation", "run_in_engine"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EngineObservation:
    """What an engine showed of a run of ``n`` steps (fewer when it stopped early)."""

    outputs: FloatArray  # (n, measurements): the plant's outputs at t_k
    inputs: FloatArray  # (n, inputs): what the plant ran step k with
    exogenous: FloatArray  # (n, exogenous): likewise
    decisions: dict[str, FloatArray]  # controller diagnostic -> (n,): its decision at t_k
    status: str = COMPLETED
    reason: str | None = None
    failed_step: int | None = None


def run_in_engine(
    scenario: ScenarioBase,
    controller: str,
    *,
    engine: Engine | str = LIBCOSIM,
    problem: ProblemBinding | str | None = None,
) -> RunResult:
    """One episode of ``scenario`` under ``controller``, run as an exported SSP loop in
    ``engine`` (:data:`~lbsc_fmi.settings.ENGINES`: libcosim or FMPy's SSP runner)."""
    binding = load_problem(problem)
    engine = engine_named(engine) if isinstance(engine, str) else engine
    if not engine.exported:
        raise ConfigError(f"engine: {engine.name!r} runs no exported loop (libcosim, fmpy-ssp)")
    with tempfile.TemporaryDirectory(prefix="lbsc-engine-") as tmp:
        loop = export_loop(binding, controller, Path(tmp) / "loop.ssp", scenario=scenario)
        with zipfile.ZipFile(loop.path) as archive:
            archive.extract("resources/plant.fmu", tmp)
        plant = open_fmu(Path(tmp) / "resources" / "plant.fmu")
        start = _time.perf_counter()
        if engine.name == LIBCOSIM.name:
            seen = _run_libcosim(binding, scenario, loop.path)
        else:
            seen = _run_fmpy(binding, scenario, loop.path, plant.path)
        wall = _time.perf_counter() - start
        variables = plant.variables
        u_start = [float(variables[name].start or 0.0) for name in binding.input_names]
        return record_observation(
            binding,
            scenario,
            controller,
            seen,
            engine=engine,
            wall_time=wall,
            plant=plant,
            u_start=u_start,
        )


def record_observation(
    binding: ProblemBinding,
    scenario: ScenarioBase,
    controller: str,
    seen: EngineObservation,
    *,
    engine: Engine,
    wall_time: float,
    plant: FmuFile | None = None,
    u_start: Sequence[float] | None = None,
) -> RunResult:
    """The native record of an engine's run: the same columns, filled from the observation;
    the true model error recomputed from the true outputs and the applied inputs."""
    control = binding.control_problem(scenario)
    schema = RecordSchema.of(binding, control)
    n = len(seen.outputs)
    traj = Trajectory(schema.columns, scenario.n_steps)
    data = traj.data
    data[:n, 0] = np.arange(n) * scenario.control_period
    data[:n, schema.outputs] = seen.outputs
    data[:n, schema.exogenous] = seen.exogenous[:n]
    data[:n, schema.inputs] = seen.inputs[:n]
    for name, values in seen.decisions.items():
        data[:n, traj.index[name]] = values[:n]
    if n:
        U = np.empty((n, len(binding.input_names)))
        U[0] = 0.0 if u_start is None else np.asarray(u_start)
        U[1:] = seen.inputs[: n - 1]
        data[:n, schema.error] = recorded_errors(control, data[:n, 0], seen.outputs[:n], U)
    traj.n = n
    return RunResult(
        scenario=scenario,
        controller=controller,
        trajectory=traj,
        status=seen.status,
        reason=seen.reason,
        failed_step=seen.failed_step,
        fmu_path=plant.path if plant else Path(),
        fmu_sha256=plant.sha256 if plant else "",
        fmu_token=plant.token if plant else "",
        fmi_version=plant.fmi_version if plant else "2.0",
        wall_time=wall_time,
        problem=binding.name,
        coupling="jacobi",
        zero_first_inputs=engine.zero_first_inputs,
        clock=engine.clock,
        engine=engine.name,
    )


def _run_libcosim(binding: ProblemBinding, scenario: ScenarioBase, ssp: Path) -> EngineObservation:
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        raise ConfigError("engine libcosim needs libcosimpy: pip install libcosimpy") from None
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp))
    last = CosimObserver.create_last_value()
    execution.add_observer(last)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    plant, control = index["plant"], index["controller"]

    def refs(slave: int, names: Sequence[str]) -> list[int]:
        known = {v.name.decode(): v.reference for v in execution.slave_variables(slave)}
        return [known[name] for name in names]

    y_refs = refs(plant, binding.measurement_names)
    u_refs = refs(plant, binding.input_names)
    e_refs = refs(plant, binding.exogenous_names)
    # the controller's diagnostic outputs, Real or Integer as the record's table says
    d_real, d_int = _diagnostics_by_type(binding, scenario)
    d_refs, i_refs = refs(control, d_real), refs(control, d_int)
    n = scenario.n_steps
    outputs = np.empty((n + 1, len(y_refs)))
    outputs[0] = initial_outputs(binding, scenario)
    inputs = np.empty((n, len(u_refs)))
    exogenous = np.empty((n, len(e_refs)))
    decided = np.empty((n, len(d_refs)))
    decided_int = np.empty((n, len(i_refs)))
    status, reason, failed, done = COMPLETED, None, None, n
    for k in range(n):
        if not execution.step():
            status, reason, failed, done = "fmu-error", f"libcosim step {k} failed", k, k
            break
        outputs[k + 1] = last.last_real_values(plant, y_refs)
        inputs[k] = last.last_real_values(plant, u_refs)
        exogenous[k] = last.last_real_values(plant, e_refs) if e_refs else ()
        decided[k] = last.last_real_values(control, d_refs)
        decided_int[k] = last.last_integer_values(control, i_refs) if i_refs else ()
    decisions = {name: decided[:done, j] for j, name in enumerate(d_real)}
    decisions |= {name: decided_int[:done, j] for j, name in enumerate(d_int)}
    return EngineObservation(
        outputs=outputs[:done] if done else outputs[:0],
        inputs=inputs[:done],
        exogenous=exogenous[:done],
        decisions=decisions,
        status=status,
        reason=reason,
        failed_step=failed,
    )


def _run_fmpy(
    binding: ProblemBinding, scenario: ScenarioBase, ssp: Path, plant: Path
) -> EngineObservation:
    from fmpy.ssp.simulation import simulate_ssp

    n, h = scenario.n_steps, scenario.control_period
    # FMPy's loop is ``while time < stop_time: ...; time += step_size``: a float sum that can
    # overshoot by a step; stop half a step early and keep the first n rows
    try:
        rows = simulate_ssp(
            str(ssp), stop_time=(n - 0.5) * h, step_size=h, parameter_set=_fmpy_parameters(scenario)
        )
    except Exception as exc:  # FMPy raises plain Exceptions for FMI errors
        return _failed(binding, scenario, f"{type(exc).__name__}: {exc}")
    rows = rows[:n]

    def column(component: str, names: Sequence[str]) -> FloatArray:
        if not names:
            return np.zeros((len(rows), 0))
        return np.column_stack([rows[f"{component}.{name}"].astype(float) for name in names])

    after = column("plant", binding.measurement_names)  # outputs at t_k+1
    outputs = np.vstack([_initial_outputs(binding, plant), after[:-1]])
    # the inputs' connector values of row k are what step k+1 sets; step 0 runs with zeros
    applied_u = column("plant", binding.input_names)
    applied_e = column("plant", binding.exogenous_names)
    inputs = np.vstack([np.zeros((1, applied_u.shape[1])), applied_u[:-1]])
    exogenous = np.vstack([np.zeros((1, applied_e.shape[1])), applied_e[:-1]])
    names = RecordSchema.of(binding, binding.control_problem(scenario)).diagnostics.names
    decisions = {name: rows[f"controller.{name}"].astype(float) for name in names}
    return EngineObservation(outputs, inputs, exogenous, decisions)


def _fmpy_parameters(scenario: ScenarioBase) -> object | None:
    """The nominal controller's parameters as FMPy's ``parameter_set`` (FMPy does not apply
    the SSP's ParameterBindings; the plant's start values are baked into its FMU)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    spec = scenario.reference_input
    if spec is None or spec.kind != "fmu" or not spec.parameters:
        return None
    parameters = [
        Parameter(name=f"{NOMINAL}.{name}", type="Real", value=float(value))
        for name, value in spec.parameters.items()
    ]
    return ParameterSet(name="nominal", parameters=parameters)


def _diagnostics_by_type(
    binding: ProblemBinding, scenario: ScenarioBase
) -> tuple[list[str], list[str]]:
    """The exported controller's diagnostic outputs (the record's table names them and says
    which are integers): the Real ones, the Integer ones."""
    diagnostics = RecordSchema.of(binding, binding.control_problem(scenario)).diagnostics
    integer = set(diagnostics.integer)
    return (
        [name for name in diagnostics.names if name not in integer],
        [name for name in diagnostics.names if name in integer],
    )


def _initial_outputs(binding: ProblemBinding, plant: Path) -> FloatArray:
    """The plant's outputs after initialization with its inputs at their start values, as
    FMPy leaves them (it does not record them)."""
    from lbsc_fmi.plant.fmu import FmuSlave

    with FmuSlave(plant) as slave:
        slave.initialize({})
        return slave.outputs(binding.measurement_names).read().copy()[None, :]


def _failed(binding: ProblemBinding, scenario: ScenarioBase, reason: str) -> EngineObservation:
    empty = np.zeros((0, 0))
    return EngineObservation(
        outputs=np.zeros((0, len(binding.measurement_names))),
        inputs=empty,
        exogenous=empty,
        decisions={},
        status="fmu-error",
        reason=reason,
        failed_step=0,
    )
