"""Small, dependency-free SVG plots for inline use in HTML: line plots (series, a shaded band,
reference lines, shaded time spans) and grouped bar charts.

Every function returns one ``<svg>`` element as a string: a viewBox, ``width="100%"``, no
external references, no scripts, fonts inherited from the page, all text escaped. The palette
is Okabe-Ito (colour-blind safe) and every style also has its own dash pattern or hatching, so
the plots still read when printed in grey.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lbsc_fmi.report._svg_axes import BOTTOM, TITLE_H, title_height, title_text, x_axis, y_axis
from lbsc_fmi.report._svg_bars import BarSeries, bar_chart
from lbsc_fmi.report._svg_base import (
    MIN_LEFT,
    MIN_RIGHT,
    PALETTE,
    REF,
    SMALL,
    WIDTH,
    Frame,
    LegendItem,
    coord,
    legend,
    points,
    style,
    svg_open,
    text,
    text_width,
)
from lbsc_fmi.report._svg_marks import (
    ROW_H,
    Marker,
    Region,
    RequirementMark,
    ViolationRow,
    clip_id,
    draw_intervals,
    draw_marker,
    draw_regions,
    draw_requirement_marks,
    draw_violation_rows,
    shown_rows,
)
from lbsc_fmi.report.downsample import (
    FloatArray,
    as_array,
    band_envelope,
    finite_runs,
    minmax_columns,
)
from lbsc_fmi.report.ticks import axis_ticks, axis_ticks_and_ends, format_ticks

__all__ = [
    "PALETTE",
    "WIDTH",
    "Band",
    "BarSeries",
    "HLine",
    "Marker",
    "Region",
    "RequirementMark",
    "Series",
    "Span",
    "ViolationRow",
    "axis_ticks",
    "bar_chart",
    "line_plot",
]


@dataclass(frozen=True)
class Series:
    """One line. ``style`` indexes :data:`PALETTE` (default: the series' position); an empty
    ``label`` leaves it out of the legend; ``colour`` and ``dash`` (an SVG dash array, ""
    solid) replace the style's (a neutral reference line beside a run's own)."""

    label: str
    x: Sequence[float] | FloatArray
    y: Sequence[float | None] | FloatArray
    style: int | None = None
    width: float = 1.5
    colour: str | None = None
    dash: str | None = None

    def look(self, index: int) -> tuple[str, str]:
        """Its colour and dash pattern (``index``: its position, the default style)."""
        colour, dash = style(index if self.style is None else self.style)
        return self.colour or colour, self.dash if self.dash is not None else dash


@dataclass(frozen=True)
class Band:
    """A shaded region between ``lower`` and ``upper`` (e.g. mean +- k sigma)."""

    label: str
    x: Sequence[float] | FloatArray
    lower: Sequence[float | None] | FloatArray
    upper: Sequence[float | None] | FloatArray
    style: int = 0


@dataclass(frozen=True)
class HLine:
    """A horizontal reference line (a bound, a set point), labelled in the right margin."""

    y: float
    label: str


@dataclass(frozen=True)
class Span:
    """A shaded interval of x (a scenario phase), labelled above the plot."""

    start: float
    end: float
    label: str = ""


def _finite_extent(arrays: Sequence[FloatArray]) -> tuple[float, float] | None:
    lo, hi = math.inf, -math.inf
    for a in arrays:
        f = a[np.isfinite(a)]
        if len(f):
            lo, hi = min(lo, float(f.min())), max(hi, float(f.max()))
    return (lo, hi) if lo <= hi else None


def _separate_labels(wanted: list[float], gap: float, lo: float, hi: float) -> list[float]:
    """Label positions near ``wanted`` (sorted ascending) at least ``gap`` apart, in [lo, hi]."""
    out: list[float] = []
    for w in wanted:
        out.append(max(w, out[-1] + gap) if out else max(w, lo))
    overflow = out[-1] - hi if out else 0.0
    if overflow > 0:
        out = [p - overflow for p in out]
    return out


def _spans(frame: Frame, spans: Sequence[Span]) -> list[str]:
    """Every other span shaded, all inner edges marked, labels in a strip above the plot."""
    out = []
    for k, span in enumerate(spans):
        a, b = max(span.start, frame.x0), min(span.end, frame.x1)
        if b <= a:
            continue
        pa, pb = frame.x(a), frame.x(b)
        if k % 2 == 0:
            out.append(
                f'<rect x="{coord(pa)}" y="{coord(frame.top)}" width="{coord(pb - pa)}" '
                f'height="{coord(frame.height)}" fill="#000" fill-opacity="0.06"/>'
            )
        for edge in (pa, pb):
            if frame.left + 0.5 < edge < frame.right - 0.5:
                out.append(
                    f'<line x1="{coord(edge)}" y1="{coord(frame.top)}" x2="{coord(edge)}" '
                    f'y2="{coord(frame.bottom)}" stroke="#888" stroke-width="0.8" '
                    f'stroke-dasharray="3 3"/>'
                )
        # A label wider than its span would run into its neighbours': leave it out.
        if span.label and text_width(span.label, SMALL) <= pb - pa - 4:
            out.append(text((pa + pb) / 2, frame.top - 4, span.label, size=SMALL, anchor="middle"))
    return out


def _bands(frame: Frame, bands: Sequence[Band]) -> list[str]:
    out = []
    for band in bands:
        bx, lo, hi = as_array(band.x), as_array(band.lower), as_array(band.upper)
        colour, _ = style(band.style)
        for run in finite_runs(bx, lo, hi):
            if run.stop - run.start < 2:
                continue  # a single sample encloses no area
            px, plo, phi = band_envelope(frame.xs(bx[run]), frame.ys(lo[run]), frame.ys(hi[run]))
            poly = points(np.concatenate((px, px[::-1])), np.concatenate((phi, plo[::-1])))
            out.append(
                f'<polygon points="{poly}" fill="{colour}" fill-opacity="0.22" stroke="none"/>'
            )
    return out


def _hlines(frame: Frame, hlines: Sequence[HLine]) -> list[str]:
    """Reference lines labelled in the right margin; close labels are pushed apart."""
    out = []
    order = sorted(hlines, key=lambda h: -h.y)
    wanted = [frame.y(h.y) for h in order]
    placed = _separate_labels(wanted, 13.0, frame.top + 4, frame.bottom + 4)
    for h, ly, label_y in zip(order, wanted, placed, strict=True):
        out.append(
            f'<line x1="{coord(frame.left)}" y1="{coord(ly)}" x2="{coord(frame.right)}" '
            f'y2="{coord(ly)}" stroke="{REF}" stroke-width="1.1" stroke-dasharray="6 2 1 2"/>'
        )
        out.append(text(frame.right + 5, label_y + 4, h.label, size=SMALL))
    return out


def _window(s: Series, x_range: tuple[float, float]) -> Series:
    """The samples of ``s`` inside ``x_range``, with one more on each side (the line reaches
    the plot's edges; the clip path cuts it there)."""
    sx, sy = as_array(s.x), as_array(s.y)
    keep = np.flatnonzero((sx >= x_range[0]) & (sx <= x_range[1]))
    if not len(keep):
        return dataclasses.replace(s, x=sx[:0], y=sy[:0])
    a, b = max(int(keep[0]) - 1, 0), min(int(keep[-1]) + 2, len(sx))
    return dataclasses.replace(s, x=sx[a:b], y=sy[a:b])


def _lines(frame: Frame, series: Sequence[Series]) -> list[str]:
    out = []
    for i, s in enumerate(series):
        sx, sy = as_array(s.x), as_array(s.y)
        colour, dash = s.look(i)
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        for run in finite_runs(sx, sy):
            px, py = minmax_columns(frame.xs(sx[run]), frame.ys(sy[run]))
            if len(px) == 1:
                out.append(
                    f'<circle cx="{coord(px[0])}" cy="{coord(py[0])}" r="1.8" fill="{colour}"/>'
                )
                continue
            out.append(
                f'<polyline points="{points(px, py)}" fill="none" stroke="{colour}" '
                f'stroke-width="{s.width:g}" stroke-linejoin="round"{dash_attr}/>'
            )
    return out


def _shows(s: Series, y_range: tuple[float, float]) -> bool:
    """Whether ``s`` (already windowed to the x range) passes through ``y_range``."""
    y = as_array(s.y)
    y = y[np.isfinite(y)]
    return bool(len(y)) and float(y.min()) <= y_range[1] and float(y.max()) >= y_range[0]


def _y_extent(
    ys: list[np.ndarray],
    bands: Sequence[Band],
    hlines: Sequence[HLine],
    y_range: tuple[float, float] | None,
) -> tuple[float, float]:
    """The y range to tick: ``y_range`` as given, else every finite value, band and reference
    line with 2 % headroom (a bound at the data's edge is not drawn on the frame)."""
    if y_range is not None:
        return y_range
    uppers = [as_array(b.upper) for b in bands]
    refs = np.array([h.y for h in hlines], dtype=np.float64)
    lo, hi = _finite_extent([*ys, *uppers, refs]) or (0.0, 1.0)
    pad = 0.02 * (hi - lo)
    return lo - pad, hi + pad


def _legend_items(
    series: Sequence[Series],
    bands: Sequence[Band],
    regions: Sequence[Region],
    intervals: bool,
    rows: bool,
    marker: Marker | None,
) -> list[LegendItem]:
    items = [
        LegendItem(s.label, i if s.style is None else s.style, "line", s.colour, s.dash)
        for i, s in enumerate(series)
        if s.label
    ] + [LegendItem(b.label, b.style, "band") for b in bands if b.label]
    items += [LegendItem(r.label, 0, "region") for r in regions[:1] if r.label]
    items += [LegendItem("violation intervals", 0, "interval")] if intervals else []
    items += [LegendItem("violation intervals (per run, below)", 0, "interval")] if rows else []
    items += [LegendItem(marker.legend, 0, "marker")] if marker is not None else []
    return items


def line_plot(
    series: Sequence[Series],
    *,
    title: str,
    x_label: str,
    y_label: str,
    bands: Sequence[Band] = (),
    hlines: Sequence[HLine] = (),
    spans: Sequence[Span] = (),
    regions: Sequence[Region] = (),
    intervals: Sequence[tuple[float, float]] = (),
    marker: Marker | None = None,
    violations: Sequence[ViolationRow] = (),
    requirements: Sequence[RequirementMark] = (),
    symlog: float | None = None,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    width: float = WIDTH,
    height: float = 300,
) -> str:
    """A line plot with a legend above it; NaN values break a line (a gap), never raise.

    The y range covers every finite value, band and reference line (``x_range`` and
    ``y_range`` fix them instead: a zoomed panel, its data clipped to the plot area); long
    series are reduced to the minimum and maximum per pixel column. ``regions`` are hatched
    (unsafe: beyond a bound), ``intervals`` of x tinted and barred on the time axis (where a
    bound is violated), ``marker`` a labelled point (the worst margin); ``violations``: one
    row per run under the plot, its violation intervals barred in its colour (the rows with
    none inside the x range left out); ``requirements``: the violated requirements judged on
    this signal, each at its worst instant; ``symlog``: a symmetric-log y axis, linear within
    +-``symlog`` (values decades apart all readable). With ``y_range``, the legend lists only
    the series that show inside it.
    """
    if x_range is not None:  # the samples the (nice) zoomed axis shows
        shown, _ = axis_ticks(x_range, None, width, height)
        series = [_window(s, (shown[0], shown[-1])) for s in series]
    if y_range is not None:
        series = [s if _shows(s, y_range) else dataclasses.replace(s, label="") for s in series]
    xs = [as_array(s.x) for s in series] + [as_array(b.x) for b in bands]
    ys = [as_array(s.y) for s in series] + [as_array(b.lower) for b in bands]
    x_ext = x_range or _finite_extent(xs) or (0.0, 1.0)
    has_data = any(finite_runs(x, y) for x, y in zip(xs, ys, strict=True))
    if y_range is not None:
        hlines = [h for h in hlines if y_range[0] <= h.y <= y_range[1]]
    x_ticks, y_ticks, y_labels, y_ends = axis_ticks_and_ends(
        x_ext, _y_extent(ys, bands, hlines, y_range), symlog, width, height
    )

    # Fixed minimum margins keep the plot areas of stacked figures aligned (same time axis).
    left = max(MIN_LEFT, 34 + max(text_width(t, SMALL) for t in y_labels))
    ref_w = max((text_width(h.label, SMALL) for h in hlines), default=0.0)
    x_last = text_width(format_ticks(x_ticks)[-1], SMALL) / 2
    plot_w = width - left - max(ref_w + 12, x_last + 6, MIN_RIGHT)
    rows = shown_rows(violations, x_ticks[0], x_ticks[-1])
    items = _legend_items(series, bands, regions, bool(intervals), bool(rows), marker)
    title_room = width - left - 6
    title_h = title_height(title, title_room)
    legend_parts, legend_h = legend(items, left, plot_w, title_h)
    strip_h = 15.0 if any(s.label for s in spans) else 0.0
    rows_h = 18.0 + ROW_H * len(rows) if rows else 0.0
    top = title_h + legend_h + strip_h + 6
    total_h = height + legend_h + strip_h + rows_h + title_h - TITLE_H
    frame = Frame(
        left,
        top,
        plot_w,
        total_h - top - BOTTOM - rows_h,
        x_ticks[0],
        x_ticks[-1],
        *y_ends,
        linthresh=symlog,
    )

    out = svg_open(width, total_h, title)
    out.append(title_text(left, title, title_room))
    out += legend_parts
    cid = clip_id(frame, title)
    out.append(
        f'<clipPath id="{cid}"><rect x="{coord(frame.left)}" y="{coord(frame.top)}" '
        f'width="{coord(frame.width)}" height="{coord(frame.height)}"/></clipPath>'
    )
    out += _spans(frame, spans)
    out += draw_regions(frame, regions, f"{cid}-unsafe")
    out += draw_intervals(frame, intervals)
    out += y_axis(frame, y_ticks, y_label, y_labels)
    out += x_axis(frame, x_ticks, x_label)
    if rows:
        out.append(
            text(
                frame.left,
                frame.bottom + BOTTOM + 10,
                "violation intervals per run (beyond a bound):",
                size=SMALL - 1,
            )
        )
        out += draw_violation_rows(frame, rows, frame.bottom + BOTTOM + 14)
    out += [f'<g clip-path="url(#{cid})">', *_bands(frame, bands), "</g>"]
    out += _hlines(frame, hlines)
    out += [f'<g clip-path="url(#{cid})">', *_lines(frame, series), "</g>"]
    out += draw_marker(frame, marker)
    out += draw_requirement_marks(frame, requirements)
    if not has_data:
        out.append(
            text(left + plot_w / 2, top + frame.height / 2, "no finite data", anchor="middle")
        )
    out.append(frame.box())
    out.append("</svg>")
    return "\n".join(out)
