"""The "Filter intervention" table of the reports: per controller and controlled input, how
often and how much the decided input departed from the scenario's reference input u_ref
(the run summary's :class:`~lbsc_fmi.master.summary.Intervention`, or, for a traced case, the
same figures from its record's ``intervention_<input>`` columns). Empty without a reference
input: the reports then show no such table."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lbsc_fmi.control.base import QpStatus
from lbsc_fmi.master.intervention import ACTIVE_TOLERANCE, InputIntervention, input_intervention
from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.margins import axis_unit
from lbsc_fmi.report.ticks import format_number

if TYPE_CHECKING:
    from lbsc_fmi.master.summary import RunSummary
    from lbsc_fmi.report.layout import ReportLayout

__all__ = [
    "InterventionRow",
    "column_rows",
    "filters",
    "intervention_rule",
    "summary_rows",
]


@dataclass(frozen=True)
class InterventionRow:
    controller: str
    input: str
    unit: str
    active_fraction: float | None  # of the steps with |u - u_ref| > tolerance
    mean_abs: float | None  # mean |u - u_ref| [unit]
    max_abs: float | None  # the largest [unit]
    t_max: float | None  # when [s] (None: never active)
    tolerance: float  # [unit]
    filters: bool = True  # the controller solved a QP (False: gpas, which ignores u_ref)


def _row(controller: str, name: str, i: InputIntervention, filters: bool) -> InterventionRow:
    return InterventionRow(
        controller=controller,
        input=name,
        unit=i.unit,
        active_fraction=i.active_fraction,
        mean_abs=i.mean_abs,
        max_abs=i.max_abs,
        t_max=i.t_max,
        tolerance=i.tolerance,
        filters=filters,
    )


def filters(columns: Mapping[str, Sequence[float]]) -> bool:
    """Whether the run's controller filtered u_ref: it solved a QP at some step (its
    ``qp_status`` is not NO_QP throughout; gpas, an MPC, records u_ref but ignores it)."""
    recorded = columns.get("qp_status")
    if recorded is None:
        return True
    codes = as_array(recorded)
    return not (len(codes) and bool(np.all(codes == QpStatus.NO_QP)))


def summary_rows(
    summaries: Mapping[str, RunSummary],
    columns: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
) -> list[InterventionRow]:
    """A row per controller (in order) and controlled input, from the runs' summaries (none
    for a run without a reference input); ``columns``: each run's record, to tell whether its
    controller filtered u_ref (:func:`filters`)."""
    rows = []
    for controller, s in summaries.items():
        if s.intervention is not None:
            qp = filters((columns or {}).get(controller, {}))
            rows += [_row(controller, n, i, qp) for n, i in s.intervention.inputs.items()]
    return rows


def column_rows(
    controller: str, columns: Mapping[str, Sequence[float]], layout: ReportLayout | None
) -> list[InterventionRow]:
    """The rows of one run from its recorded columns (a traced case): each input of the
    layout with an ``intervention_<input>`` column, when the scenario has a reference input;
    the input's bounds from the layout's lines (``min``/``max``)."""
    if layout is None or layout.reference is None or "time" not in columns:
        return []
    rows = []
    t = as_array(columns["time"])
    for spec in layout.inputs:
        change = columns.get(f"intervention_{spec.column}")
        if change is None:
            continue
        u_ref = columns.get(f"u_ref_{spec.column}")
        figures = input_intervention(
            t,
            as_array(change),
            float(spec.lines.get("min", -math.inf)),
            float(spec.lines.get("max", math.inf)),
            as_array(u_ref) if u_ref is not None else np.zeros(len(change)),
            axis_unit(spec.axis),
        )
        rows.append(_row(controller, spec.column, figures, filters(columns)))
    return rows


def intervention_rule(rows: Sequence[InterventionRow]) -> str:
    """The rule that counts a step as an intervention, with each input's tolerance."""
    tolerances: dict[str, str] = {}
    for r in rows:
        tolerances.setdefault(r.input, f"{format_number(r.tolerance)} {r.unit}".strip())
    each = ", ".join(f"{name}: {value}" for name, value in tolerances.items())
    return (
        f"A step counts as an intervention when |u \u2212 u_ref| > {_power(ACTIVE_TOLERANCE)} "
        f"\u00d7 (u_max \u2212 u_min) ({each})."
    )


_SUPERSCRIPT = str.maketrans(
    "0123456789-", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b"
)


def _power(value: float) -> str:
    """``1e-9`` as ``10⁻⁹`` (another value as the report writes numbers)."""
    exponent = round(math.log10(value))
    if value == 10.0**exponent:
        return "10" + str(exponent).translate(_SUPERSCRIPT)
    return format_number(value)
