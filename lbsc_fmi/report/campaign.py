"""What the campaign template shows, computed from a :class:`CampaignReport`: requirement rows,
traced cases with their figures, the compact scenario table."""

from __future__ import annotations

import dataclasses
import posixpath
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import quote, urlsplit

from lbsc_fmi.report._units import pretty_unit
from lbsc_fmi.report.figures import Figure, phase_spans
from lbsc_fmi.report.intervention import InterventionRow, column_rows, intervention_rule
from lbsc_fmi.report.layout import campaign_layout, case_layout
from lbsc_fmi.report.paper import mae_label
from lbsc_fmi.report.stl import StlView, signal_units, stl_requirements, stl_views
from lbsc_fmi.report.summary import exit_code, overall_verdict, verdict_line
from lbsc_fmi.report.traced import case_marks, trace_figures
from lbsc_fmi.report.worst_cases import MAX_TRACED, worst_cases
from lbsc_fmi.verification.campaign.tracing import JudgedCase, worst
from lbsc_fmi.verification.requirements.catalogue import Catalogue
from lbsc_fmi.verification.results.outcomes import (
    CampaignReport,
    RequirementResult,
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
    TracedCase,
)

__all__ = ["MarginRow", "ScenarioRow", "TracedView", "campaign_context", "relative_href"]

_STATUS_ORDER = {
    ScenarioStatus.FAILED: 0,
    ScenarioStatus.ERROR: 1,
    ScenarioStatus.OUTSIDE_ENVELOPE: 2,
    ScenarioStatus.PASSED: 3,
}


@dataclass(frozen=True)
class MarginRow:
    id: str
    title: str
    margin: float | None
    unit: str
    verdict: str

    @property
    def unit_text(self) -> str:
        return pretty_unit(self.unit, "(fraction)")


@dataclass(frozen=True)
class TracedView:
    number: int
    reason: str
    outcome: ScenarioOutcome
    margins: list[MarginRow]
    replay_href: str | None
    figures: list[Figure]
    stl: list[StlView] = dataclasses.field(default_factory=list)  # its STL requirements
    # its departure from the reference input per controlled input (empty: no reference)
    intervention: list[InterventionRow] = dataclasses.field(default_factory=list)
    reference: str | None = None  # the reference input's kind
    intervention_rule: str = ""  # what counts as an intervention


@dataclass(frozen=True)
class ScenarioRow:
    index: int | None
    name: str
    status: ScenarioStatus
    margins: list[float | None]  # one per requirement, in the requirements' order
    failed: list[bool]
    envelope_violations: tuple[str, ...]
    error_head: str
    error: str | None


def relative_href(path: str | None) -> str | None:
    """A link target for a replay file, only if it is a relative path (no scheme, no host,
    not absolute): the report must not point anywhere but next to itself."""
    if not path:
        return None
    posix = path.replace("\\", "/")
    parts = urlsplit(posix)
    if parts.scheme or parts.netloc or posix.startswith("/") or ":" in posix.split("/")[0]:
        return None
    return quote(posixpath.normpath(posix), safe="/._-~")


def _margin_rows(outcome: ScenarioOutcome, reqs: dict[str, RequirementResult]) -> list[MarginRow]:
    ids = list(reqs) + [k for k in outcome.margins if k not in reqs]
    rows = []
    for rid in ids:
        if rid not in outcome.margins and rid not in outcome.verdicts:
            continue
        req = reqs.get(rid)
        margin = outcome.margins.get(rid)
        rows.append(
            MarginRow(
                id=rid,
                title=req.title if req else "",
                margin=margin,
                unit=req.margin_unit if req else "",
                verdict=outcome.verdicts.get(rid, ""),
            )
        )
    return rows


def case_catalogue(case: TracedCase) -> Catalogue | None:
    """The catalogue that judged a traced case (None: not known)."""
    return case.catalogue if isinstance(case, JudgedCase) else None


def _stl_reasons(
    case: TracedCase, catalogue: Catalogue | None, outcomes: Sequence[ScenarioOutcome]
) -> dict[str, str]:
    """The STL requirements drawn for a case (id -> why): those it has the campaign's smallest
    margin of (as the traced cases are chosen) and those it violates."""
    o = case.outcome
    reasons = {}
    for r in stl_requirements(catalogue):
        failed = o.verdicts.get(r.id) == ScenarioVerdict.FAIL
        least = worst(outcomes, r.id)
        if least is not None and least.key == o.key:
            kind = "violated here" if failed else "satisfied"
            reasons[r.id] = f"the smallest margin of {r.id} in the campaign ({kind})"
        elif failed:
            reasons[r.id] = f"this scenario violates {r.id}"
    return reasons


