"""The :class:`CampaignReport` of a finished campaign: the stored outcomes with replay files
for the failures, the verdicts, the traced cases, the comparison and the provenance."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from typing import Any

from lbsc_fmi.verification.campaign.plan import CampaignPlan
from lbsc_fmi.verification.campaign.tracing import traced_cases
from lbsc_fmi.verification.results.comparison import controller_comparison
from lbsc_fmi.verification.results.kept import prune_kept
from lbsc_fmi.verification.results.outcomes import (
    CampaignReport,
    ScenarioOutcome,
    ScenarioStatus,
)
from lbsc_fmi.verification.results.provenance import numerics_platform, provenance
from lbsc_fmi.verification.results.replay import with_replay
from lbsc_fmi.verification.results.store import ResultStore
from lbsc_fmi.verification.results.verdicts import requirement_results

__all__ = ["build_report", "campaign_provenance"]


def build_report(
    plan: CampaignPlan,
    store: ResultStore,
    counterexamples: Sequence[ScenarioOutcome],
    notes: Sequence[str],
) -> CampaignReport:
    """The report on ``plan``'s controller from ``store``, with the search's
    ``counterexamples`` (none in statistical mode) and ``notes``."""
    outcomes = store.outcomes(plan.controller)
    failing = [o for o in outcomes if o.status == ScenarioStatus.FAILED]
    platform = numerics_platform()
    replayed = {
        o.key: with_replay(
            o, plan.out, plan.problem, plan.settings.named_engine, plan.core, platform
        )
        for o in [*failing, *counterexamples]
    }
    outcomes = [replayed.get(o.key, o) for o in outcomes]
    traced = traced_cases(
        plan.catalogue,
        outcomes,
        [replayed[o.key] for o in counterexamples],
        plan.binding,
        plan.settings,
        kept=plan.kept_dir,
    )
    prune_kept(plan.kept_dir, (t.outcome.key for t in traced))  # keep only what is drawn
    notes = list(notes)
    if plan.mode == "statistical":
        notes.append(
            f"Scenarios are i.i.d. draws from the campaign's space (seed {plan.seed}); each "
            "scenario is one Bernoulli trial per requirement, which the Clopper-Pearson bounds "
            "assume."
        )
    comparison = (
        controller_comparison(
            plan.catalogue, {c: store.outcomes(c) for c in plan.compare_controllers}
        )
        if plan.compare
        else ()
    )
    return CampaignReport(
        title=(
            f"lbsc-fmi verification of {plan.controller} on {plan.binding.name} "
            f"({plan.mode}, {len(outcomes)} scenarios)"
        ),
        mode=plan.mode,
        controller=plan.controller,
        requirements=requirement_results(plan.catalogue, outcomes, plan.mode),
        scenarios=tuple(outcomes),
        traced=traced,
        comparison=comparison,
        provenance=campaign_provenance(plan),
        notes=tuple(notes),
        binding=plan.binding,
        base=plan.base,
        coupling=plan.coupling,
        engine=plan.engine,
        emulation=plan.emulation,
    )


def campaign_provenance(plan: CampaignPlan) -> dict[str, Any]:
    searches = [plan.seed + j for j in range(max(1, plan.workers))]
    catalogue = json.dumps(plan.catalogue.to_dict(), sort_keys=True)
    return provenance(
        seeds={"campaign": plan.seed, "searches": searches if plan.mode == "search" else None},
        extra={
            "problem": plan.binding.name,
            "problem_source": plan.binding.source,
            "campaign": plan.name,
            "coupling": plan.coupling,
            "engine": plan.engine,
            "engine_emulation": plan.emulation,
            "core": plan.core,
            "examples": plan.examples,
            "mode": plan.mode,
            "workers": plan.workers,
            "scheduler": plan.scheduler,
            "episode_duration_s": plan.space.duration,
            "catalogue_sha256": hashlib.sha256(catalogue.encode()).hexdigest(),
        },
        fmi_version=plan.fmi_version,
        problem=plan.binding,
    )
