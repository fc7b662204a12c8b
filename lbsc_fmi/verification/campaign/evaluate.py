"""Evaluate one scenario: envelope classification, one closed-loop episode, every monitor.

Whatever happens inside (the controller raises, the FMU fails, NaN) the outcome is a
:class:`ScenarioOutcome` with a status and a reason: one bad scenario never stops a campaign.
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi._blas import one_blas_thread
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem, plant_fmu
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.engines import run_in_engine
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import RunResult, run_episode
from lbsc_fmi.master.summary import range_items, summarize
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.files import scenario_to_dict
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign.tasks import Evaluated, EvaluationTask, scenario_key
from lbsc_fmi.verification.requirements.catalogue import Catalogue, catalogue_from_dict
from lbsc_fmi.verification.requirements.envelope import EnvelopeContext, check_kinds
from lbsc_fmi.verification.requirements.monitors import margin
from lbsc_fmi.verification.results.kept import stl_signals, trace_arrays
from lbsc_fmi.verification.results.outcomes import (
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
)

__all__ = ["evaluate", "evaluate_task", "evaluate_task_traced", "scenario_key"]

_local = threading.local()  # one FMU instance per worker thread, problem and FMI version


def _slave(binding: ProblemBinding, fmi_version: int) -> FmuSlave:
    cache: dict[tuple[str, int], FmuSlave] = _local.__dict__.setdefault("slaves", {})
    key = (binding.ref or binding.name, fmi_version)
    if key not in cache:
        cache[key] = FmuSlave(
            plant_fmu(binding, fmi_version), instance_name=f"plant-{threading.get_ident()}"
        )
    return cache[key]


@dataclass(frozen=True)
class _Runner:
    """What runs an episode, as ``settings`` say: the native master (emulating an engine, if
    they name one), or the exported loop in a co-simulation engine."""

    binding: ProblemBinding
    settings: RunSettings

    def run(self, scenario: ScenarioBase, controller: str) -> RunResult:
        settings = self.settings
        if not settings.engine.exported:
            return run_episode(
                scenario,
                make_controller(controller, scenario, core=settings.core),
                problem=self.binding,
                slave=_slave(self.binding, settings.fmi_version),
                settings=settings,
            )
        return run_in_engine(scenario, controller, engine=settings.engine, problem=self.binding)


def _metrics(result: RunResult, binding: ProblemBinding) -> dict[str, Any]:
    """The outcome's figures of the run (plain data: they are stored as JSON); an MAE only
    for a problem with a set-point, the departure from u_ref per input (``intervention``, as
    in summary.json) only for a scenario with a reference input."""
    s = summarize(result, binding)
    phases = [p.to_dict() for p in s.phases]
    if s.tracked is None:  # nothing tracked: no MAE to show, not even an empty one
        for phase in phases:
            del phase["mae"]
    return {
        "phases": phases,
        **({"mae": s.mae} if s.tracked is not None else {}),
        "safety_violation_steps": s.safety_violation_steps,
        "gp_coverage": dict(s.gp_coverage),
        "step_time_us": s.step_time_us.to_dict(),
        "steps": s.steps,
        **range_items(s.ranges),
        **({"intervention": s.intervention.to_dict()} if s.intervention is not None else {}),
    }


def envelope_violations(catalogue: Catalogue, context: EnvelopeContext) -> dict[str, str]:
    """What each assumption of the catalogue finds violated in the scenario, by id."""
    kinds = check_kinds(context.binding)
    outside = {}
    for assumption in catalogue.assumption:
        found = kinds[assumption.check].check(assumption.params, context)
        if found:
            outside[assumption.id] = found
    return outside


def evaluate(
    scenario: ScenarioBase,
    controller: str,
    catalogue: Catalogue,
    *,
    settings: RunSettings | None = None,
    binding: ProblemBinding | None = None,
    index: int | None = None,
    known: tuple[str, dict[str, Any]] | None = None,
) -> tuple[ScenarioOutcome, RunResult | None]:
    """The outcome of one scenario (and the run, when there was one), run as ``settings`` say
    (:class:`~lbsc_fmi.settings.RunSettings`: an engine, run or emulated, needs a Jacobi
    scenario); ``binding``: the problem already loaded (default: ``settings.problem``'s);
    ``known``: the scenario's key and data when the caller has them already (a task), not
    recomputed."""
    settings = settings or RunSettings()
    binding = load_problem(binding if binding is not None else settings.problem)
    if settings.jacobi and scenario.coupling != "jacobi":
        raise ConfigError(
            f"coupling: engine {settings.named_engine!r} steps all FMUs in parallel (Jacobi), "
            f"but the scenario's coupling is {scenario.coupling!r}"
        )
    fmi_version = settings.fmi_version
    runner = _Runner(binding, settings)
    start = time.perf_counter()
    key, data = known or (scenario_key(scenario, controller), scenario_to_dict(scenario))
    base: dict[str, Any] = {
        "key": key,
        "name": scenario.name,
        "controller": controller,
        "index": index,
    }
    envelope: tuple[str, ...] = ()
    try:
        slave = _slave(binding, fmi_version)
        context = EnvelopeContext(
            binding, scenario, lambda: initial_outputs(binding, scenario, slave)
        )
        outside = envelope_violations(catalogue, context)
        envelope = tuple(f"{aid}: {text}" for aid, text in outside.items())
        result = runner.run(scenario, controller)
    except Exception as exc:  # a scenario must never stop the campaign
        reason = f"{type(exc).__name__}: {exc}"
        return _error(base, data, envelope, reason, start), None
    if not result.completed:
        reason = f"{result.status} at step {result.failed_step}: {result.reason}"
        return _error(base, data, envelope, reason, start, _metrics(result, binding)), result
    margins: dict[str, float | None] = {}
    verdicts: dict[str, ScenarioVerdict] = {}
    for req in catalogue.requirement:
        try:
            m = margin(req, result.trajectory, scenario, binding)
        except Exception:
            reason = f"monitor {req.monitor} of {req.id} failed: {traceback.format_exc(limit=3)}"
            return _error(base, data, envelope, reason, start, _metrics(result, binding)), result
        if m is not None and not np.isfinite(m):
            reason = f"monitor {req.monitor} of {req.id} returned {m}"
            return _error(base, data, envelope, reason, start, _metrics(result, binding)), result
        margins[req.id] = m
        if any(a in outside for a in req.assumptions):
            verdicts[req.id] = ScenarioVerdict.OUTSIDE
        elif m is None:
            verdicts[req.id] = ScenarioVerdict.NA
        else:
            verdicts[req.id] = ScenarioVerdict.FAIL if m < 0 else ScenarioVerdict.PASS
    metrics = _metrics(result, binding)
    remeasured = _remeasure(scenario, controller, catalogue, runner, result, margins, verdicts)
    if remeasured:
        metrics["remeasured"] = remeasured
    if ScenarioVerdict.FAIL in verdicts.values():
        status = ScenarioStatus.FAILED
    elif ScenarioVerdict.OUTSIDE in verdicts.values():
        # some requirement's assumptions fail: it is not judged here
        status = ScenarioStatus.OUTSIDE_ENVELOPE
    else:
        status = ScenarioStatus.PASSED
    outcome = ScenarioOutcome(
        **base,
        status=status,
        scenario=data,
        margins=margins,
        verdicts=verdicts,
        envelope_violations=envelope,
        metrics=metrics,
        wall_time=time.perf_counter() - start,
    )
    return outcome, result


def _remeasure(
    scenario: ScenarioBase,
    controller: str,
    catalogue: Catalogue,
    runner: _Runner,
    result: RunResult,
    margins: dict[str, float | None],
    verdicts: dict[str, ScenarioVerdict],
) -> dict[str, Any] | None:
    """Re-run a scenario that failed a timing requirement (``remeasure`` times at most) and
    judge each step by the least CPU time measured for it: the runs do the same work (the
    trajectory is bit-identical, checked), and noise from the machine only ever adds time.
    Updates ``margins``, ``verdicts`` and the run's ``step_cpu_us`` column in place; returns
    what was done, for the outcome (None when nothing was re-run)."""
    timing = [
        r
        for r in catalogue.requirement
        if r.monitor == "step_budget" and r.remeasure and verdicts.get(r.id) == ScenarioVerdict.FAIL
    ]
    if not timing:
        return None
    first = {r.id: margins[r.id] for r in timing}
    cpu = result.trajectory["step_cpu_us"]
    work = [c for c in result.trajectory.columns if not c.endswith("_us")]
    runs, note = 0, ""
    while runs < max(r.remeasure or 0 for r in timing):
        try:
            again = runner.run(scenario, controller)
        except Exception as exc:
            note = f"re-run failed: {type(exc).__name__}: {exc}"
            break
        same = again.completed and again.trajectory.n == result.trajectory.n
        if not same or any(
            not np.array_equal(again.trajectory[c], result.trajectory[c], equal_nan=True)
            for c in work
        ):
            note = "a re-run did not repeat the same trajectory; the measurements before it stand"
            break
        runs += 1
        np.minimum(cpu, again.trajectory["step_cpu_us"], out=cpu)
        for r in timing:
            m = margin(r, result.trajectory, scenario, runner.binding)
            margins[r.id] = m
            failed = m is not None and m < 0
            verdicts[r.id] = ScenarioVerdict.FAIL if failed else ScenarioVerdict.PASS
        if all(verdicts[r.id] == ScenarioVerdict.PASS for r in timing):
            break
    return {"runs": runs, "first_margins": first, "note": note}


def _error(
    base: dict[str, Any],
    data: dict[str, Any],
    envelope: tuple[str, ...],
    reason: str,
    start: float,
    metrics: dict[str, Any] | None = None,
) -> ScenarioOutcome:
    return ScenarioOutcome(
        **base,
        status=ScenarioStatus.ERROR,
        scenario=data,
        margins={},
        verdicts={},
        envelope_violations=envelope,
        error=reason,
        metrics=metrics or {},
        wall_time=time.perf_counter() - start,
    )


def single_threaded_blas() -> None:
    """Limit BLAS to one thread for the rest of this worker process.

    Campaign workers already fill every core; an idle OpenBLAS pool that spins after a
    multi-threaded call steals cycles from the other workers (it halved the scaling from one
    to two workers).
    """
    if not _local.__dict__.get("blas_limited"):
        one_blas_thread()
        _local.blas_limited = True


def _catalogue(task: EvaluationTask, binding: ProblemBinding) -> Catalogue:
    """The task's catalogue, built (and checked) once per worker and catalogue id."""
    if not task.catalogue_id:
        return catalogue_from_dict(task.catalogue, binding)
    cache: dict[tuple[str, str], Catalogue] = _local.__dict__.setdefault("catalogues", {})
    key = (task.settings.problem, task.catalogue_id)
    if key not in cache:
        cache[key] = catalogue_from_dict(task.catalogue, binding)
    return cache[key]


def evaluate_task_traced(task: EvaluationTask) -> Evaluated:
    """Picklable entry point for worker processes and Dask: a task in, its outcome out, with
    the columns a report may draw of its run when ``task.trace`` (:mod:`.kept`)."""
    single_threaded_blas()
    try:
        binding = load_problem(task.settings.problem)
        scenario = (
            task.built if task.built is not None else binding.scenario_from_dict(task.scenario)
        )
        catalogue = _catalogue(task, binding)
    except Exception as exc:
        return Evaluated(task.error(f"{type(exc).__name__}: {exc}"))
    outcome, result = evaluate(
        scenario,
        task.controller,
        catalogue,
        settings=task.settings,
        binding=binding,
        index=task.index,
        known=(task.key, task.scenario),
    )
    arrays = None
    if task.trace and result is not None:
        try:
            arrays = trace_arrays(result, scenario, binding, stl_signals(catalogue, binding))
        except Exception:  # the report re-runs it then, as before
            arrays = None
    return Evaluated(outcome, arrays)


def evaluate_task(task: EvaluationTask) -> ScenarioOutcome:
    """Picklable entry point for worker processes and Dask: a task in, its outcome out."""
    return evaluate_task_traced(task).outcome