def _case_stl(
    case: TracedCase,
    catalogue: Catalogue | None,
    outcomes: Sequence[ScenarioOutcome],
    units: dict[str, str],
    controller: str,
) -> list[StlView]:
    catalogue = case_catalogue(case) or catalogue
    return stl_views(
        catalogue,
        case.columns,
        case.scenario.control_period if case.scenario is not None else None,
        _stl_reasons(case, catalogue, outcomes),
        case.outcome.margins,
        units=units,
        spans=phase_spans(case.outcome.scenario.get("phases") or []),
        run=case.outcome.controller or controller,
    )


def _scenario_row(outcome: ScenarioOutcome, ids: list[str]) -> ScenarioRow:
    error = outcome.error
    head = error.strip().splitlines()[0] if error and error.strip() else ""
    if len(head) > 160:
        head = head[:157] + "..."
    return ScenarioRow(
        index=outcome.index,
        name=outcome.name,
        status=outcome.status,
        margins=[outcome.margins.get(rid) for rid in ids],
        failed=[outcome.verdicts.get(rid) == ScenarioVerdict.FAIL for rid in ids],
        envelope_violations=outcome.envelope_violations,
        error_head=head,
        error=error if error and error.strip() != head else None,
    )


def _sort_key(row: ScenarioRow) -> tuple[int, int]:
    # Margins of different requirements have different units: no common "worst" to sort by.
    return _STATUS_ORDER.get(row.status, 4), row.index if row.index is not None else 0


def _traced_view(
    number: int,
    case: TracedCase,
    report: CampaignReport,
    reqs: dict[str, RequirementResult],
    safety: set[str],
    units: dict[str, str],
    catalogue: Catalogue | None,
    signals: dict[str, str],
) -> TracedView:
    layout = case_layout(report.binding, case)
    controller = case.outcome.controller or report.controller
    rows = column_rows(controller, case.columns, layout)
    marks = case_marks(case, case_catalogue(case) or catalogue, layout, report.binding)
    return TracedView(
        number=number,
        reason=case.reason,
        outcome=case.outcome,
        margins=_margin_rows(case.outcome, reqs),
        replay_href=relative_href(case.outcome.replay_file),
        figures=trace_figures(case, layout, report.controller, safety, units, marks),
        stl=_case_stl(case, catalogue, report.scenarios, signals, report.controller),
        intervention=rows,
        reference=layout.reference if layout is not None else None,
        intervention_rule=intervention_rule(rows) if rows else "",
    )


def campaign_context(report: CampaignReport) -> dict[str, Any]:
    """Everything ``campaign.html`` renders."""
    reqs = {r.id: r for r in report.requirements}
    layout = campaign_layout(report)
    safety = {s.column for s in layout.safety} if layout else set()
    # The CLF has no unit in the layout; its decay requirement's margin is in V's unit.
    units = {}
    for r in report.requirements:
        if layout and r.monitor == "clf_decay" and r.margin_unit:
            units[layout.clf.column] = r.margin_unit
    catalogue = next(filter(None, map(case_catalogue, report.traced)), None)
    signals = signal_units(report.binding, layout, catalogue)
    traced = [
        _traced_view(i, case, report, reqs, safety, units, catalogue, signals)
        for i, case in enumerate(report.traced, start=1)
    ]
    ids = list(reqs)
    rows = sorted((_scenario_row(s, ids) for s in report.scenarios), key=_sort_key)
    return {
        "report": report,
        "verdict": overall_verdict(report.requirements),
        "verdict_line": verdict_line(report),
        "exit_code": exit_code(report),
        "requirement_by_id": reqs,
        "formulas": {r.id: r.formula for r in report.requirements if r.formula},
        "counts": report.counts(),
        "traced": traced,
        "scenario_rows": rows,
        "worst_cases": worst_cases(report),
        "max_traced": MAX_TRACED,
        "mae_label": mae_label(layout) if layout else "",
        # a set-point (an MAE column): the problem's, else whether any controller has an MAE
        "tracking": (
            layout.tracked is not None
            if layout
            else any(c.mae is not None for c in report.comparison)
        ),
    }
