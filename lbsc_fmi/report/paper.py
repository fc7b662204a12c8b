"""The reproduction report's data: one :class:`PaperRun` per controller on a problem's
scenario, and what the template shows (for the paper's benchmark, its Fig. 2-4 panels and
tables), laid out by the problem's :class:`~lbsc_fmi.report.layout.ReportLayout`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.binding.analysis import AnalysisSection
from lbsc_fmi.master.summary import PhaseSummary, Range, RunSummary
from lbsc_fmi.report._json import jsonable
from lbsc_fmi.report.analysis import analysis_views
from lbsc_fmi.report.claims import ClaimRow, claim_rows, claims_summary
from lbsc_fmi.report.comfort import comfort_rows, comfort_spec, comfort_summary
from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.figures import (
    Figure,
    bound_lines,
    gp_channels,
    gp_figure,
    reference_caption,
    signal_figure,
)
from lbsc_fmi.report.intervention import intervention_rule, summary_rows
from lbsc_fmi.report.layout import PlotSpec, ReportLayout
from lbsc_fmi.report.safety import panel_figure, safety_figures
from lbsc_fmi.report.svg import BarSeries, Span, bar_chart

__all__ = [
    "ClaimRow",
    "PaperRun",
    "mae_label",
    "paper_context",
    "paper_summary",
]

Columns = Mapping[str, Sequence[float]]

DEFAULT_GP_CONTROLLER = "lbsc-paper"  # Fig. 3 shows the paper's LBSC


@dataclass(frozen=True)
class PaperRun:
    """One controller's episode on the scenario: the master's recorded columns (time, the
    plant's outputs, the inputs, V, mu/sigma/error per learned channel, ...) and its run
    summary (phases with MAE, safety ranges, violation steps, GP coverage, compute times)."""

    controller: str
    columns: dict[str, list[float]]
    summary: RunSummary


@dataclass(frozen=True)
class PhaseRow:
    controller: str
    phase: str
    t_start: float | None
    t_end: float | None
    mae: float | None
    ranges: list[tuple[float | None, float | None]]  # (min, max) per safety quantity
    violation_steps: int | None


@dataclass(frozen=True)
class RunRow:
    controller: str
    status: str
    step_median_ms: float | None
    step_p99_ms: float | None
    qp_median_ms: float | None
    qp_p99_ms: float | None
    coverage: dict[str, float | None]


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _int(value: Any) -> int | None:
    return int(value) if isinstance(value, int | float) and math.isfinite(value) else None


def _ms(value: float | None) -> float | None:
    value = _num(value)
    return value / 1000.0 if value is not None else None


def _finite_any(cols: Mapping[str, Sequence[float]], name: str) -> bool:
    return name in cols and bool(np.isfinite(as_array(cols[name])).any())


def _gp_run(runs: Mapping[str, PaperRun], wanted: str | None) -> PaperRun | None:
    """The run whose GP is plotted: ``wanted``, else LBSC, else the first that predicted
    anything."""
    if wanted is not None:
        return runs.get(wanted)
    if DEFAULT_GP_CONTROLLER in runs:
        return runs[DEFAULT_GP_CONTROLLER]
    for run in runs.values():
        if any(_finite_any(run.columns, f"mu_{ch}") for ch in gp_channels(run.columns)):
            return run
    return None


def _ranges(
    ranges: Mapping[str, Range], columns: Sequence[str]
) -> list[tuple[float | None, float | None]]:
    found = [ranges.get(c) for c in columns]
    return [(_num(r.min), _num(r.max)) if r else (None, None) for r in found]


def _spans(phases: Sequence[PhaseSummary]) -> list[Span]:
    return [Span(float(p.t_start), float(p.t_end), p.name) for p in phases]


def _phase_rows(runs: Mapping[str, PaperRun], safety: Sequence[str]) -> list[PhaseRow]:
    """Per controller its phases, then a whole-episode row."""
    rows = []
    for name, run in runs.items():
        phases = run.summary.phases
        for p in phases:
            rows.append(
                PhaseRow(
                    controller=name,
                    phase=p.name,
                    t_start=_num(p.t_start),
                    t_end=_num(p.t_end),
                    mae=_num(p.mae),
                    ranges=_ranges(p.ranges, safety),
                    violation_steps=_int(p.safety_violation_steps),
                )
            )
        s = run.summary
        rows.append(
            PhaseRow(
                controller=name,
                phase="whole episode",
                t_start=_num(phases[0].t_start) if phases else None,
                t_end=_num(phases[-1].t_end) if phases else None,
                mae=_num(s.mae),
                ranges=_ranges(s.ranges, safety),
                violation_steps=_int(s.safety_violation_steps),
            )
        )
    return rows


def _run_rows(runs: Mapping[str, PaperRun]) -> list[RunRow]:
    rows = []
    for name, run in runs.items():
        s = run.summary
        step, qp = s.step_time_us, s.qp_time_us
        rows.append(
            RunRow(
                controller=name,
                status=str(s.status),
                step_median_ms=_ms(step.median),
                step_p99_ms=_ms(step.p99),
                qp_median_ms=_ms(qp.median),
                qp_p99_ms=_ms(qp.p99),
                coverage={str(k): _num(v) for k, v in s.gp_coverage.items()},
            )
        )
    return rows


def _mae_chart(
    runs: Mapping[str, PaperRun], styles: Mapping[str, int], layout: ReportLayout
) -> Figure | None:
    """The per-phase MAE bars (None: the problem has no set-point, so no MAE)."""
    tracked = layout.tracked
    if tracked is None:
        return None
    reference = ", ".join(tracked.lines) or "its reference"
    title = layout.mae_figure or f"MAE of {tracked.column} against {reference} per phase"
    phases: list[str] = []
    for run in runs.values():
        for p in run.summary.phases:
            if p.name not in phases:
                phases.append(p.name)
    if not phases:
        return Figure(title, note="No run summary has phases; no MAE to chart.")
    bars = []
    for name, run in runs.items():
        by_phase = {p.name: _num(p.mae) for p in run.summary.phases}
        bars.append(BarSeries(name, [by_phase.get(ph) for ph in phases], styles[name]))
    svg = bar_chart(phases, bars, title=title, y_label=f"MAE {mae_label(layout)}")
    return Figure(title, svg=svg, caption="Mean absolute tracking error (paper eq. 24), per phase.")


def mae_label(layout: ReportLayout) -> str:
    """``|tracked − reference| [unit]``: what the MAE measures, with the unit ("": the
    problem has no set-point)."""
    tracked = layout.tracked
    if tracked is None:
        return ""
    reference = next(iter(tracked.lines), "reference")
    unit = tracked.axis[tracked.axis.find("[") :] if "[" in tracked.axis else ""
    return f"|{tracked.column} \u2212 {reference}| {unit}".strip()


def _spec_figure(
    spec: PlotSpec, runs: Mapping[str, Columns], spans: Any, styles: Mapping[str, int] | None
) -> Figure:
    hlines = bound_lines(spec.lines, [(label, label) for label in spec.lines])
    return signal_figure(
        spec.figure_title, runs, spec.column, spec.axis, hlines=hlines, spans=spans, styles=styles
    )


def paper_context(
    runs: Mapping[str, PaperRun],
    *,
    layout: ReportLayout,
    claims: Sequence[Mapping[str, Any]],
    provenance: Mapping[str, Any],
    gp_controller: str | None,
    analysis: Sequence[AnalysisSection] = (),
) -> dict[str, Any]:
    """Everything ``paper.html`` renders; ``analysis``: the problem's own sections (shown
    under "Linear analysis (python-control)")."""
    styles = {name: i for i, name in enumerate(runs)}
    first = next(iter(runs.values()), None)
    spans = _spans(first.summary.phases) if first else []
    columns = {name: run.columns for name, run in runs.items()}
    road = {"": first.columns} if first else {}  # one unlabelled series: no legend
    notes: list[str] = []

    inputs = [_spec_figure(spec, road, spans, None) for spec in layout.context]
    if first is not None and len(runs) > 1 and inputs:
        notes.append(
            f"The scenario's signals are shown for the {first.controller} run; "
            "they are the same in every run."
        )

    gp_figures: list[Figure] = []
    gp_run = _gp_run(runs, gp_controller)
    if gp_run is None:
        gp_figures.append(
            Figure("GP", note=f"No run of {gp_controller or 'a GP controller'}; no GP to plot.")
        )
    else:
        for channel in gp_channels(gp_run.columns):
            label = layout.channel_labels.get(channel, channel)
            gp_figures.append(
                gp_figure(
                    f"{label}: GP mean \u03bc and band \u03bc \u00b1 "
                    f"c_\u03b4\u03c3 ({gp_run.controller}) against the true model error",
                    gp_run.columns,
                    channel,
                    layout.c_delta,
                    spans=spans,
                    unit=layout.channel_units.get(channel, ""),
                )
            )
        if not gp_figures:
            gp_figures.append(Figure("GP", note=f"The {gp_run.controller} run recorded no GP."))

    comparison: list[Figure] = []
    reference = layout.reference  # u_ref drawn beside each input (None: no reference input)
    late = provenance.get("coupling") == "jacobi"
    for spec in layout.inputs:  # the runs' inputs hide each other in one plot: one panel each
        hlines = bound_lines(spec.lines, [(label, label) for label in spec.lines])
        comparison.append(
            panel_figure(
                spec.figure_title,
                columns,
                spec.column,
                spec.axis,
                hlines=hlines,
                spans=spans,
                styles=styles,
                caption=reference_caption(reference, late=late) if reference else "",
                reference=reference,
            )
        )
    if layout.tracked is not None:
        comparison.append(_spec_figure(layout.tracked, columns, spans, styles))
    for spec in layout.safety:
        comparison += safety_figures(
            spec.figure_title,
            columns,
            spec.column,
            spec.axis,
            spec.lines,
            spans=spans,
            styles=styles,
        )
    mae_chart = _mae_chart(runs, styles, layout)
    if mae_chart is not None:
        comparison.append(mae_chart)
    channels = list(dict.fromkeys(ch for r in _run_rows(runs) for ch in r.coverage))
    intervention = summary_rows({name: run.summary for name, run in runs.items()}, columns)
    safety = [spec.column for spec in layout.safety]
    comfort = comfort_spec(layout.problem)
    return {
        "title": layout.title,
        "layout": layout,
        "mae_label": mae_label(layout),
        "tracking": layout.tracked is not None,  # a set-point: MAE columns and chart
        "runs": runs,
        "bounds": layout.bounds,
        "claims": claim_rows(claims),
        "claims_summary": claims_summary(claims),
        "provenance": provenance,
        "coupling": provenance.get("coupling"),  # the master's, as the provenance states it
        "inputs_figures": inputs,
        "gp_figures": gp_figures,
        "comparison_figures": comparison,
        "phase_rows": _phase_rows(runs, safety),
        # the filter's departure from u_ref per controller and input (empty: no reference)
        "intervention_rows": intervention,
        "intervention_rule": intervention_rule(intervention) if intervention else "",
        "reference": reference,
        "comfort": comfort,
        "comfort_rows": comfort_rows(runs, comfort),
        "run_rows": _run_rows(runs),
        "coverage_channels": channels,
        "analysis": analysis_views(analysis),
        "notes": notes,
    }


def paper_summary(
    runs: Mapping[str, PaperRun],
    *,
    layout: ReportLayout,
    claims: Sequence[Mapping[str, Any]],
    provenance: Mapping[str, Any],
    analysis: Sequence[AnalysisSection] = (),
) -> dict[str, Any]:
    """The reproduction report's summary.json content (JSON-ready); the analysis sections
    without their figures."""
    spec = comfort_spec(layout.problem)
    return jsonable(
        {
            "title": layout.title,
            "problem": layout.problem,
            "controllers": {name: run.summary.to_dict() for name, run in runs.items()},
            "claims": list(claims),
            "bounds": layout.bounds,
            "provenance": provenance,
            "comfort": comfort_summary(comfort_rows(runs, spec), spec),
            "analysis": [
                {
                    "title": s.title,
                    "text": s.text,
                    "table_header": list(s.table_header),
                    "table_rows": [list(row) for row in s.table_rows],
                }
                for s in analysis
            ],
        }
    )
