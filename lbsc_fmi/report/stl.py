"""What the reports show of a Signal Temporal Logic requirement (``monitor = "stl"``): its
formula as written and, for a traced case, the formula's robustness over time (the 0 line,
the violated side hatched, the sample deciding the margin marked, the margin at t = 0 stated)
above the signals the formula reads, on the same time axis.

The robustness is computed from the case's columns: the values the run recorded (and the true
barriers and CLF derived from them, as the monitor derives them), kept from the evaluation or
recorded again by a deterministic re-run, so ρ at t = 0 is the margin the monitor stored.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.report._units import pretty_unit
from lbsc_fmi.report.figures import TIME_LABEL, Columns, Figure
from lbsc_fmi.report.layout import ReportLayout
from lbsc_fmi.report.margins import format_time
from lbsc_fmi.report.safety import ZOOM_BELOW
from lbsc_fmi.report.svg import HLine, Marker, Region, Series, Span, line_plot
from lbsc_fmi.report.ticks import format_number
from lbsc_fmi.verification.requirements.catalogue import Catalogue, Requirement
from lbsc_fmi.verification.requirements.monitors.safety import BarrierParams
from lbsc_fmi.verification.requirements.monitors.temporal import StlParams
from lbsc_fmi.verification.requirements.stl import (
    Robustness,
    StlError,
    parse_formula,
    signals_of,
)
from lbsc_fmi.verification.requirements.stl.syntax import (
    Binary,
    Const,
    Node,
    Signal,
    Unary,
    Window,
    children,
)

__all__ = [
    "StlView",
    "case_robustness",
    "node_text",
    "signal_units",
    "stl_formulas",
    "stl_requirements",
    "stl_view",
    "stl_views",
]

_SYMBOLS = {"<=": "\u2264", ">=": "\u2265", "!=": "\u2260", "==": "="}
_COMPARE = ("<", "<=", ">", ">=", "==", "!=")


@dataclass(frozen=True)
class StlView:
    """One STL requirement drawn for one traced case."""

    id: str
    title: str
    formula: str  # as written in the catalogue
    unit: str
    why: str  # why it is drawn for this case
    margin: float | None  # the stored margin of the requirement in this scenario
    at_start: float | None  # the drawn robustness at t = 0 (None: not drawn)
    figures: list[Figure]
    note: str = ""


def stl_requirements(catalogue: Catalogue | None) -> list[Requirement]:
    """The STL requirements of ``catalogue``, in its order (none: no catalogue)."""
    if catalogue is None:
        return []
    return [r for r in catalogue.requirement if isinstance(r.params, StlParams)]


def stl_formulas(catalogue: Catalogue | None) -> dict[str, str]:
    """Requirement id -> its STL formula as written, for every STL requirement."""
    return {r.id: r.params.formula for r in stl_requirements(catalogue)}


def signal_units(
    binding: ProblemBinding | None, layout: ReportLayout | None, catalogue: Catalogue | None
) -> dict[str, str]:
    """Column -> unit for the signals a formula may read: the binding's FMU variables and
    traces, else the layout's axes (``name [unit]``); ``true_<barrier>`` in the unit of the
    catalogue's barrier requirement on it, V (and ``true_<V>``) in its decay requirement's."""
    units: dict[str, str] = {}
    for r in catalogue.requirement if catalogue is not None else ():
        if isinstance(r.params, BarrierParams) and r.unit:
            units.setdefault(f"true_{r.params.barrier}", r.unit)
        if r.monitor == "clf_decay" and r.unit and layout is not None:  # V's unit
            units.setdefault(layout.clf.column, r.unit)
            units.setdefault(f"true_{layout.clf.column}", r.unit)
    if binding is not None:
        for v in (*binding.measurements, *binding.exogenous, *binding.inputs):
            if v.unit:
                units[v.name] = v.unit
        for trace in (*binding.plotted_traces, *binding.context_traces):
            if trace.unit:
                units.setdefault(trace.column, trace.unit)
    if layout is not None:
        for spec in layout.signals:
            if spec.axis.endswith("]") and "[" in spec.axis:
                units.setdefault(spec.column, spec.axis[spec.axis.rfind("[") + 1 : -1])
    return units


def case_robustness(formula: str, columns: Columns, period: float) -> Robustness:
    """The formula's robustness on a case's columns (StlError: a signal it reads is not
    among them)."""
    names = tuple(c for c in columns if c != "time")
    tree = parse_formula(formula, names)
    signals = {name: np.asarray(columns[name], dtype=np.float64) for name in signals_of(tree)}
    return Robustness(tree, signals, period, len(columns["time"]))


def _paren(node: Node) -> str:
    text = node_text(node)
    return text if isinstance(node, Signal | Const) else f"({text})"


def node_text(node: Node) -> str:
    """A (sub)formula written out again, in the catalogue's syntax (for labels)."""
    if isinstance(node, Signal):
        return node.name
    if isinstance(node, Const):
        return f"{node.value:g}"
    if isinstance(node, Binary):
        if node.op in _COMPARE or node.op in ("+", "-", "*", "/"):
            op = "!==" if node.op == "!=" else node.op  # RTAMT's spelling
            return f"{node_text(node.left)} {op} {node_text(node.right)}"
        if node.op == "pow":
            return f"pow({node_text(node.left)}, {node_text(node.right)})"
        return f"{_paren(node.left)} {node.op} {_paren(node.right)}"
    if isinstance(node, Unary):
        if node.op in ("abs", "sqrt", "exp"):
            return f"{node.op}({node_text(node.child)})"
        return f"{node.op} {_paren(node.child)}"
    bounds = str(node.bounds) if node.bounds is not None else ""
    if isinstance(node, Window):
        return f"{node.op}{bounds} {_paren(node.child)}"
    return f"{_paren(node.left)} {node.op}{bounds} {_paren(node.right)}"


