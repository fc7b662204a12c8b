"""JUnit XML for CI: one test case per requirement, read as the exit code reads the verdicts
(the report's :class:`~lbsc_fmi.verification.results.outcomes.Gate`). FAIL is a <failure>;
INCONCLUSIVE and NO COUNTEREXAMPLE are a <failure> too (with why), or <skipped> with it when
accepted (``--accept-inconclusive``); N/A is <skipped> with the reason; PASS passes. In-envelope
violations within a requirement's target are listed in its case's <system-out> (and are a
<failure> with ``--fail-on-violation``)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from lbsc_fmi.report._text import clean_text
from lbsc_fmi.report.ticks import format_number
from lbsc_fmi.verification.results.outcomes import (
    CampaignReport,
    Gate,
    RequirementResult,
    ScenarioVerdict,
    Verdict,
)

__all__ = ["junit_xml"]

_MAX_REPLAYS = 10


def _details(report: CampaignReport, req: RequirementResult) -> str:
    """The failure body: counts, bounds and the commands that replay the violating scenarios."""
    lines = [
        req.statement,
        "",
        f"violations: {req.violations} of n = {req.n}; Clopper-Pearson "
        f"{req.confidence:.0%} bounds on the violation probability: "
        f"[{format_number(req.lower_bound)}, {format_number(req.upper_bound)}], "
        f"target {format_number(req.target)}"
        + (" (zero tolerance: any violation fails)" if req.zero_tolerance else ""),
        f"worst margin: {format_number(req.worst_margin)} {req.margin_unit}",
        f"not applicable: {req.not_applicable}, outside envelope: {req.outside_envelope}, "
        f"errors: {req.errors}",
        "",
        req.evidence,
        *([f"target rationale: {req.rationale}"] if req.rationale else []),
    ]
    failing = [s for s in report.scenarios if s.verdicts.get(req.id) == ScenarioVerdict.FAIL]
    if failing:
        lines += ["", "replay:"]
        lines += [
            f"  {s.name}: {s.replay_command or '(no replay command)'}"
            for s in failing[:_MAX_REPLAYS]
        ]
        if len(failing) > _MAX_REPLAYS:
            lines.append(f"  ... and {len(failing) - _MAX_REPLAYS} more (see summary.json)")
    return clean_text("\n".join(lines))


_OPEN = (Verdict.INCONCLUSIVE, Verdict.NO_COUNTEREXAMPLE)


def _kind(req: RequirementResult, gate: Gate) -> str:
    """The JUnit kind of one requirement's test case: failure, skipped or passed."""
    if req.verdict == Verdict.FAIL or (req.verdict in _OPEN and not gate.accept_inconclusive):
        return "failure"
    if gate.fail_on_violation and req.violations:
        return "failure"
    if req.verdict == Verdict.NA or req.verdict in _OPEN:
        return "skipped"
    return "passed"


def junit_xml(report: CampaignReport) -> str:
    """The campaign's requirements as one ``<testsuite>`` (UTF-8 XML text)."""
    reqs = report.requirements
    kinds = [_kind(r, report.gate) for r in reqs]
    suite = ET.Element(
        "testsuite",
        {
            "name": clean_text(f"lbsc-fmi verification: {report.controller}"),
            "tests": str(len(reqs)),
            "failures": str(kinds.count("failure")),
            "errors": "0",
            "skipped": str(kinds.count("skipped")),
            "time": f"{sum(s.wall_time for s in report.scenarios):.3f}",
        },
    )
    props = ET.SubElement(suite, "properties")
    for name, value in (
        ("title", report.title),
        ("mode", report.mode),
        ("controller", report.controller),
        ("coupling", report.coupling),
        ("engine", report.engine),
    ):
        ET.SubElement(props, "property", {"name": name, "value": clean_text(value)})
    for req, kind in zip(reqs, kinds, strict=True):
        case = ET.SubElement(
            suite,
            "testcase",
            {"classname": "requirements", "name": clean_text(f"{req.id}: {req.title}")},
        )
        if kind == "failure":
            why = req.evidence
            if req.verdict != Verdict.FAIL and req.violations and report.gate.fail_on_violation:
                why = f"{req.violations} in-envelope violation(s) (--fail-on-violation). {why}"
            failure = ET.SubElement(
                case, "failure", {"message": clean_text(why), "type": req.verdict}
            )
            failure.text = _details(report, req)
        elif kind == "skipped":
            accepted = " (accepted)" if req.verdict in _OPEN else ""
            message = clean_text(f"{req.verdict}{accepted}: {req.evidence}")
            ET.SubElement(case, "skipped", {"message": message})
        if kind != "failure" and req.violations:  # within the target: listed, not failed
            out = ET.SubElement(case, "system-out")
            out.text = clean_text(
                f"{req.violations} in-envelope violation(s) of n = {req.n}, within the target "
                f"({req.verdict}).\n\n" + _details(report, req)
            )
    ET.indent(suite)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suite, "unicode") + "\n"
