"""A control step's refit budget (GpDesign.refits_per_step, lbsc_fmi.control.refit_budget)
and a refit's evaluation caps (refit_max_evaluations, refit_max_line_search): what bounds the
worst control step, the same on both cores."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from test_gp_compiled import ccc_sequence  # CCC's two channels, the errors jumping twice

from lbsc_fmi._blas import blas_limited
from lbsc_fmi.control.refit_budget import RefitBudget
from lbsc_fmi.scenario.design import GpDesign

CORES = ("reference", "compiled")


def test_budget_serves_one_request_per_step_and_owed_channels_first() -> None:
    budget = RefitBudget(3, per_step=1)
    budget.start_step()
    assert budget.grant(0)
    assert not budget.grant(2)  # refused: owed
    assert not budget.grant(1)
    assert budget.any_owed and budget.n_deferred == 2
    budget.start_step()  # the lowest owed channel holds this step's token
    assert budget.owed(1) and not budget.owed(2)
    assert not budget.grant(0)  # a new request waits behind the owed ones
    assert budget.grant(1)
    budget.start_step()
    assert budget.owed(0) and not budget.owed(2)  # 0 before 2: the lowest first
    assert budget.grant(0)
    budget.start_step()
    assert budget.grant(2) and not budget.any_owed


def test_budget_zero_serves_every_request() -> None:
    budget = RefitBudget(2, per_step=0)
    budget.start_step()
    assert all(budget.grant(j) for j in (0, 1, 0, 1))
    assert not budget.any_owed and budget.n_deferred == 0


def learners(design: GpDesign, core: str) -> Any:
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.control.learning import ChannelLearners
    from lbsc_fmi.problems.ccc.problem import OUTPUTS

    binding = load_problem("ccc")
    problem = binding.control_problem(binding.load_scenario())
    y0 = np.zeros(len(OUTPUTS))
    return ChannelLearners(problem, design, y0, core=core)


def refits_per_step(design: GpDesign, core: str, steps: list[Any]) -> list[list[int]]:
    """The channels each step refitted (in the order of the refits)."""
    chosen = learners(design, core)
    done = [0] * len(chosen.gps)
    out = []
    with blas_limited():
        for features, errors in steps:
            chosen.observe_values(features, errors)
            now = [gp.n_refits_ for gp in chosen.gps]
            out.append(
                [j for j, (a, b) in enumerate(zip(now, done, strict=True)) for _ in range(a - b)]
            )
            done = now
    return out


@pytest.fixture(scope="module")
def steps() -> list[Any]:
    return ccc_sequence(2500)


@pytest.mark.parametrize("core", CORES)
def test_one_refit_per_step_and_every_request_served(core: str, steps: list[Any]) -> None:
    """With the budget off, this sequence stacks refits (both channels' first full window in
    one step, surprises together); with one per step no step refits twice, and each refused
    request is served at the next step (the other channel's)."""
    unlimited = refits_per_step(dataclasses.replace(GpDesign(), refits_per_step=0), core, steps)
    limited = refits_per_step(GpDesign(), core, steps)
    assert max(len(r) for r in unlimited) >= 2
    assert max(len(r) for r in limited) == 1
    stacked = [i for i, r in enumerate(unlimited) if len(r) >= 2]
    first = stacked[0]  # the same history up to here: the waiting channel refits next step
    assert limited[first] == [unlimited[first][0]]
    assert limited[first + 1] == [unlimited[first][1]]
    assert sum(map(len, limited)) >= 0.8 * sum(map(len, unlimited))


def test_both_cores_refit_at_the_same_steps_under_the_budget(steps: list[Any]) -> None:
    design = GpDesign()
    assert refits_per_step(design, "reference", steps) == refits_per_step(design, "compiled", steps)


@pytest.mark.parametrize("core", CORES)
def test_a_refit_stays_within_its_evaluation_caps(core: str, steps: list[Any]) -> None:
    """Every refit of the sequence ends within refit_max_evaluations (checked when an
    iteration ends) plus one line search of refit_max_line_search steps, plus the start."""
    design = dataclasses.replace(GpDesign(), refit_max_evaluations=8, refit_max_line_search=3)
    chosen = learners(design, core)
    counts: list[int] = []
    from scipy.optimize import _minimize

    original = _minimize.minimize

    def counted(*args: Any, **kwargs: Any) -> Any:
        res = original(*args, **kwargs)
        counts.append(int(res.nfev))
        return res

    with blas_limited(), pytest.MonkeyPatch.context() as patch:
        patch.setattr("lbsc_fmi.control.gp.fit.minimize", counted)
        done = [0] * len(chosen.gps)
        for features, errors in steps:
            chosen.observe_values(features, errors)
            for j, gp in enumerate(chosen.gps):
                if core == "compiled" and gp.n_refits_ != done[j]:
                    counts.append(int(gp.last_refit_[4]))  # (..., nit, nfev, status)
                done[j] = gp.n_refits_
    assert counts and max(counts) <= 1 + 8 + 3
    assert max(counts) > 8  # the cap is what stopped them
