"""Trajectory figures shared by the campaign and the paper report: one signal of one or more
runs against its bounds (with the reference input u_ref beside a controlled input), small
multiples of a signal (one panel per run), and the GP band against the true model error."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.master.truth import fraction_inside
from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.svg import Band, HLine, RequirementMark, Series, Span, line_plot
from lbsc_fmi.report.ticks import format_number

__all__ = [
    "Figure",
    "gp_channels",
    "gp_figure",
    "panel_figure",
    "phase_spans",
    "reference_caption",
    "reference_series",
    "signal_figure",
]

Columns = Mapping[str, Sequence[float]]
TIME_LABEL = "time t [s]"
#: u_ref beside a run's input: a neutral dashed line, drawn over the input (where the filter
#: does not intervene the two coincide, and the input shows through the gaps)
REFERENCE_COLOUR, REFERENCE_DASH, REFERENCE_WIDTH = "#000000", "5 3", 1.6
NO_GP = "This controller has no GP: it learns nothing, so there is no GP mean or band to plot."


@dataclass(frozen=True)
class Figure:
    """A rendered plot (``svg``) or, when there is nothing to plot, a ``note`` saying why."""

    title: str
    svg: str | None = None
    note: str | None = None
    caption: str = ""


def phase_spans(phases: Iterable[Mapping[str, Any]]) -> list[Span]:
    """Spans from phase records: ``{name, start, end}`` (scenario data) or ``{name, t_start,
    t_end}`` (run summaries)."""
    spans = []
    for p in phases:
        start = p.get("start", p.get("t_start"))
        end = p.get("end", p.get("t_end"))
        if isinstance(start, int | float) and isinstance(end, int | float):
            spans.append(Span(float(start), float(end), str(p.get("name", ""))))
    return spans


def _bound(bounds: Mapping[str, Any], key: str) -> float | None:
    value = bounds.get(key)
    if isinstance(value, int | float) and math.isfinite(value):
        return float(value)
    return None


def bound_lines(bounds: Mapping[str, Any], spec: Sequence[tuple[str, str]]) -> list[HLine]:
    """Reference lines for the ``(key, label prefix)`` pairs present in ``bounds``."""
    lines = []
    for key, prefix in spec:
        value = _bound(bounds, key)
        if value is not None:
            lines.append(HLine(value, f"{prefix} {value:.4g}".replace("-", "\u2212")))
    return lines


def reference_series(
    cols: Columns, column: str, reference: str | None, *, style: int | None = None, who: str = ""
) -> Series | None:
    """The reference input u_ref of input ``column`` of one run (its ``u_ref_<column>``) as a
    dashed line, labelled ``u_ref (<kind>)`` (None: no reference input, or not recorded).
    Neutral grey; with ``style`` (several runs in one plot) that run's colour, and ``who``
    added to the label."""
    ref = f"u_ref_{column}"
    if reference is None or ref not in cols or "time" not in cols:
        return None
    label = f"u_ref ({reference})" + (f", {who}" if who else "")
    colour = None if style is not None else REFERENCE_COLOUR
    return Series(
        label,
        cols["time"],
        cols[ref],
        style if style is not None else 0,
        REFERENCE_WIDTH,
        colour=colour,
        dash=REFERENCE_DASH,
    )


def reference_caption(reference: str, *, late: bool = False) -> str:
    """What the black dashed u_ref line is (``late``: the record is Jacobi-coupled, its input
    column the decision one step late)."""
    text = (
        f"Black dashes: the reference input u_ref ({reference}), which a QP controller's "
        "input stays closest to; where the controller does not intervene, the input lies "
        "under them."
    )
    if late:
        text += (
            " Jacobi coupling: the input plotted is the one the plant ran with (the decision "
            "of the step before), u_ref the one of the decision at that time."
        )
    return text


def signal_figure(
    title: str,
    runs: Mapping[str, Columns],
    column: str,
    y_label: str,
    *,
    hlines: Sequence[HLine] = (),
    spans: Sequence[Span] = (),
    styles: Mapping[str, int] | None = None,
    caption: str = "",
    reference: str | None = None,
    requirements: Sequence[RequirementMark] = (),
) -> Figure:
    """``column`` of every run against time (one series per run, labelled by its key);
    ``reference``: the kind of the scenario's reference input, when ``column`` is a
    controlled input and u_ref is to be drawn beside it (:func:`reference_series`);
    ``requirements``: the violated requirements judged on it, marked."""
    series = []
    missing = []
    refs = []
    for i, (name, cols) in enumerate(runs.items()):
        if column not in cols or "time" not in cols:
            missing.append(name)
            continue
        style = styles.get(name, i) if styles else i
        series.append(Series(name, cols["time"], cols[column], style))
        several = len(runs) > 1
        ref = reference_series(
            cols, column, reference, style=style if several else None, who=name if several else ""
        )
        if ref is not None:
            refs.append(ref)
    series += refs  # over the inputs
    if not series:
        return Figure(title, note=f"No column '{column}' was recorded; nothing to plot.")
    note = f"No column '{column}' recorded for: {', '.join(missing)}." if missing else None
    svg = line_plot(
        series,
        title=title,
        x_label=TIME_LABEL,
        y_label=y_label,
        hlines=hlines,
        spans=spans,
        requirements=requirements,
    )
    return Figure(title, svg=svg, note=note, caption=caption)


def panel_figure(
    title: str,
    runs: Mapping[str, Columns],
    column: str,
    y_label: str,
    *,
    hlines: Sequence[HLine] = (),
    spans: Sequence[Span] = (),
    styles: Mapping[str, int] | None = None,
    caption: str = "",
    reference: str | None = None,
) -> Figure:
    """Small multiples: one panel per run, stacked on a common time and value axis (for a
    signal whose runs would hide each other in one plot, such as a chattering input);
    ``reference``: the kind of the scenario's reference input, drawn in each panel beside
    the input (``column`` a controlled input) as a dashed line with a legend."""
    wanted = [column] + ([f"u_ref_{column}"] if reference is not None else [])
    arrays = [
        as_array(c[name])
        for c in runs.values()
        if column in c and "time" in c
        for name in wanted
        if name in c
    ]
    finite = [a[np.isfinite(a)] for a in arrays]
    values = [float(v) for a in finite if len(a) for v in (a.min(), a.max())]
    values += [h.y for h in hlines]
    if not values:
        return Figure(title, note=f"No column '{column}' was recorded; nothing to plot.")
    lo, hi = min(values), max(values)
    pad = 0.01 * (hi - lo) if hi > lo else 1.0
    parts = []
    for i, (name, cols) in enumerate(runs.items()):
        if column not in cols or "time" not in cols:
            continue
        st = styles.get(name, i) if styles else i
        ref = reference_series(cols, column, reference)
        series = [Series(column if ref is not None else "", cols["time"], cols[column], st)]
        parts.append(
            line_plot(
                series + ([ref] if ref is not None else []),
                title=f"{title}: {name}",
                x_label=TIME_LABEL,
                y_label=y_label,
                hlines=hlines,
                spans=spans,
                y_range=(lo - pad, hi + pad),
                height=200,
            )
        )
    note = "One panel per controller, on the same axes." if len(parts) > 1 else None
    return Figure(title, svg="\n".join(parts), caption=" ".join(filter(None, (note, caption))))


def gp_channels(columns: Columns) -> list[str]:
    """The GP channels recorded (``mu_<channel>`` columns), in recording order."""
    return [name[3:] for name in columns if name.startswith("mu_")]


def gp_figure(
    title: str,
    columns: Columns,
    channel: str,
    c_delta: float | None,
    *,
    spans: Sequence[Span] = (),
    caption: str = "",
    unit: str = "",
    requirements: Sequence[RequirementMark] = (),
) -> Figure:
    """The GP mean of one channel with its mu +- c_delta sigma band against the true error
    (``unit``: the channel's, from the binding; the axis label's; ``requirements``: the
    violated requirements judged on it, marked)."""
    needed = [f"mu_{channel}", f"sigma_{channel}", f"error_{channel}", "time"]
    absent = [c for c in needed if c not in columns]
    if absent:
        return Figure(title, note=f"GP channel {channel}: no column {', '.join(absent)}.")
    mu = as_array(columns[f"mu_{channel}"])
    if not np.isfinite(mu).any():
        return Figure(
            title,
            note=f"GP channel {channel}: the GP mean is NaN throughout (no prediction was "
            f"made); plot skipped.",
        )
    t = columns["time"]
    # The noisy true error is drawn thin and first so that the mean stays visible on top; the
    # band, not the mean, is what the error has to stay inside.
    series = [
        Series("true model error", t, columns[f"error_{channel}"], 1, width=1.0),
        Series("GP mean \u03bc", t, mu, 0, width=2.0),
    ]
    bands = []
    if c_delta is not None:
        sigma = as_array(columns[f"sigma_{channel}"])
        err = as_array(columns[f"error_{channel}"])
        k = f"{c_delta:g}"
        bands.append(
            Band(f"\u03bc \u00b1 {k}\u03c3", t, mu - c_delta * sigma, mu + c_delta * sigma, 0)
        )
        fraction, samples = fraction_inside(err, mu, sigma, c_delta)
        if fraction is not None:
            caption = (
                f"{caption} The true error lies inside the band at "
                f"{format_number(100.0 * fraction, 4)} % of the "
                f"{samples} samples with a prediction."
            ).strip()
    svg = line_plot(
        series,
        title=title,
        x_label=TIME_LABEL,
        y_label=f"model error d [{unit}]" if unit else "model error d",
        bands=bands,
        spans=spans,
        requirements=requirements,
    )
    note = None if c_delta is not None else "c_delta unknown (no bound given): band not drawn."
    return Figure(title, svg=svg, note=note, caption=caption)