def _walk(node: Node) -> Iterable[Node]:
    yield node
    for child in children(node):
        yield from _walk(child)


def _thresholds(tree: Node, name: str) -> list[HLine]:
    """The constants the formula compares ``name`` with, as reference lines (labelled by the
    comparison, short: the labels stay in the fixed right margin, the time axes aligned)."""
    lines: dict[float, str] = {}
    for node in _walk(tree):
        if isinstance(node, Binary) and node.op in _COMPARE:
            op = _SYMBOLS.get(node.op, node.op)
            if node.left == Signal(name) and isinstance(node.right, Const):
                lines.setdefault(node.right.value, f"{op} {node.right.value:g}")
            elif node.right == Signal(name) and isinstance(node.left, Const):
                flipped = {"<": ">", ">": "<", "\u2264": "\u2265", "\u2265": "\u2264"}
                lines.setdefault(node.left.value, f"{flipped.get(op, op)} {node.left.value:g}")
    return [HLine(value, text.replace("-", "\u2212")) for value, text in lines.items()]


def _with_unit(value: float | None, unit: str) -> str:
    return f"{format_number(value)} {pretty_unit(unit)}".strip()


def _axis(name: str, units: Mapping[str, str]) -> str:
    head = f"{name} (true state)" if name.startswith("true_") else name
    unit = units.get(name, "")
    return f"{head} [{unit}]" if unit else head


@dataclass(frozen=True)
class _Decision:
    """The margin ρ(0), the sample k (at time t) that decides it and the signals read by
    the comparisons whose robustness there is ±ρ(0) (those that decide it)."""

    at_start: float
    k: int
    t: float
    signals: frozenset[str]


def _decision(rob: Robustness, t: np.ndarray) -> _Decision:
    at_start = rob.at_start
    k = rob.decided_at()
    deciding = [
        node
        for node in _walk(rob.tree)
        if isinstance(node, Binary)
        and node.op in _COMPARE
        and abs(float(rob.signal(node)[k])) == abs(at_start)
    ]
    names = {name for node in deciding for name in signals_of(node)}
    return _Decision(at_start, k, float(t[k]), frozenset(names or signals_of(rob.tree)))


def _robustness_figures(
    req: Requirement,
    rob: Robustness,
    t: np.ndarray,
    decision: _Decision,
    stored: float | None,
    spans: Sequence[Span],
) -> list[Figure]:
    """The formula's robustness over time (with its operand's, under an outer temporal
    operator), the 0 line, the violated side hatched, the deciding sample marked; and, when
    ρ(0) is too small to read on that axis, a second panel zoomed around 0 and ρ(0)."""
    rho = rob.signal(rob.tree)
    series = [Series("\u03c1 of the formula at t (at t = 0: the margin)", t, rho, 0, 2.0)]
    top = rob.tree
    if isinstance(top, Window):
        label = f"\u03c1 of its operand {node_text(top.child)}"
        series.append(Series(label, t, rob.signal(top.child), 1, 1.0))
    shown = _with_unit(decision.at_start, req.unit)
    marker = Marker(
        decision.t,
        decision.at_start,
        f"\u03c1(0) = {shown}, decided at t = {format_time(decision.t)} s",
        "the sample deciding \u03c1(0)",
    )
    title = f"{req.id}: robustness \u03c1 of the formula over time"
    plot = functools.partial(
        line_plot,
        series,
        x_label=TIME_LABEL,
        y_label=f"robustness \u03c1 [{req.unit}]" if req.unit else "robustness \u03c1",
        hlines=[HLine(0.0, "\u03c1 = 0")],
        regions=[Region(None, 0.0, "violated (\u03c1 < 0)")],
        spans=spans,
        marker=marker,
    )
    svg = plot(title=title)
    verdict = "satisfied" if decision.at_start >= 0 else "violated"
    caption = (
        f"The margin is \u03c1 at t = 0: {shown}, {verdict} (the monitor stored "
        f"{_with_unit(stored, req.unit)}); the sample at t = {format_time(decision.t)} s decides it"
        f" (through {', '.join(sorted(decision.signals))})."
    )
    undecided = np.flatnonzero(~np.isfinite(rho))
    if len(undecided):
        caption += (
            f" \u03c1 of the formula is infinite (not drawn) at {len(undecided)} sample(s) "
            f"from t = {format_time(float(t[undecided[0]]))} s: no sample there is judged (an "
            f"unbounded 'always' judges only the samples whose look-ahead the record holds)."
        )
    if isinstance(top, Window):
        caption += f" The thin line is the robustness of the operand of '{top.op}' at each t."
    figures = [Figure(title, svg=svg, caption=caption)]
    values = np.concatenate([np.asarray(s.y, dtype=np.float64) for s in series] + [[0.0]])
    values = values[np.isfinite(values)]
    span = float(values.max() - values.min())
    rho0 = abs(decision.at_start)
    if span > 0 and rho0 < ZOOM_BELOW * span:
        pad = max(1.5 * rho0, 1e-3 * span)
        lo, hi = min(0.0, decision.at_start) - pad, max(0.0, decision.at_start) + pad
        zoom = f"{title}: zoom around 0 and \u03c1(0)"
        figures.append(
            Figure(
                zoom,
                svg=plot(title=zoom, y_range=(lo, hi), height=230),
                caption=f"The plot above on {format_number(lo, 3)}\u2013"
                f"{format_number(hi, 3)} {pretty_unit(req.unit)}: \u03c1(0) is too small "
                f"to read on its axis.",
            )
        )
    return figures


