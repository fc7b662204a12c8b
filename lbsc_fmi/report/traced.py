"""The plots of one traced case (the campaign report's and a replayed case's page): each safety
quantity with its worst margin marked (and zoomed when small), then the other signals and the
GP; every requirement the case violates marked on the plot of what it judges."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.report.figures import (
    NO_GP,
    Figure,
    bound_lines,
    gp_channels,
    gp_figure,
    phase_spans,
    reference_caption,
    signal_figure,
)
from lbsc_fmi.report.judged import GP_PLOTS, requirement_marks, worst_times
from lbsc_fmi.report.layout import ReportLayout
from lbsc_fmi.report.safety import safety_figures
from lbsc_fmi.report.svg import RequirementMark
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.verification.requirements.catalogue import Catalogue
from lbsc_fmi.verification.results.outcomes import TracedCase

__all__ = ["case_marks", "learns", "trace_figures"]

Marks = Mapping[str, Sequence[RequirementMark]]


def learns(controller: str, scenario: ScenarioBase | None) -> bool:
    """Whether ``controller`` learns a model error (has a GP); a controller this package does
    not build (or no scenario) counts as learning: its record has to say."""
    from lbsc_fmi.control.registry import make_controller

    if scenario is None:
        return True
    try:
        built = make_controller(controller, scenario)
    except (ConfigError, ValueError):
        return True
    return bool(getattr(built, "learn", True))


def case_marks(
    case: TracedCase,
    catalogue: Catalogue | None,
    layout: ReportLayout | None,
    binding: ProblemBinding | None,
    times: Mapping[str, float | None] | None = None,
) -> dict[str, list[RequirementMark]]:
    """Plotted column -> the marks of the requirements the case violates (``times``: when
    each attains its margin; None: found on the case's columns, where they suffice)."""
    if catalogue is None:
        return {}
    if times is None:
        times = worst_times(case, catalogue, binding)
    return requirement_marks(case.outcome, catalogue, layout, case.columns, times)


def _gp_figures(
    case: TracedCase, layout: ReportLayout | None, controller: str, marks: Marks
) -> list[Figure]:
    cols = case.columns
    channels = gp_channels(cols)
    if channels and not learns(controller, case.scenario):
        return [Figure("Learned model error (GP)", note=f"{controller}: {NO_GP}")]
    c_delta = layout.c_delta if layout is not None else math.nan
    c = c_delta if math.isfinite(c_delta) else None
    labels = dict(layout.channel_labels) if layout is not None else {}
    spans = phase_spans(case.outcome.scenario.get("phases") or [])
    return [
        gp_figure(
            f"GP of {labels.get(channel, channel)}: mean \u03bc and band "
            f"\u03bc \u00b1 c_\u03b4\u03c3 against the true model error",
            cols,
            channel,
            c,
            spans=spans,
            unit=layout.channel_units.get(channel, "") if layout is not None else "",
            requirements=marks.get(GP_PLOTS, ()),
        )
        for channel in channels
    ]


def trace_figures(
    case: TracedCase,
    layout: ReportLayout | None,
    controller: str,
    safety: set[str] | None = None,
    units: dict[str, str] | None = None,
    marks: Marks | None = None,
) -> list[Figure]:
    """The case's plots: each safety quantity with its worst margin marked (and zoomed when
    small), then the others (``safety``: their columns; None: the first plot, as the layout
    orders them); ``units``: column -> unit for axes the layout gave none; ``marks``: plotted
    column -> the violated requirements marked on it (:func:`case_marks`)."""
    safety = safety or set()
    units = units or {}
    marks = marks or {}
    cols = case.columns
    spans = phase_spans(case.outcome.scenario.get("phases") or [])
    run = case.outcome.controller or controller
    runs = {run: cols}
    figures: list[Figure] = []
    plots = layout.traced if layout is not None else ()
    # u_ref beside each controlled input (None: the scenario has no reference input)
    reference = layout.reference if layout is not None else None
    inputs = {spec.column for spec in layout.inputs} if layout is not None else set()
    late = case.outcome.scenario.get("coupling") == "jacobi"
    for k, spec in enumerate(plots):
        axis = spec.axis
        if "[" not in axis and spec.column in units:
            axis = f"{axis} [{units[spec.column]}]"
        mine = marks.get(spec.column, ())
        if spec.column in safety or (not safety and k == 0):
            figures += safety_figures(
                spec.title, runs, spec.column, axis, spec.lines, spans=spans, requirements=mine
            )
            continue
        hlines = bound_lines(spec.lines, [(label, label) for label in spec.lines])
        drawn = spec.column in inputs and f"u_ref_{spec.column}" in cols
        ref = reference if drawn else None
        figures.append(
            signal_figure(
                spec.title,
                runs,
                spec.column,
                axis,
                hlines=hlines,
                spans=spans,
                reference=ref,
                caption=reference_caption(ref, late=late) if ref is not None else "",
                requirements=mine,
            )
        )
    return figures + _gp_figures(case, layout, run, marks)
