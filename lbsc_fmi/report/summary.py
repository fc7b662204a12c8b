"""The machine-readable side of a campaign report (summary.json) and the overall verdict."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from lbsc_fmi.report._json import jsonable
from lbsc_fmi.verification.results.outcomes import (
    CampaignReport,
    RequirementResult,
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
    Verdict,
)

__all__ = [
    "EXIT_CODES",
    "campaign_summary",
    "counterexamples",
    "exit_code",
    "overall_verdict",
    "verdict_line",
    "violations_text",
]


#: What ``lbsc-fmi verify`` exits with (also in its --help epilog and README).
EXIT_CODES = {
    0: "every applicable requirement PASSed (with --accept-inconclusive: none FAILed)",
    1: "a requirement FAILed (with --fail-on-violation: also any in-envelope violation, "
    "even one within its requirement's target)",
    2: "usage or configuration error (nothing verified)",
    3: "none FAILed, but some verdict is INCONCLUSIVE or NO COUNTEREXAMPLE",
}


def overall_verdict(requirements: Sequence[RequirementResult]) -> Verdict:
    """FAIL if any requirement failed, else INCONCLUSIVE if any is, else NO COUNTEREXAMPLE if
    any is (search mode), else PASS. N/A requirements are left out.

    A campaign with no applicable requirement verified nothing: INCONCLUSIVE, not PASS.
    """
    verdicts = [r.verdict for r in requirements if r.verdict != Verdict.NA]
    if Verdict.FAIL in verdicts:
        return Verdict.FAIL
    if Verdict.INCONCLUSIVE in verdicts or not verdicts:
        return Verdict.INCONCLUSIVE
    if Verdict.NO_COUNTEREXAMPLE in verdicts:
        return Verdict.NO_COUNTEREXAMPLE
    return Verdict.PASS


def exit_code(report: CampaignReport) -> int:
    """The CI gate, as the verdicts say (:class:`~lbsc_fmi.verification.results.outcomes.Gate`): 1 when
    a requirement FAILed (or, with ``fail_on_violation``, on any in-envelope violation); 0 when
    every applicable requirement PASSed; 3 otherwise (INCONCLUSIVE, NO COUNTEREXAMPLE), 0 when
    ``accept_inconclusive``."""
    verdict = overall_verdict(report.requirements)
    if verdict == Verdict.FAIL or (report.gate.fail_on_violation and report.in_envelope_violations):
        return 1
    if verdict == Verdict.PASS or report.gate.accept_inconclusive:
        return 0
    return 3


def verdict_line(report: CampaignReport) -> str:
    """One sentence on what the overall verdict rests on (the verdict itself is shown apart)."""
    verdicts = [r.verdict for r in report.requirements]
    c = report.counts()
    parts = [f"{verdicts.count(Verdict.FAIL)} of {len(verdicts)} requirements failed"]
    labels = {
        Verdict.INCONCLUSIVE: "inconclusive",
        Verdict.NO_COUNTEREXAMPLE: "without counterexample",
        Verdict.PASS: "passed",
        Verdict.NA: "not applicable (N/A)",
    }
    parts += [
        f"{verdicts.count(v)} {label}"
        for v, label in labels.items()
        if v in verdicts or v in (Verdict.INCONCLUSIVE, Verdict.PASS)
    ]
    violated = report.in_envelope_violations
    lead = ""
    if violated:
        lead = "In-envelope violations found: " + violations_text(report) + ". "
    return (
        lead
        + ", ".join(parts)
        + f"; {c['total']} scenarios: {c['failed']} failing, {c['errors']} with errors, "
        f"{c['outside_envelope']} outside the operating envelope."
    )


def violations_text(report: CampaignReport) -> str:
    """Each in-envelope violation count with what its requirement's verdict made of it."""
    verdicts = {r.id: r for r in report.requirements}
    parts = []
    for rid, k, n in report.in_envelope_violations:
        r = verdicts[rid]
        within = (
            f", within its target {r.target:g}"
            if r.verdict != Verdict.FAIL and not r.zero_tolerance
            else ""
        )
        parts.append(f"{rid} {k} of {n} ({r.verdict}{within})")
    return ", ".join(parts)


def counterexamples(report: CampaignReport) -> list[ScenarioOutcome]:
    """Every scenario that violated a requirement inside its envelope (status "failed")."""
    return [s for s in report.scenarios if s.status == ScenarioStatus.FAILED]


def campaign_summary(report: CampaignReport) -> dict[str, Any]:
    """summary.json's content (JSON-ready: NaN and infinities are already null)."""
    traced = {case.outcome.key: case.reason for case in report.traced}
    verdicts = {r.id: r for r in report.requirements}
    return jsonable(
        {
            "title": report.title,
            "mode": report.mode,
            "controller": report.controller,
            "coupling": report.coupling,
            "engine": report.engine,
            "engine_emulation": report.emulation,
            "verdict": overall_verdict(report.requirements),
            "verdict_rule": report.verdict_rule,
            "exit_code": exit_code(report),
            "exit_codes": {str(k): v for k, v in EXIT_CODES.items()},
            "gate": dataclasses.asdict(report.gate),
            "in_envelope_violations": [
                {
                    "requirement": rid,
                    "violations": k,
                    "n": n,
                    "verdict": verdicts[rid].verdict,
                    "target": verdicts[rid].target,
                    "zero_tolerance": verdicts[rid].zero_tolerance,
                }
                for rid, k, n in report.in_envelope_violations
            ],
            "requirements": [dataclasses.asdict(r) for r in report.requirements],
            "scenarios": report.counts(),
            "counterexamples": [
                {
                    "name": s.name,
                    "key": s.key,
                    "replay_command": s.replay_command,
                    "replay_file": s.replay_file,
                    "margins": s.margins,
                    "failed_requirements": [
                        k for k, v in s.verdicts.items() if v == ScenarioVerdict.FAIL
                    ],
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
