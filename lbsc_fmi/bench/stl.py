"""``lbsc-fmi bench stl``: what monitoring a catalogue's STL requirements adds to a campaign's
episode time.

The same ``n_episodes`` episodes of the default campaign's scenarios (LBSC, the compiled core
when built) are evaluated in this process through the campaign's own worker entry
(:func:`~lbsc_fmi.verification.campaign.evaluate.evaluate_task_traced`: run, every monitor,
the columns a report may draw) with the problem's catalogue as it is and with its STL
requirements taken out, the two variants alternating round by round, ``repeats`` rounds.
The figures: the median seconds per episode of each, the median and range of the per-round
ratio (with / without), and the seconds the STL monitors themselves take per episode (their
margins and deciding times on the recorded runs) with their share of the episode time: on a
shared machine the ratio's noise is larger than the monitors' cost.
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.draw import sample_scenario
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign.options import CampaignOptions
from lbsc_fmi.verification.campaign.plan import CampaignPlan, resolve_plan
from lbsc_fmi.verification.campaign.tasks import EvaluationTask, catalogue_id

__all__ = ["bench_stl"]


def _tasks(plan: CampaignPlan, n: int, with_stl: bool) -> list[EvaluationTask]:
    catalogue = plan.catalogue.to_dict()
    if not with_stl:
        catalogue["requirement"] = [r for r in catalogue["requirement"] if r["monitor"] != "stl"]
    tasks = []
    for i in range(n):
        scenario = sample_scenario(plan.binding.generator, plan.space, plan.base, plan.seed, i)
        task = plan.evaluation_task(scenario, "lbsc", i)
        tasks.append(
            dataclasses.replace(task, catalogue=catalogue, catalogue_id=catalogue_id(catalogue))
        )
    return tasks


def _seconds_per_episode(tasks: list[EvaluationTask]) -> float:
    from lbsc_fmi.verification.campaign.evaluate import evaluate_task_traced

    t0 = time.perf_counter()
    for task in tasks:
        evaluate_task_traced(task)
    return (time.perf_counter() - t0) / len(tasks)


def _stl_monitor_seconds(plan: CampaignPlan, tasks: list[EvaluationTask]) -> float:
    """Seconds per episode of the STL requirements' margins and deciding times alone."""
    from lbsc_fmi.experiments import simulate
    from lbsc_fmi.verification.requirements.monitors import margin, worst_time

    stl = [r for r in plan.catalogue.requirement if r.monitor == "stl"]
    total = 0.0
    for task in tasks:
        scenario = task.built
        assert scenario is not None
        result, _ = simulate(scenario, "lbsc", problem=plan.binding, settings=plan.settings)
        t0 = time.perf_counter()
        for req in stl:
            margin(req, result.trajectory, scenario, plan.binding)
            worst_time(req, result.trajectory, scenario, plan.binding)
        total += time.perf_counter() - t0
    return total / len(tasks)


def bench_stl(
    repeats: int = 5, problem: str | None = None, n_episodes: int = 8
) -> dict[str, object]:
    if repeats < 1 or n_episodes < 1:
        raise ConfigError(f"need repeats >= 1 and n_episodes >= 1, got {repeats}, {n_episodes}")
    with tempfile.TemporaryDirectory() as out:
        settings = RunSettings(problem=problem or "ccc")
        plan = resolve_plan(CampaignOptions(controller="lbsc", out=Path(out), settings=settings))
    stl = [r.id for r in plan.catalogue.requirement if r.monitor == "stl"]
    if not stl:
        raise ConfigError(f"problem {plan.binding.name!r}: its catalogue has no STL requirement")
    variants = {True: _tasks(plan, n_episodes, True), False: _tasks(plan, n_episodes, False)}
    _seconds_per_episode(variants[True][:1])  # warm: imports, the FMU unpacked, RTAMT's parse
    times: dict[bool, list[float]] = {True: [], False: []}
    for r in range(repeats):
        for with_stl in (True, False) if r % 2 == 0 else (False, True):
            times[with_stl].append(_seconds_per_episode(variants[with_stl]))
    ratios = [a / b for a, b in zip(times[True], times[False], strict=True)]
    monitors = _stl_monitor_seconds(plan, variants[True])
    return {
        "stl_requirements": ", ".join(stl),
        "episodes": float(n_episodes),
        "episode_s_with_stl": statistics.median(times[True]),
        "episode_s_without_stl": statistics.median(times[False]),
        "with_vs_without": statistics.median(ratios),
        "with_vs_without_range": f"{min(ratios):.3f}-{max(ratios):.3f}",
        "stl_monitors_ms_per_episode": 1e3 * monitors,
        # the share that does not drown in the machine's noise: the monitors' own time
        "stl_monitors_share_of_episode": monitors / statistics.median(times[False]),
    }
