"""Which plot of a traced case judges each requirement, and the marks its violations get
there: a violated requirement's worst instant, labelled with its id and margin, on the plot of
the signal its monitor reads (a barrier on its safety quantity, the CLF decay on V, a comfort
or input requirement on its signal, else on the input, GP coverage on the GP plots)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.report._units import pretty_unit
from lbsc_fmi.report.layout import ReportLayout
from lbsc_fmi.report.margins import bound_pair, format_time, worst_point
from lbsc_fmi.report.svg import RequirementMark
from lbsc_fmi.report.ticks import format_number
from lbsc_fmi.verification.requirements.catalogue import Catalogue, Requirement
from lbsc_fmi.verification.requirements.monitors import MONITORS, worst_time
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome, ScenarioVerdict, TracedCase

__all__ = ["GP_PLOTS", "judged_column", "requirement_marks", "worst_times"]

#: the key of the GP plots (one per learned channel) in :func:`requirement_marks`
GP_PLOTS = "gp"

Marks = dict[str, list[RequirementMark]]


def _barrier(req: Requirement, layout: ReportLayout) -> str | None:
    safety = [s.column for s in layout.safety]
    name = str(getattr(req.params, "barrier", ""))
    own = [c for c in (name, f"true_{name}") if c in safety]
    return own[0] if own else (safety[0] if safety else None)  # a barrier on the quantity


def _signal(req: Requirement, layout: ReportLayout) -> str | None:
    signal = getattr(req.params, "signal", None) or getattr(req.params, "input", None)
    if signal in {s.column for s in layout.traced}:
        return str(signal)
    return layout.inputs[0].column if layout.inputs else None  # what the controller decided


def _first_input(req: Requirement, layout: ReportLayout) -> str | None:
    return layout.inputs[0].column if layout.inputs else None


#: monitor -> the plotted column it judges (STL requirements draw their own robustness;
#: timing requirements judge the machine, no signal)
_JUDGES: dict[str, Callable[[Requirement, ReportLayout], str | None]] = {
    "barrier": _barrier,
    "clf_decay": lambda req, layout: layout.clf.column,
    "jerk": _signal,
    "acceleration": _signal,
    "input_jumps": _signal,
    "input_bounds": _first_input,
    "gp_coverage": lambda req, layout: GP_PLOTS,
}


def judged_column(req: Requirement, layout: ReportLayout) -> str | None:
    """The column of the plot that shows what ``req`` judges (:data:`GP_PLOTS`: the GP
    plots; None: no plot does)."""
    judge = _JUDGES.get(req.monitor)
    return judge(req, layout) if judge is not None else None


def worst_times(
    case: TracedCase, catalogue: Catalogue, binding: ProblemBinding | None
) -> dict[str, float | None]:
    """When each requirement the case violates attains its margin, as its monitor finds it on
    the case's columns; left out where they lack what the monitor reads (a campaign keeps
    only the plotted columns)."""
    cols, o = case.columns, case.outcome
    if binding is None or case.scenario is None or "time" not in cols or not cols["time"]:
        return {}
    names = ["time", *(k for k in cols if k != "time")]
    n = min(len(cols[k]) for k in names)
    traj = Trajectory(names, n)
    traj.data[:] = np.column_stack([np.asarray(cols[k][:n], dtype=np.float64) for k in names])
    traj.n = n
    times: dict[str, float | None] = {}
    for req in catalogue.requirement:
        if o.verdicts.get(req.id) == ScenarioVerdict.FAIL:
            try:
                times[req.id] = worst_time(req, traj, case.scenario, binding)
            except (KeyError, IndexError, ValueError, ConfigError):
                continue  # a column the monitor reads was not kept
    return times


def _barrier_time(
    margin: float, layout: ReportLayout, column: str, cols: Mapping[str, Any]
) -> float | None:
    """The instant of a barrier's margin read off its plotted quantity: the bound (of the
    plot's lower and upper) whose worst margin is the requirement's."""
    spec = next(s for s in layout.safety if s.column == column)
    lower, upper = bound_pair(spec.lines)
    found = [
        w
        for lo, hi in ((lower, None), (None, upper))
        if (lo, hi) != (None, None)
        and (w := worst_point({"": cols}, column, lo, hi)) is not None
        and w.margin is not None
    ]
    best = min(found, key=lambda w: abs((w.margin or 0.0) - margin), default=None)
    return best.time if best is not None else None


def _label(ids: list[str], req: Requirement, margin: float, t: float | None) -> str:
    value = f"{', '.join(ids)} violated: {format_number(margin)} {pretty_unit(req.unit, '')}"
    if t is not None:
        return f"{value.strip()} at t = {format_time(t)} s"
    if MONITORS[req.monitor].worst is None:
        return f"{value.strip()} (over the run)"  # no one instant: a fraction of the run
    return f"{value.strip()} (its instant: see the replay)"


def requirement_marks(
    outcome: ScenarioOutcome,
    catalogue: Catalogue | None,
    layout: ReportLayout | None,
    columns: Mapping[str, Any],
    times: Mapping[str, float | None],
) -> Marks:
    """Plotted column -> the marks of the requirements ``outcome`` violates that it judges
    (``times``: when each attains its margin, where known); requirements with the same
    worst instant and margin on one plot (SAF-H1 and SAF-H1-R) share one mark."""
    marks: Marks = {}
    if catalogue is None or layout is None:
        return marks
    for req in catalogue.requirement:
        margin = outcome.margins.get(req.id)
        column = judged_column(req, layout)
        if outcome.verdicts.get(req.id) != ScenarioVerdict.FAIL or margin is None or not column:
            continue
        t = times.get(req.id)
        if t is None and req.monitor == "barrier":
            t = _barrier_time(margin, layout, column, columns)
        here = marks.setdefault(column, [])
        same = next((k for k, m in enumerate(here) if (m.x, m.margin) == (t, margin)), None)
        ids = [req.id] if same is None else [*here[same].requirement.split(), req.id]
        mark = RequirementMark(" ".join(ids), t, margin, _label(ids, req, margin, t))
        if same is None:
            here.append(mark)
        else:
            here[same] = mark
    return marks
