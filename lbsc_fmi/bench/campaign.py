"""``lbsc-fmi bench campaign``: 100-s LBSC episodes per minute with 1 and 2 local workers, for
the compiled core and the reference core side by side, in the same run.

Each worker count gets a warm pool (processes spawned, FMU unpacked, one short episode per
worker and core), all alive together; then the same ``n_episodes`` full episodes of the
default campaign's scenarios run ``repeats`` times per core and worker count, the rounds
interleaved (which core and which worker count goes first alternates, so a drift of the
machine's load falls on all alike); the figures are the median throughput over those rounds
with the range, and the 2-vs-1 scaling as the median and range of each repeat's ratio.
Every count and core runs the same scenarios through
the campaign's own worker entry (:func:`~lbsc_fmi.verification.campaign.evaluate.evaluate_task_traced`,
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
from lbsc_fmi.scenario.draw import sample_scenario
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign.options import CampaignOptions
from lbsc_fmi.verification.campaign.plan import CampaignPlan, resolve_plan
from lbsc_fmi.verification.campaign.tasks import EvaluationTask
from lbsc_fmi.verification.results.outcomes import ScenarioStatus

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
            settings=dataclasses.replace(plan.settings, core=core),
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
    errors = sum(
        1 for r in results if isinstance(r, Exception) or r.outcome.status == ScenarioStatus.ERROR
    )
    return rate, errors


def bench_campaign(
    repeats: int = 5,
    n_episodes: int = 16,
    problem: str | None = None,
    *,
    duration: float | None = None,
) -> dict[str, float | str]:
    """Episodes per minute per core and worker count, the 2-vs-1 scaling per core and the
    compiled/reference ratio per worker count. The unprefixed figures
    (``episodes_per_minute_1_worker``, ...) are the default core's (compiled when built).
    ``duration``: the episodes' length (default: the campaign's 100 s; shorter for tests)."""
    from lbsc_fmi.verification.campaign.evaluate import evaluate_task_traced
    from lbsc_fmi.verification.campaign.executors import LocalExecutor

    if repeats < 1 or n_episodes < 2:
        raise ConfigError(f"need repeats >= 1 and n_episodes >= 2, got {repeats}, {n_episodes}")
    with tempfile.TemporaryDirectory() as out:
        settings = RunSettings(problem=problem or "ccc")
        plan = resolve_plan(CampaignOptions(controller="lbsc", out=Path(out), settings=settings))
    cores = CORES if compiled_available() else ("reference",)
    tasks = {core: _tasks(plan, n_episodes, duration, 0, core) for core in cores}
    figures: dict[str, float | str] = {"compiled_built": float(compiled_available())}
    # one warm pool per worker count, alive together, the rounds interleaved (worker count
    # and core alternate their order round by round): a drift of the shared machine's load
    # falls on every variant alike, and each repeat's 2-vs-1 ratio compares two rounds run
    # back to back
    executors = {workers: LocalExecutor(workers) for workers in WORKERS}
    rates: dict[tuple[str, int], list[float]] = {(c, w): [] for c in cores for w in WORKERS}
    errors = dict.fromkeys(rates, 0)
    try:
        for workers, executor in executors.items():
            for core in cores:  # every worker imports, unpacks, runs each core once
                warm = _tasks(plan, workers, 1.0, 10_000, core)
                list(executor.imap(evaluate_task_traced, warm))
        for r in range(repeats):
            for core in cores if r % 2 == 0 else cores[::-1]:
                for workers in WORKERS if r % 2 == 0 else WORKERS[::-1]:
                    rate, failed = _round(executors[workers], evaluate_task_traced, tasks[core])
                    rates[core, workers].append(rate)
                    errors[core, workers] += failed
    finally:
        for executor in executors.values():
            executor.close()
    for (core, workers), values in rates.items():
        figures[f"{core}_episodes_per_minute_{_name(workers)}"] = statistics.median(values)
        figures[f"{core}_episodes_per_minute_{_name(workers)}_range"] = _span(values)
        if errors[core, workers]:
            figures[f"{core}_errors_{_name(workers)}"] = float(errors[core, workers])
    for workers in WORKERS:
        if "compiled" in cores:
            figures[f"compiled_vs_reference_{_name(workers)}"] = statistics.median(
                rates["compiled", workers]
            ) / statistics.median(rates["reference", workers])
    for core in cores:
        ratios = [b / a for a, b in zip(rates[core, 1], rates[core, 2], strict=True)]
        figures[f"{core}_scaling_2_vs_1"] = statistics.median(ratios)
        figures[f"{core}_scaling_2_vs_1_range"] = _span(ratios)
    default = cores[0]
    for key in ("episodes_per_minute_1_worker", "episodes_per_minute_2_workers", "scaling_2_vs_1"):
        figures[key] = figures[f"{default}_{key}"]
    return figures


def _span(values: list[float]) -> str:
    """min-max of the repeats, as text (bench prints it beside the median)."""
    return f"{min(values):.2f}-{max(values):.2f}"
