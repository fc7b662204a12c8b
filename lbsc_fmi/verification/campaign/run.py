"""Verification campaigns: statistical (i.i.d. scenarios) and search (hypothesis-driven).

:func:`run_campaign` resolves the options into a :class:`.plan.CampaignPlan`, runs its work
(:mod:`.dispatch`) storing every finished scenario durably as it completes
(:mod:`~lbsc_fmi.verification.results.store`; a restarted campaign skips what is stored), and
assembles the :class:`CampaignReport` (:mod:`.assemble`): a verdict per requirement,
counterexamples with replay files, worst cases drawn from the trajectories kept from the
evaluation (:mod:`~lbsc_fmi.verification.results.kept`: no episode is run
twice), a comparison of the controllers on the same scenarios, provenance.
"""

from __future__ import annotations

from pathlib import Path

from lbsc_fmi.verification.campaign.assemble import build_report
from lbsc_fmi.verification.campaign.dispatch import (
    comparison_tasks,
    evaluate_all,
    search,
    statistical_tasks,
)
from lbsc_fmi.verification.campaign.executors import make_executor
from lbsc_fmi.verification.campaign.options import CampaignOptions
from lbsc_fmi.verification.campaign.plan import CampaignPlan, resolve_plan
from lbsc_fmi.verification.results.kept import Keeper
from lbsc_fmi.verification.results.outcomes import CampaignReport, ScenarioOutcome
from lbsc_fmi.verification.results.store import ResultStore

__all__ = ["run_campaign"]


def run_campaign(options: CampaignOptions) -> CampaignReport:
    plan = resolve_plan(options)
    plan.out.mkdir(parents=True, exist_ok=True)
    store = _open_store(plan)
    try:
        counterexamples, notes = _run(plan, store)
        return build_report(plan, store, counterexamples, notes)
    finally:
        store.close()


def _open_store(plan: CampaignPlan) -> ResultStore:
    if plan.fresh:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{plan.store_path}{suffix}").unlink(missing_ok=True)
    return ResultStore(plan.store_path, plan.campaign_id(), plan.description())


def _run(plan: CampaignPlan, store: ResultStore) -> tuple[list[ScenarioOutcome], list[str]]:
    """Everything still to evaluate, into ``store``: the search's counterexamples and notes."""
    executor = make_executor(plan.workers, plan.scheduler)
    counterexamples: list[ScenarioOutcome] = []
    notes: list[str] = []
    try:
        if plan.mode == "statistical":
            tasks = statistical_tasks(plan, store.keys())
            keeper = Keeper(plan.kept_dir, plan.catalogue)
            label = f"verify {plan.controller}"
            evaluate_all(executor, tasks, store, label, plan.progress, keeper)
        else:
            counterexamples, notes = search(plan, executor, store)
            if plan.compare:
                tasks = comparison_tasks(plan, store)
                evaluate_all(executor, tasks, store, "compare controllers", plan.progress)
    finally:
        executor.close()
    return counterexamples, notes
