"""What a campaign found: the outcomes and the report (:mod:`.outcomes`), stored durably
(:mod:`.store`), judged (:mod:`.stats`, :mod:`.verdicts`), compared across controllers
(:mod:`.comparison`), with provenance, kept traces and replay files."""

from __future__ import annotations

from lbsc_fmi.verification.results.outcomes import (
    JUDGED,
    VERDICT_RULE,
    CampaignReport,
    ControllerComparison,
    Gate,
    RequirementResult,
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
    TracedCase,
    Verdict,
)

__all__ = [
    "JUDGED",
    "VERDICT_RULE",
    "CampaignReport",
    "ControllerComparison",
    "Gate",
    "RequirementResult",
    "ScenarioOutcome",
    "ScenarioStatus",
    "ScenarioVerdict",
    "TracedCase",
    "Verdict",
]
