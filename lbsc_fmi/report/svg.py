"""Small, dependency-free SVG plots for inline use in HTML: line plots (series, a shaded band,
reference lines, shaded time spans) and grouped bar charts.

Every function returns one ``<svg>`` element as a string: a viewBox, ``width="100%"``, no
external references, no scripts, fonts inherited from the page, all text escaped. The palette
is Okabe-Ito (colour-blind safe) and every style also has its own dash pattern or hatching, so
the plots still read when printed in grey.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lbsc_fmi.report._svg_axes import BOTTOM, TITLE_H, title_text, x_axis, y_axis
from lbsc_fmi.report._svg_base import (
    INK,
    MIN_LEFT,
    MIN_RIGHT,
    PALETTE,
    REF,
    SMALL,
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
from lbsc_fmi.report.downsample import (
    FloatArray,
    as_array,
    band_envelope,
    finite_runs,
    minmax_columns,
)
from lbsc_fmi.report.ticks import format_number, format_ticks, nice_ticks

__all__ = [
    "PALETTE",
    "Band",
    "BarSeries",
    "HLine",
    "Series",
    "Span",
    "bar_chart",
    "line_plot",
]


@dataclass(frozen=True)
class Series:
    """One line. ``style`` indexes :data:`PALETTE` (default: the series' position); an empty
    ``label`` leaves it out of the legend."""

    label: str
    x: Sequence[float] | FloatArray
    y: Sequence[float | None] | FloatArray
    style: int | None = None
    width: float = 1.5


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


@dataclass(frozen=True)
class BarSeries:
    """One bar per group; ``None`` draws no bar and writes "n/a"."""

    label: str
    values: Sequence[float | None]
    style: int | None = None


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


def _lines(frame: Frame, series: Sequence[Series]) -> list[str]:
    out = []
    for i, s in enumerate(series):
        sx, sy = as_array(s.x), as_array(s.y)
        colour, dash = style(i if s.style is None else s.style)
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


def line_plot(
    series: Sequence[Series],
    *,
    title: str,
    x_label: str,
    y_label: str,
    bands: Sequence[Band] = (),
    hlines: Sequence[HLine] = (),
    spans: Sequence[Span] = (),
    width: float = 800,
    height: float = 300,
) -> str:
    """A line plot with a legend above it; NaN values break a line (a gap), never raise.

    The y range covers every finite value, band and reference line; long series are reduced
    to the minimum and maximum per pixel column.
    """
    xs = [as_array(s.x) for s in series] + [as_array(b.x) for b in bands]
    ys = [as_array(s.y) for s in series] + [as_array(b.lower) for b in bands]
    uppers = [as_array(b.upper) for b in bands]
    refs = np.array([h.y for h in hlines], dtype=np.float64)
    x_ext = _finite_extent(xs) or (0.0, 1.0)
    has_data = any(finite_runs(x, y) for x, y in zip(xs, ys, strict=True))
    lo, hi = _finite_extent([*ys, *uppers, refs]) or (0.0, 1.0)
    pad = 0.02 * (hi - lo)  # headroom: a bound at the data's edge is not drawn onto the frame
    y_ticks = nice_ticks(lo - pad, hi + pad, target=max(3, int(height / 60)))
    x_ticks = nice_ticks(*x_ext, target=max(3, int(width / 90)))

    # Fixed minimum margins keep the plot areas of stacked figures aligned (same time axis).
    left = max(MIN_LEFT, 34 + max(text_width(t, SMALL) for t in format_ticks(y_ticks)))
    ref_w = max((text_width(h.label, SMALL) for h in hlines), default=0.0)
    x_last = text_width(format_ticks(x_ticks)[-1], SMALL) / 2
    plot_w = width - left - max(ref_w + 12, x_last + 6, MIN_RIGHT)
    items = [
        LegendItem(s.label, i if s.style is None else s.style, "line")
        for i, s in enumerate(series)
        if s.label
    ] + [LegendItem(b.label, b.style, "band") for b in bands if b.label]
    legend_parts, legend_h = legend(items, left, plot_w, TITLE_H)
    strip_h = 15.0 if any(s.label for s in spans) else 0.0
    top = TITLE_H + legend_h + strip_h + 6
    total_h = height + legend_h + strip_h
    frame = Frame(
        left, top, plot_w, total_h - top - BOTTOM, x_ticks[0], x_ticks[-1], y_ticks[0], y_ticks[-1]
    )

    out = svg_open(width, total_h, title)
    out.append(title_text(left, title))
    out += legend_parts
    out += _spans(frame, spans)
    out += y_axis(frame, y_ticks, y_label)
    out += x_axis(frame, x_ticks, x_label)
    out += _bands(frame, bands)
    out += _hlines(frame, hlines)
    out += _lines(frame, series)
    if not has_data:
        out.append(
            text(left + plot_w / 2, top + frame.height / 2, "no finite data", anchor="middle")
        )
    out.append(frame.box())
    out.append("</svg>")
    return "\n".join(out)


def _patterns(styles: Sequence[int], prefix: str) -> tuple[list[str], dict[int, str]]:
    """One fill per style: the colour with white hatching that differs per style (for grey
    print). Pattern ids carry a content hash so several charts can share one page."""
    defs: list[str] = []
    ids: dict[int, str] = {}
    marks = {
        0: "",
        1: '<line x1="0" y1="0" x2="0" y2="6" stroke="#fff" stroke-width="2"/>',
        2: '<circle cx="3" cy="3" r="1.3" fill="#fff"/>',
        3: '<path d="M0 3H6M3 0V6" stroke="#fff" stroke-width="1.4"/>',
    }
    for st in dict.fromkeys(styles):
        colour, _ = style(st)
        pid = f"{prefix}-{st}"
        ids[st] = pid
        kind = st % 4
        rotate = ' patternTransform="rotate(45)"' if kind in (1, 3) else ""
        defs.append(
            f'<pattern id="{pid}" width="6" height="6" patternUnits="userSpaceOnUse"{rotate}>'
            f'<rect width="6" height="6" fill="{colour}"/>{marks[kind]}</pattern>'
        )
    return defs, ids


def _bars(
    frame: Frame,
    groups: Sequence[str],
    series: Sequence[BarSeries],
    styles: Sequence[int],
    pattern_ids: dict[int, str],
) -> list[str]:
    out = []
    group_w = frame.width / max(len(groups), 1)
    bar_w = group_w * 0.8 / max(len(series), 1)
    label_size = min(SMALL, max(7.0, bar_w / 3.6))
    base = frame.y(0.0)
    for g, name in enumerate(groups):
        gx = frame.left + g * group_w + group_w * 0.1
        for k, (s, st) in enumerate(zip(series, styles, strict=True)):
            x = gx + k * bar_w
            v = s.values[g] if g < len(s.values) else None
            cx = x + bar_w / 2
            if v is None or not math.isfinite(v):
                out.append(text(cx, base - 4, "n/a", size=label_size, anchor="middle"))
                continue
            vy = frame.y(v)
            out.append(
                f'<rect x="{coord(x + 1)}" y="{coord(min(vy, base))}" '
                f'width="{coord(max(bar_w - 2, 1))}" height="{coord(abs(base - vy))}" '
                f'fill="url(#{pattern_ids[st]})" stroke="{INK}" stroke-width="0.6"/>'
            )
            ly = vy - 4 if v >= 0 else vy + label_size + 2
            out.append(text(cx, ly, format_number(v), size=label_size, anchor="middle"))
        out.append(
            text(
                frame.left + (g + 0.5) * group_w,
                frame.bottom + 17,
                name,
                size=SMALL,
                anchor="middle",
            )
        )
    out.append(
        f'<line x1="{coord(frame.left)}" y1="{coord(base)}" x2="{coord(frame.right)}" '
        f'y2="{coord(base)}" stroke="{INK}" stroke-width="0.9"/>'
    )
    return out


def bar_chart(
    groups: Sequence[str],
    series: Sequence[BarSeries],
    *,
    title: str,
    y_label: str,
    width: float = 800,
    height: float = 300,
) -> str:
    """Grouped bars: one group per entry of ``groups``, one bar per series in each group, the
    value written above every bar."""
    styles = [i if s.style is None else s.style for i, s in enumerate(series)]
    values = [v for s in series for v in s.values if v is not None and math.isfinite(v)]
    lo, hi = min([0.0, *values]), max([0.0, *values])
    if hi == lo:
        hi = 1.0
    # Headroom above the tallest bar for its value label.
    y_ticks = nice_ticks(lo, hi * 1.08 if hi > 0 else hi, target=max(3, int(height / 60)))
    left = max(MIN_LEFT, 34 + max(text_width(t, SMALL) for t in format_ticks(y_ticks)))
    plot_w = width - left - MIN_RIGHT
    digest = hashlib.sha1(
        repr((title, list(groups), [(s.label, list(s.values)) for s in series])).encode()
    ).hexdigest()[:10]
    defs, pattern_ids = _patterns(styles, f"bars-{digest}")
    items = [LegendItem(s.label, st, "bar") for s, st in zip(series, styles, strict=True)]
    legend_parts, legend_h = legend(items, left, plot_w, TITLE_H, pattern_ids)
    top = TITLE_H + legend_h + 8
    total_h = height + legend_h
    frame = Frame(left, top, plot_w, total_h - top - BOTTOM, 0.0, 1.0, y_ticks[0], y_ticks[-1])

    out = svg_open(width, total_h, title)
    out.append(f"<defs>{''.join(defs)}</defs>")
    out.append(title_text(left, title))
    out += legend_parts
    out += y_axis(frame, y_ticks, y_label)
    out += _bars(frame, groups, series, styles, pattern_ids)
    out.append(frame.box())
    out.append("</svg>")
    return "\n".join(out)
