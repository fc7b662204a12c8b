"""One counterexample on its own page (``lbsc-fmi replay FILE --out DIR``): the case's margins
with the time each is attained, its plots (as in the campaign report) and its data."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.report.figures import phase_spans
from lbsc_fmi.report.intervention import column_rows, intervention_rule
from lbsc_fmi.report.layout import ReportLayout
from lbsc_fmi.report.stl import signal_units, stl_formulas, stl_requirements, stl_views
from lbsc_fmi.report.traced import case_marks, trace_figures
from lbsc_fmi.verification.requirements.catalogue import Catalogue
from lbsc_fmi.verification.results.outcomes import ScenarioVerdict, TracedCase

__all__ = ["CaseMargin", "case_context", "render_case", "write_case"]


@dataclass(frozen=True)
class CaseMargin:
    id: str
    title: str
    margin: float | None
    unit: str
    verdict: str
    time: float | None  # when the margin is attained [s] (None: not one instant)
    failed_before: bool  # the replay file says it failed in the campaign
    formula: str | None = None  # an STL requirement's formula, as written


def case_context(
    case: TracedCase,
    catalogue: Catalogue,
    times: Mapping[str, float | None],
    failing: tuple[str, ...] | list[str] = (),
    *,
    source: str = "",
    layout: ReportLayout | None = None,
    engine: str = "native",
    binding: ProblemBinding | None = None,
) -> dict[str, Any]:
    """Everything ``case.html`` renders; its plots as in the campaign report (``layout``: the
    problem's, for the scenario; ``engine``: what ran the campaign's episodes; ``binding``:
    the problem, for the units of the signals an STL formula reads), and the robustness of
    every STL requirement over the run."""
    o = case.outcome
    safety = {s.column for s in layout.safety} if layout else set()
    units: dict[str, str] = {}
    for r in catalogue.requirement:
        if layout and r.monitor == "clf_decay" and r.unit:
            units[layout.clf.column] = r.unit  # the CLF's axis has no unit in the layout
    formulas = stl_formulas(catalogue)
    rows = [
        CaseMargin(
            id=r.id,
            title=r.title,
            margin=o.margins.get(r.id),
            unit=r.unit,
            verdict=o.verdicts.get(r.id, ""),
            time=times.get(r.id),
            failed_before=r.id in failing,
            formula=formulas.get(r.id),
        )
        for r in catalogue.requirement
        if r.id in o.margins or r.id in o.verdicts
    ]
    judged = {
        ScenarioVerdict.FAIL: "violated in this run",
        ScenarioVerdict.PASS: "satisfied in this run",
    }
    reasons = {
        r.id: judged.get(o.verdicts.get(r.id, ScenarioVerdict.NA), "not judged in this run")
        for r in stl_requirements(catalogue)
        if r.id in o.margins or r.id in o.verdicts
    }
    signals = signal_units(binding, layout, catalogue)
    stl = stl_views(
        catalogue,
        case.columns,
        case.scenario.control_period if case.scenario is not None else None,
        reasons,
        o.margins,
        units=signals,
        spans=phase_spans(o.scenario.get("phases") or []),
        run=o.controller,
    )
    reproduced = all(o.verdicts.get(rid) == ScenarioVerdict.FAIL for rid in failing)
    intervention = column_rows(o.controller, case.columns, layout)  # empty: no u_ref
    return {
        "case": case,
        "outcome": o,
        "margins": rows,
        "figures": trace_figures(
            case,
            layout,
            o.controller,
            safety,
            units,
            case_marks(case, catalogue, layout, binding, times),
        ),
        "stl": stl,
        "source": source,
        "coupling": o.scenario.get("coupling", "gauss-seidel"),
        "engine": engine,
        "failing": list(failing),
        "reproduced": reproduced,
        "intervention": intervention,
        "intervention_rule": intervention_rule(intervention) if intervention else "",
        "reference": layout.reference if layout is not None else None,
    }


def render_case(
    case: TracedCase, catalogue: Catalogue, times: Mapping[str, float | None], **kw: Any
) -> str:
    from lbsc_fmi.report.html import _environment

    return (
        _environment().get_template("case.html").render(case_context(case, catalogue, times, **kw))
    )


def write_case(
    case: TracedCase,
    catalogue: Catalogue,
    times: Mapping[str, float | None],
    out_dir: str | Path,
    **kw: Any,
) -> Path:
    """Write ``case.html`` into ``out_dir`` (atomically); its path."""
    path = Path(out_dir) / "case.html"
    atomic_write_text(path, render_case(case, catalogue, times, **kw))
    return path
