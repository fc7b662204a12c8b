"""Grouped bar charts for :mod:`lbsc_fmi.report.svg`: one group per label, one hatched bar per
series, the value written on every bar without two labels ever overlapping."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass

from lbsc_fmi.report._svg_axes import BOTTOM, TITLE_H, title_height, title_text, y_axis
from lbsc_fmi.report._svg_base import (
    INK,
    MIN_LEFT,
    MIN_RIGHT,
    SMALL,
    WIDTH,
    Frame,
    LegendItem,
    coord,
    legend,
    style,
    svg_open,
    text,
    text_width,
)
from lbsc_fmi.report.ticks import format_number, format_ticks, nice_ticks

__all__ = ["BarSeries", "bar_chart", "bar_labels"]


@dataclass(frozen=True)
class BarSeries:
    """One bar per group; ``None`` draws no bar and writes "n/a"."""

    label: str
    values: Sequence[float | None]
    style: int | None = None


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


def bar_labels(values: Sequence[float | None], bar_w: float) -> tuple[list[str], float, bool]:
    """The value labels of bars ``bar_w`` wide: (labels, font size, rotated). Labels that
    would not fit across their bar are written upright along it, so neighbours never touch."""
    labels = ["n/a" if v is None or not math.isfinite(v) else format_number(v, 3) for v in values]
    size = SMALL
    widest = max((text_width(lab, size) for lab in labels), default=0.0)
    return labels, size, widest > bar_w - 3


def _bars(
    frame: Frame,
    groups: Sequence[str],
    series: Sequence[BarSeries],
    styles: Sequence[int],
    pattern_ids: dict[int, str],
    bar_w: float,
) -> list[str]:
    out = []
    group_w = frame.width / max(len(groups), 1)
    base = frame.y(0.0)
    values = [
        s.values[g] if g < len(s.values) else None for g in range(len(groups)) for s in series
    ]
    labels, size, rotated = bar_labels(values, bar_w)
    k_label = 0
    for g, name in enumerate(groups):
        gx = frame.left + g * group_w + group_w * 0.1
        for k, (s, st) in enumerate(zip(series, styles, strict=True)):
            x = gx + k * bar_w
            v = s.values[g] if g < len(s.values) else None
            label = labels[k_label]
            k_label += 1
            cx = x + bar_w / 2
            vy = base if v is None or not math.isfinite(v) else frame.y(v)
            if v is not None and math.isfinite(v):
                out.append(
                    f'<rect x="{coord(x + 1)}" y="{coord(min(vy, base))}" '
                    f'width="{coord(max(bar_w - 2, 1))}" height="{coord(abs(base - vy))}" '
                    f'fill="url(#{pattern_ids[st]})" stroke="{INK}" stroke-width="0.6"/>'
                )
            up = v is None or not math.isfinite(v) or v >= 0
            if rotated:
                ly = vy - 4 if up else vy + 4
                anchor = "start" if up else "end"
                rot = f' transform="rotate(-90 {coord(cx + size / 3)} {coord(ly)})"'
                out.append(text(cx + size / 3, ly, label, size=size, anchor=anchor, extra=rot))
            else:
                ly = vy - 4 if up else vy + size + 2
                out.append(text(cx, ly, label, size=size, anchor="middle"))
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
    width: float = WIDTH,
    height: float = 300,
) -> str:
    """Grouped bars: one group per entry of ``groups``, one bar per series in each group, the
    value written on every bar (upright when it does not fit across the bar)."""
    styles = [i if s.style is None else s.style for i, s in enumerate(series)]
    values = [v for s in series for v in s.values if v is not None and math.isfinite(v)]
    lo, hi = min([0.0, *values]), max([0.0, *values])
    if hi == lo:
        hi = 1.0
    left0 = MIN_LEFT + 10
    plot_w0 = width - left0 - MIN_RIGHT
    bar_w = plot_w0 / max(len(groups), 1) * 0.8 / max(len(series), 1)
    labels, size, rotated = bar_labels([v for s in series for v in s.values], bar_w)
    # Headroom above the tallest bar for its value label (its length when written upright).
    need = max((text_width(lab, size) for lab in labels), default=0.0) + 8 if rotated else 20
    room = need / max(height - 80, 1)
    y_ticks = nice_ticks(lo, hi * (1 + room) if hi > 0 else hi, target=max(3, int(height / 60)))
    left = max(MIN_LEFT, 34 + max(text_width(t, SMALL) for t in format_ticks(y_ticks)))
    plot_w = width - left - MIN_RIGHT
    bar_w = plot_w / max(len(groups), 1) * 0.8 / max(len(series), 1)
    digest = hashlib.sha1(
        repr((title, list(groups), [(s.label, list(s.values)) for s in series])).encode()
    ).hexdigest()[:10]
    defs, pattern_ids = _patterns(styles, f"bars-{digest}")
    items = [LegendItem(s.label, st, "bar") for s, st in zip(series, styles, strict=True)]
    title_h = title_height(title, width - left - 6)
    legend_parts, legend_h = legend(items, left, plot_w, title_h, pattern_ids)
    top = title_h + legend_h + 8
    total_h = height + legend_h + title_h - TITLE_H
    frame = Frame(left, top, plot_w, total_h - top - BOTTOM, 0.0, 1.0, y_ticks[0], y_ticks[-1])

    out = svg_open(width, total_h, title)
    out.append(f"<defs>{''.join(defs)}</defs>")
    out.append(title_text(left, title, width - left - 6))
    out += legend_parts
    out += y_axis(frame, y_ticks, y_label)
    out += _bars(frame, groups, series, styles, pattern_ids, bar_w)
    out.append(frame.box())
    out.append("</svg>")
    return "\n".join(out)
