"""The verdict on each requirement of the catalogue over a campaign's outcomes (PASS, FAIL,
INCONCLUSIVE, N/A or, in search mode, NO COUNTEREXAMPLE; with its bounds, worst margin and the
evidence in one paragraph). The rule: :data:`lbsc_fmi.verification.results.outcomes.VERDICT_RULE`."""

from __future__ import annotations

from lbsc_fmi.verification.requirements.catalogue import Catalogue
from lbsc_fmi.verification.results.outcomes import (
    JUDGED,
    RequirementResult,
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
    Verdict,
)
from lbsc_fmi.verification.results.stats import clopper_pearson, scenarios_to_pass, verdict

__all__ = ["requirement_results"]


def requirement_results(
    catalogue: Catalogue, outcomes: list[ScenarioOutcome], mode: str
) -> tuple[RequirementResult, ...]:
    """One result per requirement, in catalogue order; error outcomes are never counted."""
    results = []
    errors = sum(o.status == ScenarioStatus.ERROR for o in outcomes)
    for req in catalogue.requirement:
        verdicts = [o.verdicts.get(req.id) for o in outcomes if o.status != ScenarioStatus.ERROR]
        judged = [
            o
            for o in outcomes
            if o.status != ScenarioStatus.ERROR and o.verdicts.get(req.id) in JUDGED
        ]
        n = len(judged)
        violations = sum(o.verdicts[req.id] == ScenarioVerdict.FAIL for o in judged)
        margins = [m for o in judged if (m := o.margins.get(req.id)) is not None]
        worst = min(margins) if margins else None
        label, why = verdict(
            violations,
            n,
            req.target,
            catalogue.confidence,
            mode,
            zero_tolerance=req.zero_tolerance,
            not_applicable=verdicts.count(ScenarioVerdict.NA),
            worst_margin=worst,
            unit=req.unit,
        )
        bounded = n and mode != "search"
        lower, upper = (
            clopper_pearson(violations, n, catalogue.confidence) if bounded else (None, None)
        )
        needed = scenarios_to_pass(violations, req.target, catalogue.confidence)
        open_ = label == Verdict.INCONCLUSIVE and mode != "search"
        more = needed - n if open_ and needed else None
        extras = []
        outside = verdicts.count(ScenarioVerdict.OUTSIDE)
        if outside:
            extras.append(f"{outside} scenario(s) outside its envelope excluded")
        if errors:
            extras.append(f"{errors} scenario(s) ended in an error (listed below, not counted)")
        if req.remeasure:
            again = [
                o
                for o in judged
                if req.id in o.metrics.get("remeasured", {}).get("first_margins", {})
            ]
            if again:
                cleared = sum(o.verdicts[req.id] == ScenarioVerdict.PASS for o in again)
                extras.append(
                    f"{len(again)} scenario(s) over budget in a first run were re-measured "
                    f"(least CPU time per step over up to {req.remeasure} re-runs); "
                    f"{cleared} of them were then within it"
                )
        results.append(
            RequirementResult(
                id=req.id,
                title=req.title,
                statement=req.statement,
                monitor=req.monitor,
                verdict=label,
                n=n,
                violations=violations,
                confidence=catalogue.confidence,
                target=req.target,
                lower_bound=lower,
                upper_bound=upper,
                worst_margin=worst,
                margin_unit=req.unit,
                evidence=". ".join([why, *extras]) + ".",
                not_applicable=verdicts.count(ScenarioVerdict.NA),
                outside_envelope=outside,
                errors=errors,
                zero_tolerance=req.zero_tolerance,
                rationale=req.rationale,
                more_to_pass=more,
                formula=getattr(req.params, "formula", None),
            )
        )
    return tuple(results)
