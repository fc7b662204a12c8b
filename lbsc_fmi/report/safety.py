"""Figures of a safety quantity a reviewer has to read off: the unsafe regions beyond its
bounds hatched, the violation intervals marked, the worst margin marked and stated, and a
second panel zoomed around it when it is too small to see on the full axis; and small
multiples (one panel per run) for signals whose runs would hide each other
(:func:`~lbsc_fmi.report.figures.panel_figure`, here too for its callers)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.figures import Columns, Figure, bound_lines, panel_figure
from lbsc_fmi.report.margins import (
    ZOOM_BELOW,
    Worst,
    axis_unit,
    bound_pair,
    format_time,
    violation_intervals,
    worst_point,
)
from lbsc_fmi.report.safety_zoom import plot, value_span, zoom_figures
from lbsc_fmi.report.svg import (
    PALETTE,
    HLine,
    Marker,
    Region,
    RequirementMark,
    Span,
    ViolationRow,
)
from lbsc_fmi.report.ticks import format_number

__all__ = [
    "Worst",
    "bound_pair",
    "panel_figure",
    "safety_figures",
    "violation_intervals",
    "worst_point",
]


def _interval_text(name: str, intervals: Sequence[tuple[float, float]], unit_s: str) -> str:
    total = sum(b - a for a, b in intervals)
    shown = ", ".join(f"{format_time(a)}\u2013{format_time(b)}" for a, b in intervals[:4])
    more = f" and {len(intervals) - 4} more" if len(intervals) > 4 else ""
    who = f"{name}: " if name else ""
    return (
        f"{who}{len(intervals)} interval(s), {format_time(total)} {unit_s} in all ({shown}{more} s)"
    )


def safety_figures(
    title: str,
    runs: Mapping[str, Columns],
    column: str,
    y_label: str,
    lines: Mapping[str, float],
    *,
    spans: Sequence[Span] = (),
    styles: Mapping[str, int] | None = None,
    zoom: bool = True,
    requirements: Sequence[RequirementMark] = (),
) -> list[Figure]:
    """A safety quantity against its bounds: the unsafe regions hatched, the violation
    intervals marked, the worst margin marked and stated, and (when it is too small to see on
    the full axis, or a violation) a second panel zoomed around it; ``requirements``: the
    violated requirements judged on it, marked on the full plot."""
    lower, upper = bound_pair(lines)
    unit = axis_unit(y_label)
    hlines = bound_lines(lines, [(k, k) for k in lines])
    regions = _unsafe_regions(lower, upper)
    worst = worst_point(runs, column, lower, upper)
    rows, texts = _violations(runs, column, lower, upper, regions, styles)
    marker = None
    caption = ""
    if worst is not None and len(runs) > 1 and worst.margin is not None:
        caption = _margins_per_run(runs, column, lower, upper, unit)
    if worst is not None:
        caption, marker = _describe_worst(caption, worst, runs, column, unit)
    caption += _violations_caption(texts, regions)
    symlog = _symlog(runs, column, lower, upper, hlines)
    if symlog is not None:
        caption += (
            f" The y axis is symmetric-log (linear within \u00b1{format_number(symlog, 1)} "
            f"{unit}, logarithmic beyond) so that every run's worst violation shows beside a "
            "deep one; the zooms below show them on linear axes."
        )
    focus, far = _focus(runs, column, lower, upper)
    for side, bound in far:
        caption += (
            f" The {side} bound {bound:g} {unit} lies far from every sample and is left off "
            "the y axis, so that the range up to it does not flatten the samples."
        )
    main = plot(
        title,
        runs,
        column,
        y_label + (" (symmetric-log)" if symlog is not None else ""),
        styles,
        caption.strip(),
        hlines=hlines,
        spans=spans,
        regions=regions,
        violations=rows,
        marker=marker,
        symlog=symlog,
        requirements=requirements,
        y_range=focus,
    )
    figures = [main]
    if not zoom or worst is None or worst.margin is None or main.svg is None:
        return figures
    figures += zoom_figures(
        title, runs, column, y_label, styles, lower, upper, hlines, regions, rows
    )
    return figures


def _symlog(
    runs: Mapping[str, Columns],
    column: str,
    lower: float | None,
    upper: float | None,
    hlines: Sequence[HLine],
) -> float | None:
    """The linear threshold of a symmetric-log y axis when some run's worst violation is too
    shallow to see on a linear axis (beside a deep one, or the signal's range): a decade
    below the shallowest; None: a linear axis shows every violation.

    Why symmetric-log, not a clipped axis or one panel per run: a clipped axis and each run's
    own panel are still scaled by the signal's safe range (tens of metres), beside which a
    violation of a tenth of a metre is a pixel; a symmetric-log axis shows each violation's
    depth to its order of magnitude in the one plot, the zooms give the exact values."""
    if lower is not None and upper is not None:
        return None  # two-sided: the bounds, not 0, are the reference; keep it linear
    depths = []
    for name in runs:
        w = worst_point({name: runs[name]}, column, lower, upper)
        if w is not None and w.margin is not None and w.margin < 0:
            depths.append(-w.margin)
    bound = lower if lower is not None else upper
    if not depths or bound is None or bound != 0:
        return None  # a symmetric-log axis is centred on 0: only for a bound at 0
    if min(depths) >= ZOOM_BELOW * value_span(runs, column, hlines):
        return None
    return float(10.0 ** (math.floor(math.log10(min(depths))) - 1))


def _focus(
    runs: Mapping[str, Columns], column: str, lower: float | None, upper: float | None
) -> tuple[tuple[float, float] | None, list[tuple[str, float]]]:
    """For two bounds: the y range of the samples and the bounds near them, and the bounds
    left off (side, value): a bound further from every sample than the samples' own spread
    would take most of the axis, beside which a shallow violation of the other is a pixel.
    (None, []): the full range."""
    if lower is None or upper is None:
        return None, []
    ys = [as_array(c[column]) for c in runs.values() if column in c]
    ys = [y[np.isfinite(y)] for y in ys]
    ys = [y for y in ys if len(y)]
    if not ys:
        return None, []
    lo, hi = min(float(y.min()) for y in ys), max(float(y.max()) for y in ys)
    spread = max(hi - lo, 1e-3 * (upper - lower))
    far = [("min", lower)] if lo - lower > spread else []
    far += [("max", upper)] if upper - hi > spread else []
    if not far:
        return None, []
    lo, hi = (
        min(lo, lower) if lo - lower <= spread else lo,
        max(hi, upper) if upper - hi <= spread else hi,
    )
    pad = 0.05 * (hi - lo)
    return (lo - pad, hi + pad), far


def _unsafe_regions(lower: float | None, upper: float | None) -> list[Region]:
    regions = []
    if lower is not None:
        regions.append(Region(None, lower, "unsafe (beyond a bound)"))
    if upper is not None:
        regions.append(Region(upper, None, "unsafe (beyond a bound)"))
    return regions


def _violations(
    runs: Mapping[str, Columns],
    column: str,
    lower: float | None,
    upper: float | None,
    regions: Sequence[Region],
    styles: Mapping[str, int] | None,
) -> tuple[list[ViolationRow], list[str]]:
    """Per run with a violation: its row of violation bars and the caption's text."""
    rows = []
    texts = []
    for i, (name, cols) in enumerate(runs.items()):
        if column in cols and "time" in cols and regions:
            found = violation_intervals(cols["time"], cols[column], lower, upper)
            if found:
                colour = PALETTE[(styles.get(name, i) if styles else i) % len(PALETTE)][0]
                rows.append(ViolationRow(name, tuple(found), colour))
                texts.append(_interval_text(name if len(runs) > 1 else "", found, "s"))
    return rows, texts


def _violations_caption(texts: Sequence[str], regions: Sequence[Region]) -> str:
    if texts:
        return " Violations: " + "; ".join(texts) + "."
    return " No violation." if regions else ""


def _margins_per_run(
    runs: Mapping[str, Columns], column: str, lower: float | None, upper: float | None, unit: str
) -> str:
    each = [(n, worst_point({n: c}, column, lower, upper)) for n, c in runs.items()]
    return (
        "Worst margin per run: "
        + "; ".join(
            f"{n} {format_number(w.margin)} {unit} at t = {format_time(w.time)} s"
            for n, w in each
            if w is not None and w.margin is not None
        )
        + ". "
    )


def _describe_worst(
    caption: str, worst: Worst, runs: Mapping[str, Columns], column: str, unit: str
) -> tuple[str, Marker]:
    """``caption`` with the worst margin stated (or, with no fixed bound, replaced by the
    minimum), and the marker for it."""
    who = f" ({worst.run})" if len(runs) > 1 and worst.run else ""
    value = f"{column} = {format_number(worst.value, 5)} {unit}".strip()
    if worst.margin is not None:
        caption += (
            f"Worst margin{who}: {format_number(worst.margin)} {unit} at t = "
            f"{format_time(worst.time)} s ({value} against {worst.side} "
            f"{format_number(worst.bound, 5)})."
        )
        label = f"{format_number(worst.margin)} {unit} at t = {format_time(worst.time)} s"
    else:
        caption = (
            f"No fixed bound for {column} (its safe set depends on the state: see the "
            f"requirement's margin). Its minimum{who}: {value} at t = {format_time(worst.time)} s."
        )
        label = f"min {format_number(worst.value)} {unit} at t = {format_time(worst.time)} s"
    legend = "worst margin" if worst.margin is not None else f"minimum of {column}"
    return caption, Marker(worst.time, worst.value, label, legend)
