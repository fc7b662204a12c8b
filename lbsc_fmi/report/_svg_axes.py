"""The axes both plot kinds of :mod:`lbsc_fmi.report.svg` draw around their plot area: the
title, the y axis with grid lines and the x axis with tick marks, each with its label."""

from __future__ import annotations

from collections.abc import Sequence

from lbsc_fmi.report._svg_base import GRID, INK, SMALL, Frame, coord, text, text_width
from lbsc_fmi.report._units import pretty_axis
from lbsc_fmi.report.ticks import format_ticks

__all__ = ["BOTTOM", "TITLE_H", "title_height", "title_text", "wrap_title", "x_axis", "y_axis"]

TITLE_H = 22.0  # height of the title line above the legend
BOTTOM = 44.0  # below the plot area: tick labels and the x label


TITLE_SIZE = 14.0
TITLE_LINE = 18.0  # the height of each further title line


def wrap_title(title: str, width: float) -> list[str]:
    """``title`` broken at spaces into lines of at most ``width`` units (bold: wider)."""
    lines: list[str] = []
    for word in title.split():
        if lines and text_width(f"{lines[-1]} {word}", TITLE_SIZE) * 1.08 <= width:
            lines[-1] += f" {word}"
        else:
            lines.append(word)
    return lines or [""]


def title_text(frame_left: float, title: str, width: float | None = None) -> str:
    """The title, bold, from the plot area's left edge; with ``width`` (the room to the
    viewBox's right edge) wrapped into lines (:func:`title_height` gives their height)."""
    lines = [title] if width is None else wrap_title(title, width)
    return "\n".join(
        text(frame_left, 15 + TITLE_LINE * i, line, size=TITLE_SIZE, extra=' font-weight="bold"')
        for i, line in enumerate(lines)
    )


def title_height(title: str, width: float) -> float:
    """The height the wrapped title takes above the legend."""
    return TITLE_H + TITLE_LINE * (len(wrap_title(title, width)) - 1)


def y_axis(
    frame: Frame, ticks: Sequence[float], label: str, labels: Sequence[str] | None = None
) -> list[str]:
    out = []
    for t, lab in zip(ticks, format_ticks(ticks) if labels is None else labels, strict=True):
        ty = frame.y(t)
        out.append(
            f'<line x1="{coord(frame.left)}" y1="{coord(ty)}" x2="{coord(frame.right)}" '
            f'y2="{coord(ty)}" stroke="{GRID}" stroke-width="0.7"/>'
        )
        out.append(
            f'<g class="y-tick">{text(frame.left - 5, ty + 4, lab, size=SMALL, anchor="end")}</g>'
        )
    cy = frame.top + frame.height / 2
    out.append(
        text(
            14,
            cy,
            pretty_axis(label),
            anchor="middle",
            extra=f' transform="rotate(-90 14 {coord(cy)})"',
        )
    )
    return out


def x_axis(frame: Frame, ticks: Sequence[float], label: str) -> list[str]:
    out = []
    for t, lab in zip(ticks, format_ticks(ticks), strict=True):
        tx = frame.x(t)
        out.append(
            f'<line x1="{coord(tx)}" y1="{coord(frame.bottom)}" x2="{coord(tx)}" '
            f'y2="{coord(frame.bottom + 4)}" stroke="{INK}" stroke-width="0.8"/>'
        )
        out.append(
            f'<g class="x-tick">{text(tx, frame.bottom + 17, lab, size=SMALL, anchor="middle")}</g>'
        )
    out.append(text(frame.left + frame.width / 2, frame.bottom + 35, label, anchor="middle"))
    return out
