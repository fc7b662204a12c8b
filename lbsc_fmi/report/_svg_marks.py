"""What a line plot of :mod:`lbsc_fmi.report.svg` marks on top of its data: regions of y that
are unsafe (beyond a bound: hatched), intervals of x where a bound is violated (a bar on the
time axis and a tint over the plot), and one marked point (the worst margin) with its label."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

from lbsc_fmi.report._svg_base import (
    SMALL,
    UNSAFE,
    Frame,
    coord,
    marker_glyph,
    text,
    text_width,
)
from lbsc_fmi.report._text import xml_escape

__all__ = [
    "ROW_H",
    "Marker",
    "Region",
    "RequirementMark",
    "ViolationRow",
    "clip_id",
    "draw_intervals",
    "draw_marker",
    "draw_regions",
    "draw_requirement_marks",
    "draw_violation_rows",
    "shown_rows",
]

ROW_H = 13.0  # one violation row under the plot


@dataclass(frozen=True)
class Region:
    """A band of y beyond a bound (``lower`` or ``upper`` None: up to the plot's edge)."""

    lower: float | None
    upper: float | None
    label: str = "unsafe"


@dataclass(frozen=True)
class Marker:
    """One marked point (the worst margin), labelled next to it."""

    x: float
    y: float
    label: str
    legend: str = "worst margin"  # its legend entry


@dataclass(frozen=True)
class RequirementMark:
    """A violated requirement on the plot of the signal it judges: a dashed vertical line at
    its worst instant ``x`` (None: it has no one instant, or it is not known) and its label."""

    requirement: str
    x: float | None
    margin: float
    label: str


@dataclass(frozen=True)
class ViolationRow:
    """One run's violation intervals, drawn as a thin bar in its colour in a row of its own
    under the plot (labelled with ``label``, the run), so that runs never merge."""

    label: str
    intervals: tuple[tuple[float, float], ...]
    colour: str


def shown_rows(rows: Sequence[ViolationRow], x0: float, x1: float) -> list[ViolationRow]:
    """The rows with an interval inside [``x0``, ``x1``] (the others have nothing to show)."""
    return [r for r in rows if any(b >= x0 and a <= x1 for a, b in r.intervals)]


def draw_violation_rows(frame: Frame, rows: Sequence[ViolationRow], top: float) -> list[str]:
    """Under the plot from ``top``: per row, the run's name right-aligned in the left margin,
    a faint track across the plot's width and a bar (at least 2 units wide, so that a
    one-sample violation shows) over each violation interval."""
    out = []
    for k, row in enumerate(rows):
        y = top + k * ROW_H
        spans = ";".join(f"{a:g}/{b:g}" for a, b in row.intervals)  # for checks: data units
        out.append(
            f'<g class="violation-row" data-run="{xml_escape(row.label)}" data-intervals="{spans}">'
            + text(frame.left - 6, y + 9, row.label, size=SMALL - 1, anchor="end")
            + f'<rect x="{coord(frame.left)}" y="{coord(y + 4)}" width="{coord(frame.width)}" '
            f'height="3" fill="#eee"/>'
        )
        for a, b in row.intervals:
            a, b = max(a, frame.x0), min(b, frame.x1)
            if b < a:
                continue
            pa, pb = frame.x(a), frame.x(b)
            if pb - pa < 2:
                pa, pb = (pa + pb) / 2 - 1, (pa + pb) / 2 + 1
            out.append(
                f'<rect class="violation-bar" x="{coord(pa)}" y="{coord(y + 1)}" '
                f'width="{coord(pb - pa)}" height="9" fill="{row.colour}" stroke="{UNSAFE}" '
                f'stroke-width="0.6"/>'
            )
        out.append("</g>")
    return out


def clip_id(frame: Frame, title: str) -> str:
    """A page-unique id for this plot area (the frame and title decide it)."""
    key = repr((frame, title)).encode()
    return "clip-" + hashlib.sha1(key).hexdigest()[:10]


def draw_regions(frame: Frame, regions: Sequence[Region], pid: str) -> list[str]:
    """Unsafe bands: a light tint and diagonal hatching (still visible in grey print)."""
    if not regions:
        return []
    out = [
        f'<defs><pattern id="{pid}" width="7" height="7" patternUnits="userSpaceOnUse" '
        f'patternTransform="rotate(45)"><line x1="0" y1="0" x2="0" y2="7" '
        f'stroke="{UNSAFE}" stroke-width="1" stroke-opacity="0.45"/></pattern></defs>'
    ]
    for r in regions:
        lo = frame.y0 if r.lower is None else max(r.lower, frame.y0)
        hi = frame.y1 if r.upper is None else min(r.upper, frame.y1)
        if hi <= lo:
            continue
        y_top, y_bottom = frame.y(hi), frame.y(lo)
        attrs = (
            f'x="{coord(frame.left)}" y="{coord(y_top)}" width="{coord(frame.width)}" '
            f'height="{coord(y_bottom - y_top)}"'
        )
        out.append(f'<rect {attrs} fill="{UNSAFE}" fill-opacity="0.06"/>')
        out.append(f'<rect {attrs} fill="url(#{pid})"/>')
    return out


def draw_intervals(frame: Frame, intervals: Sequence[tuple[float, float]]) -> list[str]:
    """Violation intervals: a tint over the plot and a solid bar along the time axis (at least
    2 units wide, so a one-sample violation shows)."""
    out = []
    for a, b in intervals:
        a, b = max(a, frame.x0), min(b, frame.x1)
        if b < a:
            continue
        pa, pb = frame.x(a), frame.x(b)
        if pb - pa < 2:
            mid = (pa + pb) / 2
            pa, pb = mid - 1, mid + 1
        w = coord(pb - pa)
        out.append(
            f'<rect x="{coord(pa)}" y="{coord(frame.top)}" width="{w}" '
            f'height="{coord(frame.height)}" fill="{UNSAFE}" fill-opacity="0.10"/>'
        )
        out.append(
            f'<rect x="{coord(pa)}" y="{coord(frame.bottom - 5)}" width="{w}" height="5" '
            f'fill="{UNSAFE}"/>'
        )
    return out


def draw_marker(frame: Frame, marker: Marker | None) -> list[str]:
    """The marker and its label, on a white halo, placed inside the plot area."""
    if marker is None or not (frame.x0 <= marker.x <= frame.x1):
        return []
    cx, cy = frame.x(marker.x), frame.y(min(max(marker.y, frame.y0), frame.y1))
    w = text_width(marker.label, SMALL)
    right = cx + 12 + w <= frame.right - 4
    lx = cx + 12 if right else cx - 12
    above = cy - 10 > frame.top + SMALL
    ly = cy - 8 if above else cy + SMALL + 8
    halo = ' stroke="#fff" stroke-width="4" paint-order="stroke" font-weight="bold"'
    anchor = "start" if right else "end"
    return [
        marker_glyph(cx, cy),
        text(lx, ly, marker.label, size=SMALL, anchor=anchor, extra=halo),
    ]


def draw_requirement_marks(frame: Frame, marks: Sequence[RequirementMark]) -> list[str]:
    """Each mark a dashed vertical line at its instant (inside the time axis) with its label at
    the top of the plot area, one label line below the other; a mark with no instant is its
    label alone, at the top right."""
    out = []
    halo = ' stroke="#fff" stroke-width="4" paint-order="stroke" font-weight="bold"'
    for k, mark in enumerate(marks):
        y = frame.top + SMALL + 3 + k * (SMALL + 4)
        attrs = (
            f'class="requirement-mark" data-requirement="{xml_escape(mark.requirement)}" '
            f'data-margin="{mark.margin:.6g}"'
        )
        if mark.x is None or not (frame.x0 <= mark.x <= frame.x1):
            label = text(frame.right - 6, y, mark.label, size=SMALL, anchor="end", extra=halo)
            out.append(f"<g {attrs}>{label}</g>")
            continue
        cx = frame.x(mark.x)
        right = cx + 6 + text_width(mark.label, SMALL) <= frame.right - 4
        lx, anchor = (cx + 6, "start") if right else (cx - 6, "end")
        out.append(
            f'<g {attrs} data-time="{mark.x:.6g}"><path d="M{coord(cx)} {coord(frame.top)}'
            f'V{coord(frame.bottom)}" stroke="{UNSAFE}" stroke-width="1.4" '
            f'stroke-dasharray="6 3" fill="none"/>'
            + text(lx, y, mark.label, size=SMALL, anchor=anchor, extra=halo)
            + "</g>"
        )
    return out