def _signal_figure(
    name: str,
    req: Requirement,
    rob: Robustness,
    columns: Columns,
    decision: _Decision,
    units: Mapping[str, str],
    spans: Sequence[Span],
    run: str,
) -> Figure:
    """A signal the formula reads, with the constants it is compared with; marked at the
    deciding sample when it decides ρ(0)."""
    t = columns["time"]
    y = np.asarray(columns[name], dtype=np.float64)
    title = f"{name}, read by {req.id}"
    value = float(y[decision.k])
    marker = None
    if name in decision.signals and math.isfinite(value):
        label = (
            f"{name} = {_with_unit(value, units.get(name, ''))} at t = {format_time(decision.t)} s"
        )
        marker = Marker(decision.t, value, label, "at the sample deciding \u03c1(0)")
    svg = line_plot(
        [Series(run, t, y, 0)],
        title=title,
        x_label=TIME_LABEL,
        y_label=_axis(name, units),
        hlines=_thresholds(rob.tree, name),
        spans=spans,
        marker=marker,
        height=220,
    )
    return Figure(title, svg=svg)


def stl_view(
    req: Requirement,
    columns: Columns,
    period: float | None,
    *,
    why: str,
    margin: float | None,
    units: Mapping[str, str] | None = None,
    spans: Sequence[Span] = (),
    run: str = "",
) -> StlView:
    """``req``'s robustness on one case's ``columns`` (``period``: the scenario's control
    period, None: unknown) above the signals its formula reads; ``units``: column -> unit."""
    formula = req.params.formula
    units = units or {}

    def empty(note: str) -> StlView:
        return StlView(req.id, req.title, formula, req.unit, why, margin, None, [], note)

    if "time" not in columns or not len(columns["time"]):
        return empty("No trajectory was recorded: nothing to plot.")
    if period is None:
        return empty("The scenario is unknown (no control period): robustness not drawn.")
    try:
        rob = case_robustness(formula, columns, period)
    except StlError as exc:
        return empty(f"Not drawn: the case's kept columns do not hold what it reads ({exc}).")
    if rob.ahead() >= rob.n:
        return empty("Not drawn: the formula looks further ahead than the run lasts.")
    t = np.asarray(columns["time"], dtype=np.float64)
    decision = _decision(rob, t)
    figures = _robustness_figures(req, rob, t, decision, margin, spans) + [
        _signal_figure(name, req, rob, columns, decision, units, spans, run)
        for name in signals_of(rob.tree)
    ]
    return StlView(req.id, req.title, formula, req.unit, why, margin, decision.at_start, figures)


def stl_views(
    catalogue: Catalogue | None,
    columns: Columns,
    period: float | None,
    reasons: Mapping[str, str],
    margins: Mapping[str, float | None],
    *,
    units: Mapping[str, str] | None = None,
    spans: Sequence[Span] = (),
    run: str = "",
) -> list[StlView]:
    """The views of the STL requirements of ``catalogue`` named in ``reasons`` (id -> why it
    is drawn), in catalogue order."""
    return [
        stl_view(
            r,
            columns,
            period,
            why=reasons[r.id],
            margin=margins.get(r.id),
            units=units,
            spans=spans,
            run=run,
        )
        for r in stl_requirements(catalogue)
        if r.id in reasons
    ]
