"""Figures of a safety quantity a reviewer has to read off: the unsafe regions beyond its
bounds hatched, the violation intervals marked, the worst margin marked and stated, and a
second panel zoomed around it when it is too small to see on the full axis; and small
multiples (one panel per run) for signals whose runs would hide each other
(:func:`~lbsc_fmi.report.figures.panel_figure`, here too for its callers)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.figures import TIME_LABEL, Columns, Figure, bound_lines, panel_figure
from lbsc_fmi.report.svg import HLine, Marker, Region, Series, Span, line_plot
from lbsc_fmi.report.ticks import format_number

__all__ = [
    "Worst",
    "bound_pair",
    "panel_figure",
    "safety_figures",
    "violation_intervals",
    "worst_point",
]


#: A worst margin below this fraction of the plotted range gets a zoomed panel of its own.
ZOOM_BELOW = 0.03

_Bounds = tuple[float | None, float | None]  # (lower, upper); None: no such bound


def _unit(y_label: str) -> str:
    return y_label[y_label.find("[") + 1 : y_label.rfind("]")] if "[" in y_label else ""


def _t(value: float) -> str:
    return format_number(value, 4) if abs(value) >= 1 else format_number(value, 3)


def bound_pair(lines: Mapping[str, float]) -> tuple[float | None, float | None]:
    """The lower and upper bound among a plot's lines (labels ``min``/``max``...), if any."""
    lows = [float(v) for k, v in lines.items() if k.lower().startswith(("min", "lower"))]
    highs = [float(v) for k, v in lines.items() if k.lower().startswith(("max", "upper"))]
    return (max(lows) if lows else None, min(highs) if highs else None)


@dataclass(frozen=True)
class Worst:
    """Where a signal comes closest to (or goes furthest beyond) its bounds."""

    run: str
    time: float
    value: float
    margin: float | None  # value - lower or upper - value (None: no bound, the minimum)
    bound: float | None
    side: str  # "min", "max" or "" (no bound)


def _margins(y: Any, lower: float | None, upper: float | None) -> Any:
    out = np.full(len(y), np.inf)
    if lower is not None:
        out = np.minimum(out, y - lower)
    if upper is not None:
        out = np.minimum(out, upper - y)
    return out


def worst_point(
    runs: Mapping[str, Columns], column: str, lower: float | None, upper: float | None
) -> Worst | None:
    """The sample of all runs with the smallest margin to the bounds (no bound: the minimum)."""
    best: Worst | None = None
    for name, cols in runs.items():
        if column not in cols or "time" not in cols:
            continue
        t, y = as_array(cols["time"]), as_array(cols[column])
        ok = np.isfinite(y) & np.isfinite(t[: len(y)])
        if not ok.any():
            continue
        score = _margins(y, lower, upper) if (lower, upper) != (None, None) else y
        score = np.where(ok, score, np.inf)
        i = int(np.argmin(score))
        m = float(score[i]) if (lower, upper) != (None, None) else None
        if best is None or (m if m is not None else y[i]) < (
            best.margin if best.margin is not None else best.value
        ):
            side = ""
            if lower is not None and (upper is None or y[i] - lower <= upper - y[i]):
                side = "min"
            elif upper is not None:
                side = "max"
            bound = lower if side == "min" else upper if side == "max" else None
            best = Worst(name, float(t[i]), float(y[i]), m, bound, side)
    return best


def violation_intervals(
    t: Any, y: Any, lower: float | None, upper: float | None
) -> list[tuple[float, float]]:
    """The time intervals (first to last sample) over which ``y`` is beyond a bound."""
    t, y = as_array(t), as_array(y)
    bad = np.isfinite(y) & (_margins(y, lower, upper) < 0)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(np.int8), [0]))))
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[0::2], edges[1::2], strict=True)]


def _interval_text(name: str, intervals: Sequence[tuple[float, float]], unit_s: str) -> str:
    total = sum(b - a for a, b in intervals)
    shown = ", ".join(f"{_t(a)}\u2013{_t(b)}" for a, b in intervals[:4])
    more = f" and {len(intervals) - 4} more" if len(intervals) > 4 else ""
    who = f"{name}: " if name else ""
    return f"{who}{len(intervals)} interval(s), {_t(total)} {unit_s} in all ({shown}{more} s)"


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
) -> list[Figure]:
    """A safety quantity against its bounds: the unsafe regions hatched, the violation
    intervals marked, the worst margin marked and stated, and (when it is too small to see on
    the full axis, or a violation) a second panel zoomed around it."""
    lower, upper = bound_pair(lines)
    unit = _unit(y_label)
    hlines = bound_lines(lines, [(k, k) for k in lines])
    regions = _unsafe_regions(lower, upper)
    worst = worst_point(runs, column, lower, upper)
    intervals, texts = _violations(runs, column, lower, upper, regions)
    marker = None
    caption = ""
    if worst is not None and len(runs) > 1 and worst.margin is not None:
        caption = _margins_per_run(runs, column, lower, upper, unit)
    if worst is not None:
        caption, marker = _describe_worst(caption, worst, runs, column, unit)
    caption += _violations_caption(texts, regions)
    main = _plot(
        title,
        runs,
        column,
        y_label,
        styles,
        caption.strip(),
        hlines=hlines,
        spans=spans,
        regions=regions,
        intervals=intervals,
        marker=marker,
    )
    figures = [main]
    if not zoom or worst is None or worst.margin is None or main.svg is None:
        return figures
    figures += _zoom_figures(title, runs, column, y_label, styles, lower, upper, hlines, regions)
    return figures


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
) -> tuple[list[tuple[float, float]], list[str]]:
    intervals: list[tuple[float, float]] = []
    texts = []
    for name, cols in runs.items():
        if column in cols and "time" in cols and regions:
            found = violation_intervals(cols["time"], cols[column], lower, upper)
            intervals += found
            if found:
                texts.append(_interval_text(name if len(runs) > 1 else "", found, "s"))
    return intervals, texts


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
            f"{n} {format_number(w.margin)} {unit} at t = {_t(w.time)} s"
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
            f"{_t(worst.time)} s ({value} against {worst.side} "
            f"{format_number(worst.bound, 5)})."
        )
        label = f"{format_number(worst.margin)} {unit} at t = {_t(worst.time)} s"
    else:
        caption = (
            f"No fixed bound for {column} (its safe set depends on the state: see the "
            f"requirement's margin). Its minimum{who}: {value} at t = {_t(worst.time)} s."
        )
        label = f"min {format_number(worst.value)} {unit} at t = {_t(worst.time)} s"
    legend = "worst margin" if worst.margin is not None else f"minimum of {column}"
    return caption, Marker(worst.time, worst.value, label, legend)


