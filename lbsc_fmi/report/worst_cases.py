"""The worst case of every requirement violated inside its envelope, one row per scenario (two
requirements with the same worst scenario share it), each pointing to the traced case that
plots it or, when none does, to the command that replays it onto a page of its own."""

from __future__ import annotations

from dataclasses import dataclass

from lbsc_fmi.verification.campaign.tracing import MAX_TRACED, worst
from lbsc_fmi.verification.results.outcomes import CampaignReport, ScenarioOutcome

__all__ = ["MAX_TRACED", "WorstCase", "worst_cases"]


@dataclass(frozen=True)
class WorstCase:
    outcome: ScenarioOutcome
    requirements: tuple[str, ...]  # whose smallest margin it has, in catalogue order
    margins: tuple[tuple[str, float | None, str], ...]  # (id, margin, unit) of each of them
    case: int | None  # the traced case that plots it (None: not traced)


def worst_cases(report: CampaignReport) -> list[WorstCase]:
    """Per scenario that is the worst case of some requirement with in-envelope violations:
    those requirements, their margins there, and its traced case's number, if any."""
    units = {r.id: r.margin_unit for r in report.requirements}
    traced = {c.outcome.key: i for i, c in enumerate(report.traced, start=1)}
    by_key: dict[str, list[str]] = {}
    outcomes: dict[str, ScenarioOutcome] = {}
    for rid, _k, _n in report.in_envelope_violations:
        o = worst(report.scenarios, rid)
        if o is not None:
            by_key.setdefault(o.key, []).append(rid)
            outcomes[o.key] = o
    return [
        WorstCase(
            outcome=outcomes[key],
            requirements=tuple(ids),
            margins=tuple((rid, outcomes[key].margins.get(rid), units[rid]) for rid in ids),
            case=traced.get(key),
        )
        for key, ids in by_key.items()
    ]
