"""``lbsc-fmi bench campaign``: 100-s LBSC episodes per minute with 1 and 2 local workers.

Each worker count gets a warm pool first (processes spawned, FMU unpacked, one short episode
each), then runs the same ``n_episodes`` full episodes of the default campaign's scenarios
``repeats`` times; the figure is the median throughput over those rounds. Both worker counts run
the same scenarios, so the scaling figure compares equal work.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

from lbsc_fmi.errors import ConfigError

__all__ = ["bench_campaign"]


def _tasks(n: int, duration: float | None, offset: int) -> list[dict[str, Any]]:
    import dataclasses

    from lbsc_fmi.verification.campaign import _task, load_campaign
    from lbsc_fmi.verification.catalogue import load_catalogue
    from lbsc_fmi.verification.strategies import sample_scenario

    definition, base = load_campaign()
    space = (
        definition.space
        if duration is None
        else dataclasses.replace(definition.space, duration=duration)
    )
    catalogue = load_catalogue()
    return [
        _task(sample_scenario(space, base, definition.seed, offset + i), "lbsc", catalogue, i, 2)
        for i in range(n)
    ]


def bench_campaign(repeats: int = 5, n_episodes: int = 8) -> dict[str, float]:
    from lbsc_fmi.verification.evaluate import evaluate_task
    from lbsc_fmi.verification.executors import LocalExecutor

    if repeats < 1 or n_episodes < 2:
        raise ConfigError(f"need repeats >= 1 and n_episodes >= 2, got {repeats}, {n_episodes}")
    tasks = _tasks(n_episodes, None, 0)
    figures: dict[str, float] = {}
    for workers in (1, 2):
        executor = LocalExecutor(workers)
        rates: list[float] = []
        errors = 0
        try:
            list(executor.imap(evaluate_task, _tasks(workers, 1.0, 10_000)))  # warm the pool
            for _ in range(repeats):
                t0 = time.perf_counter()
                results = [r for _, r in executor.imap(evaluate_task, tasks)]
                rates.append(60.0 * len(tasks) / (time.perf_counter() - t0))
                errors += sum(
                    1 for r in results if not isinstance(r, dict) or r.get("status") == "error"
                )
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