def _zoom_figures(
    title: str,
    runs: Mapping[str, Columns],
    column: str,
    y_label: str,
    styles: Mapping[str, int] | None,
    lower: float | None,
    upper: float | None,
    hlines: Sequence[HLine],
    regions: Sequence[Region],
) -> list[Figure]:
    unit = _unit(y_label)
    span = _span(runs, column, hlines)
    # One zoomed panel per run and bound whose worst margin is too small to read on the full
    # axis (both bounds of a two-sided constraint can be violated in one run).
    sides = [b for b in ((lower, None), (None, upper)) if b != (None, None)]
    figures = []
    for name in runs:
        for mine in _small_margins(runs, name, column, sides, span):
            label = f"{format_number(mine.margin)} {unit} at t = {_t(mine.time)} s"
            figures.append(
                _zoom(
                    title if len(runs) == 1 else f"{title} ({name})",
                    runs,
                    column,
                    y_label,
                    styles,
                    mine,
                    hlines=hlines,
                    regions=regions,
                    # this run's violations only: another run's would tint the whole panel
                    intervals=violation_intervals(
                        runs[name]["time"], runs[name][column], lower, upper
                    ),
                    marker=Marker(mine.time, mine.value, label),
                )
            )
    return figures


def _small_margins(
    runs: Mapping[str, Columns], name: str, column: str, sides: Sequence[_Bounds], span: float
) -> list[Worst]:
    """Run ``name``'s worst points to the bounds ``sides`` too small to read, smallest first."""
    closest = [worst_point({name: runs[name]}, column, lo, hi) for lo, hi in sides]
    small = [w for w in closest if w is not None and w.margin is not None]
    small = [w for w in small if abs(w.margin or 0.0) < ZOOM_BELOW * span]
    return sorted(small, key=lambda w: w.margin or 0.0)


def _span(runs: Mapping[str, Columns], column: str, hlines: Sequence[HLine]) -> float:
    values = [h.y for h in hlines]
    for cols in runs.values():
        if column in cols:
            y = as_array(cols[column])
            y = y[np.isfinite(y)]
            if len(y):
                values += [float(y.min()), float(y.max())]
    return max(values) - min(values) if values else 1.0


def _zoom(
    title: str,
    runs: Mapping[str, Columns],
    column: str,
    y_label: str,
    styles: Mapping[str, int] | None,
    worst: Worst,
    **kwargs: Any,
) -> Figure:
    times = [as_array(c["time"]) for c in runs.values() if "time" in c and len(c["time"])]
    t0 = min(float(t[0]) for t in times)
    t1 = max(float(t[-1]) for t in times)
    dt = float(np.median(np.diff(times[0]))) if len(times[0]) > 1 else 1.0
    half = max(0.04 * (t1 - t0), 5 * dt)
    x_range = (max(t0, worst.time - half), min(t1, worst.time + half))
    assert worst.bound is not None and worst.margin is not None
    lo, hi = min(worst.value, worst.bound), max(worst.value, worst.bound)
    pad = max(1.5 * abs(worst.margin), 1e-4 * max(abs(worst.bound), 1.0))
    unit = _unit(y_label)
    zoom_title = (
        f"{title}: zoom around the worst margin to the {worst.side} bound (t = {_t(worst.time)} s)"
    )
    caption = (
        f"Zoom of the plot above: {_t(x_range[0])}\u2013{_t(x_range[1])} s, "
        f"{format_number(lo - pad, 5)}\u2013{format_number(hi + pad, 5)} {unit}; the "
        f"hatched band is beyond the {worst.side} bound {format_number(worst.bound, 5)}."
    )
    return _plot(
        zoom_title,
        runs,
        column,
        y_label,
        styles,
        caption,
        x_range=x_range,
        y_range=(lo - pad, hi + pad),
        height=230,
        **kwargs,
    )


def _plot(
    title: str,
    runs: Mapping[str, Columns],
    column: str,
    y_label: str,
    styles: Mapping[str, int] | None,
    caption: str,
    **kwargs: Any,
) -> Figure:
    series = []
    for i, (name, cols) in enumerate(runs.items()):
        if column in cols and "time" in cols:
            series.append(
                Series(name, cols["time"], cols[column], styles.get(name, i) if styles else i)
            )
    if not series:
        return Figure(title, note=f"No column '{column}' was recorded; nothing to plot.")
    svg = line_plot(series, title=title, x_label=TIME_LABEL, y_label=y_label, **kwargs)
    return Figure(title, svg=svg, caption=caption)
