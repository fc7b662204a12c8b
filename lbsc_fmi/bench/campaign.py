"""``lbsc-fmi bench campaign``: 100-s LBSC episodes per minute with 1 and 2 local workers, for
the compiled core and the reference core side by side, in the same run.

Each worker count gets one warm pool (processes spawned, FMU unpacked, one short episode per
worker and core), then runs the same ``n_episodes`` full episodes of the default campaign's
scenarios ``repeats`` times per core, the cores taking turns round by round (which one goes
first alternates, so a drift of the machine's load falls on both alike); the figure is the
median throughput over those rounds. Every count and core runs the same scenarios through
the campaign's own worker entry (:func:`~lbsc_fmi.verification.evaluate.evaluate_task_traced`,
returning the columns a report may draw, as in a campaign), so the scaling and the core ratio
compare equal work. Without the compiled core built, only the reference is measured (``compiled_built`` 0).
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from lbsc_fmi.control.core import CORES, compiled_available
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.verification.options import CampaignOptions
from lbsc_fmi.verification.plan import CampaignPlan, resolve_plan
from lbsc_fmi.verification.strategies import sample_scenario
from lbsc_fmi.verification.tasks import EvaluationTask

__all__ = ["bench_campaign"]

WORKERS = (1, 2)


def _tasks(
    plan: CampaignPlan, n: int, duration: float | None, offset: int, core: str
) -> list[EvaluationTask]:
    space = plan.space if duration is None else dataclasses.replace(plan.space, duration=duration)
    generator = plan.binding.generator
    return [
        dataclasses.replace(
            plan.evaluation_task(
                sample_scenario(generator, space, plan.base, plan.seed, offset + i), "lbsc", i
            ),
            core=core,
        )
        for i in range(n)
    ]


def _name(workers: int) -> str:
    return "1_worker" if workers == 1 else f"{workers}_workers"


def _round(executor: Any, fn: Any, tasks: list[EvaluationTask]) -> tuple[float, int]:
    """(episodes per minute, errors) of one round of ``tasks``."""
    t0 = time.perf_counter()
    results = [r for _, r in executor.imap(fn, tasks)]
    rate = 60.0 * len(tasks) / (time.perf_counter() - t0)
    errors = sum(1 for r in results if isinstance(r, Exception) or r.outcome.status == "error")
    return rate, errors


def bench_campaign(
    repeats: int = 5,
    n_episodes: int = 8,
    problem: str | None = None,
    *,
    duration: float | None = None,
) -> dict[str, float]:
    """Episodes per minute per core and worker count, the 2-vs-1 scaling per core and the
    compiled/reference ratio per worker count. The unprefixed figures
    (``episodes_per_minute_1_worker``, ...) are the default core's (compiled when built).
    ``duration``: the episodes' length (default: the campaign's 100 s; shorter for tests)."""
    from lbsc_fmi.verification.evaluate import evaluate_task_traced
    from lbsc_fmi.verification.executors import LocalExecutor

    if repeats < 1 or n_episodes < 2:
        raise ConfigError(f"need repeats >= 1 and n_episodes >= 2, got {repeats}, {n_episodes}")
    with tempfile.TemporaryDirectory() as out:
        plan = resolve_plan(CampaignOptions(controller="lbsc", out=Path(out), problem=problem))
    cores = CORES if compiled_available() else ("reference",)
    tasks = {core: _tasks(plan, n_episodes, duration, 0, core) for core in cores}
    figures: dict[str, float] = {"compiled_built": float(compiled_available())}
    for workers in WORKERS:
        executor = LocalExecutor(workers)
        rates: dict[str, list[float]] = {core: [] for core in cores}
        errors = dict.fromkeys(cores, 0)
        try:
            for core in cores:  # warm pool: every worker imports, unpacks, runs each core once
                warm = _tasks(plan, workers, 1.0, 10_000, core)
                list(executor.imap(evaluate_task_traced, warm))
            for r in range(repeats):
                for core in cores if r % 2 == 0 else cores[::-1]:
                    rate, failed = _round(executor, evaluate_task_traced, tasks[core])
                    rates[core].append(rate)
                    errors[core] += failed
        finally:
            executor.close()
        for core in cores:
            figures[f"{core}_episodes_per_minute_{_name(workers)}"] = statistics.median(rates[core])
            if errors[core]:
                figures[f"{core}_errors_{_name(workers)}"] = float(errors[core])
        if "compiled" in cores:
            figures[f"compiled_vs_reference_{_name(workers)}"] = (
                figures[f"compiled_episodes_per_minute_{_name(workers)}"]
                / figures[f"reference_episodes_per_minute_{_name(workers)}"]
            )
    for core in cores:
        figures[f"{core}_scaling_2_vs_1"] = (
            figures[f"{core}_episodes_per_minute_2_workers"]
            / figures[f"{core}_episodes_per_minute_1_worker"]
        )
    default = cores[0]
    for key in ("episodes_per_minute_1_worker", "episodes_per_minute_2_workers", "scaling_2_vs_1"):
        figures[key] = figures[f"{default}_{key}"]
    return figures
