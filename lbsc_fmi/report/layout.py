"""What a problem's reports plot, as plain data: one :class:`PlotSpec` per signal (column,
title, axis label, the lines drawn with it), resolved for one scenario."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from lbsc_fmi.scenario.base import ScenarioBase

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding, Trace
    from lbsc_fmi.verification.results.outcomes import CampaignReport, TracedCase

__all__ = ["PlotSpec", "ReportLayout", "campaign_layout", "case_layout", "report_layout"]


@dataclass(frozen=True)
class PlotSpec:
    column: str
    title: str
    axis: str  # the y-axis label, with the unit
    lines: dict[str, float] = field(default_factory=dict)  # label -> value, drawn across
    figure: str = ""  # its title in the reproduction report (the paper's numbering), if any

    @property
    def figure_title(self) -> str:
        return self.figure or self.title


@dataclass(frozen=True)
class ReportLayout:
    """Resolved for one scenario: the reports' figures and tables of a problem."""

    problem: str
    title: str
    context: tuple[PlotSpec, ...]  # the scenario's signals (the same in every run)
    tracked: PlotSpec | None  # the tracked quantity against its reference (the MAE's); None:
    # the problem has no set-point (no tracked plot, no MAE)
    safety: tuple[PlotSpec, ...]  # each barrier's quantity against its bounds
    inputs: tuple[PlotSpec, ...]  # each controlled input against its bounds
    clf: PlotSpec
    channel_labels: dict[str, str]  # learned channel -> what it is
    c_delta: float
    bounds: dict[str, Any]  # every number the plots are judged against, for the reader
    mae_figure: str = ""  # the reproduction report's title of the per-phase MAE chart
    # the kind of the scenario's reference input u_ref (problem, signal, fmu): plotted beside
    # each input, with the filter's intervention tabled; None: the scenario has none
    reference: str | None = None
    channel_units: dict[str, str] = field(default_factory=dict)  # learned channel -> unit

    @property
    def comparison(self) -> tuple[PlotSpec, ...]:
        """The per-controller figures, in the paper's order: inputs, tracked, safety."""
        return (*self.inputs, *self._tracked, *self.safety)

    @property
    def traced(self) -> tuple[PlotSpec, ...]:
        """The figures of one traced case: safety first (what a reviewer looks for)."""
        return (*self.safety, *self._tracked, *self.inputs, self.clf)

    @property
    def signals(self) -> tuple[PlotSpec, ...]:
        """Every signal plotted (context, tracked, safety, inputs), without the CLF."""
        return (*self.context, *self._tracked, *self.safety, *self.inputs)

    @property
    def _tracked(self) -> tuple[PlotSpec, ...]:
        return (self.tracked,) if self.tracked is not None else ()


def _spec(binding: ProblemBinding, trace: Trace, scenario: ScenarioBase, what: str) -> PlotSpec:
    lines = dict(trace.lines(scenario))
    title = f"{trace.label} {what}".strip() if lines else trace.label
    name = trace.column
    if name.startswith("true_"):  # a derived column: the barrier on the true state
        name = f"{name.removeprefix('true_')} (true state)"
    axis = f"{name} [{trace.unit}]" if trace.unit else name
    figure = binding.figure_titles.get(trace.column, "")
    return PlotSpec(trace.column, title, axis, lines, figure)


def _input_trace(name: str, description: str, unit: str | None, bounds: dict[str, float]) -> Trace:
    from lbsc_fmi.binding.model import Trace

    return Trace(name, description or f"input {name}", unit or "", lambda scenario: bounds)


def report_layout(binding: ProblemBinding, scenario: ScenarioBase) -> ReportLayout:

    problem = binding.control_problem(scenario)
    lines = binding.trace_lines(scenario)
    inputs = [
        _spec(
            binding,
            _input_trace(u.name, u.description, u.unit, lines[u.name]),
            scenario,
            "against its bounds",
        )
        for u in binding.inputs
    ]
    clf = problem.clf
    bounds: dict[str, Any] = {
        trace.column: dict(trace.lines(scenario)) for trace in binding.plotted_traces
    }
    bounds.update({u.name: lines[u.name] for u in binding.inputs})
    bounds["c_delta"] = scenario.design.gp.c_delta
    return ReportLayout(
        problem=binding.name,
        title=binding.report_title or f"lbsc-fmi: {binding.title}",
        context=tuple(_spec(binding, t, scenario, "") for t in binding.context_traces),
        tracked=(
            _spec(binding, binding.tracked, scenario, "against its reference")
            if binding.tracked is not None
            else None
        ),
        safety=tuple(
            _spec(binding, t, scenario, "against its bounds") for t in binding.safety_traces
        ),
        inputs=tuple(inputs),
        clf=PlotSpec(clf.name, f"Lyapunov function {clf.name}", clf.name),
        channel_labels={ch: binding.channel_labels.get(ch, ch) for ch in problem.channel_names},
        channel_units={ch: binding.channel_units.get(ch, "") for ch in problem.channel_names},
        c_delta=scenario.design.gp.c_delta,
        bounds=bounds,
        mae_figure=binding.figure_titles.get("mae", ""),
        reference=_reference_kind(scenario),
    )


def _reference_kind(scenario: ScenarioBase) -> str | None:
    reference = scenario.reference_input
    return str(reference.kind) if reference is not None and reference.active else None


def campaign_layout(report: CampaignReport) -> ReportLayout | None:
    """The layout of a campaign's report: its problem's, for its base scenario (None: the
    report names no problem)."""
    if report.binding is None or report.base is None:
        return None
    return report_layout(report.binding, report.base)


def case_layout(binding: ProblemBinding | None, case: TracedCase) -> ReportLayout | None:
    """The layout of one traced case: the bounds of its own scenario (None: unknown)."""
    if binding is None or case.scenario is None:
        return None
    return report_layout(binding, case.scenario)
