"""``lbsc-fmi bench worst-step``: LBSC's worst control step, refits included, against the
real-time budget (one control period): the CPU time of every step (the record's
``step_cpu_us``, the controller's own thread) over the problem's built-in scenario, repeated,
and over the scenarios of a campaign (the problem's default campaign, drawn as a campaign
draws them), on the compiled core.

Printed: per built-in run the p100 (median and range over the repeats), p99 and p50; over the
campaign the p100 and where it was (scenario, step); and how many times the worst step fits
in the budget (``budget_over_worst``: 20 means the worst step takes a twentieth of it).

A step's CPU time on a shared machine has outliers that are not the step's: a step with no
refit at all measured 0.40 ms once against its usual 0.02 ms (a busy hyperthread sibling, an
interrupt). So, as RT-BUDGET judges a step (README, "Verification"), each step is also judged
by its least measured cost, since noise only adds time and the runs are bit-identical:
``*_least_of_runs``. The built-in scenario's steps take their least over the repeats; over
the campaign, the ``RERUN`` scenarios with the largest worst steps are run twice more, and
the figure is the largest of their least-of-three worst steps and the next scenario's single
measurement (which bounds every scenario not run again).
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from lbsc_fmi.errors import ConfigError

__all__ = ["bench_worst_step"]

RERUN = 10


def _cpu(run: Any) -> np.ndarray:
    trajectory = run.trajectory
    values: np.ndarray = np.asarray(trajectory["step_cpu_us"][: trajectory.n], dtype=float)
    return values


def bench_worst_step(
    repeats: int = 3, problem: str | None = None, n_scenarios: int = 300
) -> dict[str, Any]:
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.control.learning import warm_up
    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.master.cosim import run_episode
    from lbsc_fmi.scenario.draw import sample_scenario
    from lbsc_fmi.settings import RunSettings
    from lbsc_fmi.verification.campaign.options import CampaignOptions
    from lbsc_fmi.verification.campaign.plan import resolve_plan

    if repeats < 1 or n_scenarios < 1:
        raise ConfigError(f"need repeats >= 1 and scenarios >= 1, got {repeats}, {n_scenarios}")
    binding = load_problem(problem)
    scenario = binding.load_scenario()
    budget_us = scenario.control_period * 1e6
    warm_up("compiled")
    worst: list[float] = []
    p99: list[float] = []
    p50: list[float] = []
    least: np.ndarray | None = None
    for _ in range(repeats):
        cpu = _cpu(run_episode(scenario, make_controller("lbsc", scenario), problem=binding))
        least = cpu if least is None else np.minimum(least, cpu)
        worst.append(float(cpu.max()))
        p99.append(float(np.percentile(cpu, 99)))
        p50.append(float(np.percentile(cpu, 50)))
    figures: dict[str, Any] = {
        "problem": binding.name,
        "controller": "lbsc (compiled core)",
        "budget_us": budget_us,
        "builtin_runs": repeats,
        "builtin_step_cpu_us_p100_median": statistics.median(worst),
        "builtin_step_cpu_us_p100_range": f"{min(worst):.1f}-{max(worst):.1f}",
        "builtin_step_cpu_us_p99_median": statistics.median(p99),
        "builtin_step_cpu_us_p50_median": statistics.median(p50),
        "builtin_budget_over_worst": budget_us / max(worst),
        "builtin_step_cpu_us_p100_least_of_runs": float(least.max()) if least is not None else 0.0,
    }
    with tempfile.TemporaryDirectory() as out:
        settings = RunSettings(problem=binding.name if binding.ref is None else binding.ref)
        plan = resolve_plan(CampaignOptions(controller="lbsc", out=Path(out), settings=settings))

    def campaign_run(i: int) -> np.ndarray:
        drawn = sample_scenario(plan.binding.generator, plan.space, plan.base, plan.seed, i)
        return _cpu(run_episode(drawn, make_controller("lbsc", drawn), problem=plan.binding))

    top, where, steps = 0.0, (0, 0), 0
    maxima = np.zeros(n_scenarios)
    first: list[np.ndarray] = []
    for i in range(n_scenarios):
        cpu = campaign_run(i)
        first.append(cpu)
        steps += len(cpu)
        maxima[i] = cpu.max() if len(cpu) else 0.0
        if maxima[i] > top:
            top, where = float(maxima[i]), (i, int(cpu.argmax()))
    order = np.argsort(maxima)[::-1]
    again = order[:RERUN]
    bound = float(maxima[order[RERUN]]) if n_scenarios > RERUN else 0.0
    least_top, least_where = bound, "a scenario not run again"
    for i in again:
        least = np.minimum.reduce([first[i], campaign_run(int(i)), campaign_run(int(i))])
        if least.max() > least_top:
            least_top, least_where = float(least.max()), f"scenario {i}, step {int(least.argmax())}"
    figures |= {
        "campaign_scenarios": n_scenarios,
        "campaign_steps": steps,
        "campaign_step_cpu_us_p100": top,
        "campaign_worst_at": f"scenario {where[0]}, step {where[1]}",
        "campaign_budget_over_worst": budget_us / top if top else float("inf"),
        "campaign_step_cpu_us_p100_least_of_runs": least_top,
        "campaign_least_of_runs_at": least_where,
        "campaign_budget_over_worst_least_of_runs": budget_us / least_top
        if least_top
        else float("inf"),
    }
    return figures
