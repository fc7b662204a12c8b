"""``lbsc-fmi bench campaign``: 100-s LBSC episodes per minute with 1 and 2 local workers.

Each worker count gets a warm pool first (processes spawned, FMU unpacked, one short episode
each), then runs the same ``n_episodes`` full episodes of the default campaign's scenarios
``repeats`` times; the figure is the median throughput over those rounds. Both worker counts run
the same scenarios, so the scaling figure compares equal work.
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.verification.options import CampaignOptions
from lbsc_fmi.verification.plan import CampaignPlan, resolve_plan
from lbsc_fmi.verification.strategies import sample_scenario
from lbsc_fmi.verification.tasks import EvaluationTask

__all__ = ["bench_campaign"]


def _tasks(plan: CampaignPlan, n: int, duration: float | None, offset: int) -> list[EvaluationTask]:
    space = plan.space if duration is None else dataclasses.replace(plan.space, duration=duration)
    generator = plan.binding.generator
    return [
        plan.evaluation_task(
            sample_scenario(generator, space, plan.base, plan.seed, offset + i), "lbsc", i
        )
        for i in range(n)
    ]


def bench_campaign(
    repeats: int = 5, n_episodes: int = 8, problem: str | None = None
) -> dict[str, float]:
    from lbsc_fmi.verification.evaluate import evaluate_task
    from lbsc_fmi.verification.executors import LocalExecutor

    if repeats < 1 or n_episodes < 2:
        raise ConfigError(f"need repeats >= 1 and n_episodes >= 2, got {repeats}, {n_episodes}")
    with tempfile.TemporaryDirectory() as out:
        plan = resolve_plan(CampaignOptions(controller="lbsc", out=Path(out), problem=problem))
    tasks = _tasks(plan, n_episodes, None, 0)
    figures: dict[str, float] = {}
    for workers in (1, 2):
        executor = LocalExecutor(workers)
        rates: list[float] = []
        errors = 0
        try:
            list(executor.imap(evaluate_task, _tasks(plan, workers, 1.0, 10_000)))  # warm pool
            for _ in range(repeats):
                t0 = time.perf_counter()
                results = [r for _, r in executor.imap(evaluate_task, tasks)]
                rates.append(60.0 * len(tasks) / (time.perf_counter() - t0))
                errors += sum(1 for r in results if isinstance(r, Exception) or r.status == "error")
        finally:
            executor.close()
        name = "1_worker" if workers == 1 else f"{workers}_workers"
        figures[f"episodes_per_minute_{name}"] = statistics.median(rates)
        if errors:
            figures[f"errors_{name}"] = float(errors)
    figures["scaling_2_vs_1"] = (
        figures["episodes_per_minute_2_workers"] / figures["episodes_per_minute_1_worker"]
    )
    return figures
