"""The axes both plot kinds of :mod:`lbsc_fmi.report.svg` draw around their plot area: the
title, the y axis with grid lines and the x axis with tick marks, each with its label."""

from __future__ import annotations

from collections.abc import Sequence

from lbsc_fmi.report._svg_base import GRID, INK, SMALL, Frame, coord, text
from lbsc_fmi.report._units import pretty_axis
from lbsc_fmi.report.ticks import format_ticks

__all__ = ["BOTTOM", "TITLE_H", "title_text", "x_axis", "y_axis"]

TITLE_H = 22.0  # height of the title line above the legend
BOTTOM = 44.0  # below the plot area: tick labels and the x label


def title_text(frame_left: float, title: str) -> str:
    return text(frame_left, 15, title, size=14, extra=' font-weight="bold"')


def y_axis(frame: Frame, ticks: Sequence[float], label: str) -> list[str]:
    out = []
    for t, lab in zip(ticks, format_ticks(ticks), strict=True):
        ty = frame.y(t)
        out.append(
            f'<line x1="{coord(frame.left)}" y1="{coord(ty)}" x2="{coord(frame.right)}" '
            f'y2="{coord(ty)}" stroke="{GRID}" stroke-width="0.7"/>'
        )
        out.append(text(frame.left - 5, ty + 4, lab, size=SMALL, anchor="end"))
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
        out.append(text(tx, frame.bottom + 17, lab, size=SMALL, anchor="middle"))
    out.append(text(frame.left + frame.width / 2, frame.bottom + 35, label, anchor="middle"))
    return out
