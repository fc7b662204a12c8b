"""The machine-readable side of a campaign report (summary.json) and the overall verdict."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from lbsc_fmi.report._json import jsonable
from lbsc_fmi.verification.results import (
    CampaignReport,
    RequirementResult,
    ScenarioOutcome,
    Verdict,
)

__all__ = [
    "campaign_summary",
    "counterexamples",
    "overall_verdict",
    "verdict_line",
]


def overall_verdict(requirements: Sequence[RequirementResult]) -> Verdict:
    """FAIL if any requirement failed, else INCONCLUSIVE if any is, else PASS.

    A campaign with no requirement at all verified nothing: INCONCLUSIVE, not PASS.
    """
    verdicts = [r.verdict for r in requirements]
    if "FAIL" in verdicts:
        return "FAIL"
    if "INCONCLUSIVE" in verdicts or not verdicts:
        return "INCONCLUSIVE"
    return "PASS"


def verdict_line(report: CampaignReport) -> str:
    """One sentence on what the overall verdict rests on (the verdict itself is shown apart)."""
    verdicts = [r.verdict for r in report.requirements]
    c = report.counts()
    return (
        f"{verdicts.count('FAIL')} of {len(verdicts)} requirements failed, "
        f"{verdicts.count('INCONCLUSIVE')} inconclusive, {verdicts.count('PASS')} passed; "
        f"{c['total']} scenarios: {c['failed']} failing, {c['errors']} with errors, "
        f"{c['outside_envelope']} outside the operating envelope."
    )


def counterexamples(report: CampaignReport) -> list[ScenarioOutcome]:
    """Every scenario that violated a requirement inside its envelope (status "failed")."""
    return [s for s in report.scenarios if s.status == "failed"]


def campaign_summary(report: CampaignReport) -> dict[str, Any]:
    """summary.json's content (JSON-ready: NaN and infinities are already null)."""
    traced = {case.outcome.key: case.reason for case in report.traced}
    return jsonable(
        {
            "title": report.title,
            "mode": report.mode,
            "controller": report.controller,
            "verdict": overall_verdict(report.requirements),
            "requirements": [dataclasses.asdict(r) for r in report.requirements],
            "scenarios": report.counts(),
            "counterexamples": [
                {
                    "name": s.name,
                    "key": s.key,
                    "replay_command": s.replay_command,
                    "replay_file": s.replay_file,
                    "margins": s.margins,
                    "failed_requirements": [k for k, v in s.verdicts.items() if v == "fail"],
                    "traced": traced.get(s.key),
                }
                for s in counterexamples(report)
            ],
            "traced": [
                {
                    "name": c.outcome.name,
                    "key": c.outcome.key,
                    "status": c.outcome.status,
                    "reason": c.reason,
                }
                for c in report.traced
            ],
            "comparison": [dataclasses.asdict(c) for c in report.comparison],
            "provenance": report.provenance,
            "notes": list(report.notes),
        }
    )
