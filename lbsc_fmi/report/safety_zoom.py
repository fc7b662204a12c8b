"""The zoomed panels of a safety figure: one per run and bound whose worst margin is too
small to read on the full axis, each captioned with the ranges its axes show."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.figures import TIME_LABEL, Columns, Figure
from lbsc_fmi.report.margins import (
    ZOOM_BELOW,
    ZOOM_HEIGHT,
    Worst,
    _Bounds,
    axis_unit,
    format_time,
    worst_point,
)
from lbsc_fmi.report.svg import (
    WIDTH,
    HLine,
    Marker,
    Region,
    Series,
    ViolationRow,
    axis_ticks,
    line_plot,
)
from lbsc_fmi.report.ticks import format_number, format_ticks

__all__ = ["plot", "value_span", "zoom_figures"]


def zoom_figures(
    title: str,
    runs: Mapping[str, Columns],
    column: str,
    y_label: str,
    styles: Mapping[str, int] | None,
    lower: float | None,
    upper: float | None,
    hlines: Sequence[HLine],
    regions: Sequence[Region],
    rows: Sequence[ViolationRow],
) -> list[Figure]:
    unit = axis_unit(y_label)
    span = value_span(runs, column, hlines)
    # One zoomed panel per run and bound whose worst margin is too small to read on the full
    # axis (both bounds of a two-sided constraint can be violated in one run).
    sides = [b for b in ((lower, None), (None, upper)) if b != (None, None)]
    figures = []
    for name in runs:
        for mine in _small_margins(runs, name, column, sides, span):
            label = f"{format_number(mine.margin)} {unit} at t = {format_time(mine.time)} s"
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
                    # every run that leaves the safe set in the zoom's window: its own row
                    violations=rows,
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


def value_span(runs: Mapping[str, Columns], column: str, hlines: Sequence[HLine]) -> float:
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
    unit = axis_unit(y_label)
    zoom_title = f"{title}: zoom around the worst margin to the {worst.side} bound (t = {format_time(worst.time)} s)"
    # The caption states the axes' ranges as drawn (after rounding to ticks), from the same
    # ticks the plot takes.
    x_ticks, y_ticks = axis_ticks(x_range, (lo - pad, hi + pad), WIDTH, ZOOM_HEIGHT)
    xs, ys = format_ticks(x_ticks), format_ticks(y_ticks)
    caption = (
        f"Zoom of the plot above: {xs[0]}\u2013{xs[-1]} s, "
        f"{ys[0]}\u2013{ys[-1]} {unit}; the "
        f"hatched band is beyond the {worst.side} bound {format_number(worst.bound, 5)}."
    )
    return plot(
        zoom_title,
        runs,
        column,
        y_label,
        styles,
        caption,
        x_range=x_range,
        y_range=(lo - pad, hi + pad),
        height=ZOOM_HEIGHT,
        **kwargs,
    )


def plot(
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
