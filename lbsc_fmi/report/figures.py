"""Trajectory figures shared by the campaign and the paper report: one signal of one or more
runs against its bounds, and the GP band against the true model error."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.master.truth import fraction_inside
from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.svg import Band, HLine, Series, Span, line_plot
from lbsc_fmi.report.ticks import format_number

__all__ = [
    "Figure",
    "gp_channels",
    "gp_figure",
    "phase_spans",
    "signal_figure",
]

Columns = Mapping[str, Sequence[float]]
TIME_LABEL = "time t [s]"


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
) -> Figure:
    """``column`` of every run against time (one series per run, labelled by its key)."""
    series = []
    missing = []
    for i, (name, cols) in enumerate(runs.items()):
        if column not in cols or "time" not in cols:
            missing.append(name)
            continue
        style = styles.get(name, i) if styles else i
        series.append(Series(name, cols["time"], cols[column], style))
    if not series:
        return Figure(title, note=f"No column '{column}' was recorded; nothing to plot.")
    note = f"No column '{column}' recorded for: {', '.join(missing)}." if missing else None
    svg = line_plot(
        series, title=title, x_label=TIME_LABEL, y_label=y_label, hlines=hlines, spans=spans
    )
    return Figure(title, svg=svg, note=note, caption=caption)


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
) -> Figure:
    """The GP mean of one channel with its mu +- c_delta sigma band against the true error."""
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
        y_label="model error d (channel units)",
        bands=bands,
        spans=spans,
    )
    note = None if c_delta is not None else "c_delta unknown (no bound given): band not drawn."
    return Figure(title, svg=svg, note=note, caption=caption)
