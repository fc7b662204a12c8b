"""The co-simulation master: steps the plant FMU at the controller period and closes the loop.

Per step k at ``t_k = k h``: set the scenario's exogenous inputs for ``[t_k, t_k + h)``, read
the plant's outputs (they now describe the car on the current road), let the sensor model turn
them into measurements, ask the controller for ``u4``, set it, ``doStep``. The record keeps the
true outputs, the input, each barrier value, V, the slacks, the GP mean and sigma and the true
model error per channel, the QP status and the controller's compute time.

A controller exception, a non-finite input, or an FMU that returns Discard/Error ends the run
cleanly: the status and reason are recorded with the step, and the rows so far are kept.
"""

from __future__ import annotations

import gc
import time as _time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from lbsc_fmi.control.base import Controller
from lbsc_fmi.control.ccc import CccProblem
from lbsc_fmi.control.problem import model_error
from lbsc_fmi.errors import FmuError, NonFiniteOutputError
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.sensors import SensorModel
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.plant.parameters import EXOGENOUS_INPUTS, OUTPUTS
from lbsc_fmi.scenario.model import Scenario
from lbsc_fmi.scenario.signals import exogenous_inputs

__all__ = ["RunResult", "plant_session", "record_columns", "run_episode"]

COMPLETED = "completed"


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    controller: str
    trajectory: Trajectory
    status: str  # "completed", "controller-error", "fmu-error", "non-finite"
    reason: str | None
    failed_step: int | None
    fmu_path: Path
    fmu_sha256: str
    fmu_token: str
    fmi_version: str
    wall_time: float

    @property
    def completed(self) -> bool:
        return self.status == COMPLETED


def record_columns(problem: CccProblem) -> list[str]:
    cols = ["time", *OUTPUTS, *EXOGENOUS_INPUTS, *problem.input_names]
    cols += [b.name for b in problem.barriers]
    cols += [problem.clf.name, "slack_safety", "slack_stability", "safety_residual"]
    for ch in problem.channel_names:
        cols += [f"mu_{ch}", f"sigma_{ch}", f"error_{ch}"]
    cols += ["qp_status", "step_time_us", "step_cpu_us", "qp_time_us"]
    return cols


@contextmanager
def plant_session(fmi_version: int = 2, fmu: str | Path | None = None) -> Iterator[FmuSlave]:
    """An instantiated plant FMU (built on first use), closed on exit."""
    if fmu is None:
        from lbsc_fmi.plant.build import fmu_path

        fmu = fmu_path(fmi_version)
    slave = FmuSlave(fmu)
    try:
        yield slave
    finally:
        slave.close()


def run_episode(
    scenario: Scenario,
    controller: Controller,
    *,
    slave: FmuSlave | None = None,
    fmi_version: int = 2,
) -> RunResult:
    """One closed-loop episode. Pass ``slave`` to reuse an FMU instance across episodes."""
    if slave is None:
        with plant_session(fmi_version) as own:
            return run_episode(scenario, controller, slave=own)
    problem = CccProblem(scenario)
    n, h = scenario.n_steps, scenario.control_period
    exo = exogenous_inputs(scenario)
    exo_values = exo.stacked()
    columns = record_columns(problem)
    traj = Trajectory(columns, n)
    data = traj.data
    n_out, n_exo, n_u = len(OUTPUTS), len(EXOGENOUS_INPUTS), len(problem.input_names)
    c_out, c_exo = 1, 1 + n_out
    c_u = c_exo + n_exo
    c_h = c_u + n_u
    nb, nq = len(problem.barriers), len(problem.channel_names)
    c_v = c_h + nb
    c_ch = c_v + 4
    c_end = c_ch + 3 * nq
    history = data[:, c_out : c_out + n_out]  # true outputs per step, for the sensor model
    sensors = SensorModel(scenario.sensors, n, h)
    i_force = [OUTPUTS.index(f"F{name[1:]}") for name in problem.input_names]

    status, reason, failed = COMPLETED, None, None
    start_wall = _time.perf_counter()
    if slave.initialized:
        slave.reset()
    slave.initialize(scenario.plant.start_values())
    exo_port = slave.inputs(EXOGENOUS_INPUTS)
    u_port = slave.inputs(problem.input_names)
    y_port = slave.outputs(OUTPUTS)
    k = 0
    # Single-threaded BLAS: the controller's matrices are tiny, and BLAS worker threads stall
    # (hundreds of ms) whenever the other cores are busy, e.g. with parallel campaign workers.
    blas = threadpool_limits(limits=1, user_api="blas")
    # No cyclic garbage collection inside the loop: a full collection in a long-lived worker
    # process can take tens of milliseconds, i.e. a missed real-time deadline. The loop makes
    # no reference cycles; what it frees goes by reference counting.
    collecting = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        controller.start(problem)
        clock, cpu = _time.perf_counter, _time.thread_time
        for k in range(n):
            exo_port.values[:] = exo_values[k]
            exo_port.write()
            y_true = y_port.read()
            row = data[k]
            row[0] = exo.time[k]
            row[c_out:c_exo] = y_true
            row[c_exo:c_u] = exo_values[k]
            row[c_ch + 2 : c_end : 3] = model_error(
                problem, problem.model(y_true), y_true, y_true[i_force]
            )
            y = sensors.measure(k, history)
            t0, c0 = clock(), cpu()
            try:
                d = controller.step(exo.time[k], y)
            except Exception as exc:
                status, reason, failed = "controller-error", f"{type(exc).__name__}: {exc}", k
                break
            t1, c1 = clock(), cpu()
            u = d.u
            if not np.isfinite(u).all():
                status, reason, failed = "controller-error", f"non-finite input u={u.tolist()}", k
                break
            u_port.values[:] = u
            u_port.write()
            row[c_u:c_h] = u
            row[c_h:c_v] = d.barrier_values
            row[c_v] = d.clf_value
            row[c_v + 1] = d.slack_safety
            row[c_v + 2] = d.slack_stability
            row[c_v + 3] = d.safety_residual
            row[c_ch:c_end:3] = d.mu
            row[c_ch + 1 : c_end : 3] = d.sigma
            row[c_end] = d.qp_status
            row[c_end + 1] = (t1 - t0) * 1e6
            row[c_end + 2] = (c1 - c0) * 1e6
            row[c_end + 3] = d.qp_time * 1e6
            traj.n = k + 1
            slave.step(h)
    except NonFiniteOutputError as exc:
        status, reason, failed = "non-finite", str(exc), k
    except FmuError as exc:
        status, reason, failed = "fmu-error", str(exc), k
    finally:
        blas.restore_original_limits()
        if collecting:
            gc.enable()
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
    )
