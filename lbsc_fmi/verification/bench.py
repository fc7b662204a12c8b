"""``lbsc-fmi bench campaign``: 100-s LBSC episodes per minute with 1 and 2 local workers.

Each worker count gets a warm pool first (processes spawned, FMU unpacked, one short episode
each), then runs ``per_worker x workers`` full episodes of the default campaign's scenarios.
"""

from __future__ import annotations

import time
from typing import Any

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


def bench_campaign(repeats: int = 5, per_worker: int = 6) -> dict[str, float]:
    from lbsc_fmi.verification.evaluate import evaluate_task
    from lbsc_fmi.verification.executors import LocalExecutor

    figures: dict[str, float] = {}
    for workers in (1, 2):
        executor = LocalExecutor(workers)
        try:
            list(executor.imap(evaluate_task, _tasks(workers, 1.0, 10_000)))  # warm the pool
            tasks = _tasks(per_worker * workers, None, 0)
            t0 = time.perf_counter()
            results = [r for _, r in executor.imap(evaluate_task, tasks)]
            elapsed = time.perf_counter() - t0
        finally:
            executor.close()
        errors = sum(1 for r in results if not isinstance(r, dict) or r.get("status") == "error")
        name = "1_worker" if workers == 1 else f"{workers}_workers"
        figures[f"episodes_per_minute_{name}"] = 60.0 * len(tasks) / elapsed
        if errors:
            figures[f"errors_{name}"] = float(errors)
    figures["scaling_2_vs_1"] = (
        figures["episodes_per_minute_2_workers"] / figures["episodes_per_minute_1_worker"]
    )
    return figures
