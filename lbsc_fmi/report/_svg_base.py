"""SVG building blocks shared by the plots: palette, escaped text, coordinates, the legend,
and the mapping from data to plot-area coordinates."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lbsc_fmi.report._text import xml_escape
from lbsc_fmi.report.downsample import FloatArray

__all__ = [
    "FONT",
    "GRID",
    "INK",
    "MIN_LEFT",
    "MIN_RIGHT",
    "PALETTE",
    "REF",
    "SMALL",
    "UNSAFE",
    "WIDTH",
    "Frame",
    "LegendItem",
    "coord",
    "legend",
    "marker_glyph",
    "points",
    "style",
    "svg_open",
    "text",
    "text_width",
]

# (colour, dash pattern); blue, vermillion, bluish green, reddish purple, orange, sky blue, black.
PALETTE: tuple[tuple[str, str], ...] = (
    ("#0072B2", ""),
    ("#D55E00", "7 3"),
    ("#009E73", "2 2"),
    ("#CC79A7", "9 3 2 3"),
    ("#E69F00", "14 4"),
    ("#56B4E9", "4 2 1 2 1 2"),
    ("#000000", "1 3"),
)
INK = "#222"
GRID = "#d9d9d9"
REF = "#444"
FONT = 13.0
SMALL = 12.0
MIN_LEFT = 78.0
MIN_RIGHT = 84.0
WIDTH = 960.0  # viewBox width of every plot: drawn across the page at about 1:1
UNSAFE = "#B00000"  # unsafe regions, violation intervals and the worst-margin marker


def style(index: int) -> tuple[str, str]:
    return PALETTE[index % len(PALETTE)]


def text_width(text: str, size: float) -> float:
    """A rough width estimate for a proportional sans-serif font (no font metrics here)."""
    return 0.6 * size * len(text)


def coord(value: float) -> str:
    """A coordinate: one decimal is well below a pixel and keeps the file small."""
    text = f"{value:.1f}"
    if text.endswith(".0"):
        text = text[:-2]
    return "0" if text == "-0" else text


def text(
    x: float, y: float, content: str, *, size: float = FONT, anchor: str = "start", extra: str = ""
) -> str:
    return (
        f'<text x="{coord(x)}" y="{coord(y)}" font-size="{size:g}" text-anchor="{anchor}" '
        f'fill="{INK}"{extra}>{xml_escape(content)}</text>'
    )


def svg_open(width: float, height: float, title: str) -> list[str]:
    return [
        f'<svg viewBox="0 0 {coord(width)} {coord(height)}" width="100%" role="img" '
        f'class="plot" preserveAspectRatio="xMidYMid meet">',
        f"<title>{xml_escape(title)}</title>",
        f'<rect x="0" y="0" width="{coord(width)}" height="{coord(height)}" fill="#fff"/>',
    ]


@dataclass(frozen=True)
class LegendItem:
    label: str
    style: int
    kind: str  # "line" | "band" | "bar" | "region" | "interval" | "marker"
    colour: str | None = None  # a line's own colour and dash pattern instead of the style's
    dash: str | None = None


def legend(
    items: Sequence[LegendItem],
    left: float,
    width: float,
    top: float,
    pattern_ids: dict[int, str] | None = None,
) -> tuple[list[str], float]:
    """Legend entries in rows above the plot (never over the data); returns parts, height."""
    if not items:
        return [], 0.0
    parts: list[str] = []
    row_h = 17.0
    x, y = left, top + 11
    for item in items:
        w = 26 + text_width(item.label, SMALL) + 14
        if x > left and x + w > left + width:
            x, y = left, y + row_h
        colour, dash = style(item.style)
        colour, dash = item.colour or colour, item.dash if item.dash is not None else dash
        if item.kind == "line":
            dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
            parts.append(
                f'<line x1="{coord(x)}" y1="{coord(y - 4)}" x2="{coord(x + 22)}" '
                f'y2="{coord(y - 4)}" '
                f'stroke="{colour}" stroke-width="2"{dash_attr}/>'
            )
        elif item.kind == "band":
            parts.append(
                f'<rect x="{coord(x)}" y="{coord(y - 10)}" width="22" height="11" fill="{colour}" '
                f'fill-opacity="0.22" stroke="{colour}" stroke-width="0.8"/>'
            )
        elif item.kind == "region":
            parts.append(
                f'<rect x="{coord(x)}" y="{coord(y - 10)}" width="22" height="11" '
                f'fill="{UNSAFE}" fill-opacity="0.12" stroke="{UNSAFE}" stroke-width="0.8" '
                f'stroke-dasharray="2 1"/>'
            )
        elif item.kind == "interval":
            parts.append(
                f'<rect x="{coord(x)}" y="{coord(y - 7)}" width="22" height="5" fill="{UNSAFE}"/>'
            )
        elif item.kind == "marker":
            parts.append(marker_glyph(x + 11, y - 4))
        else:
            fill = f"url(#{pattern_ids[item.style]})" if pattern_ids else colour
            parts.append(
                f'<rect x="{coord(x)}" y="{coord(y - 10)}" width="22" height="11" fill="{fill}" '
                f'stroke="{INK}" stroke-width="0.6"/>'
            )
        parts.append(text(x + 26, y, item.label, size=SMALL))
        x += w
    return parts, y - top + 6


def marker_glyph(cx: float, cy: float) -> str:
    """The worst-margin marker: a ring with a cross, readable in grey print."""
    return (
        f'<g stroke="{UNSAFE}" stroke-width="1.6" fill="none">'
        f'<circle cx="{coord(cx)}" cy="{coord(cy)}" r="5"/>'
        f'<path d="M{coord(cx - 8)} {coord(cy)}H{coord(cx + 8)}M{coord(cx)} {coord(cy - 8)}'
        f'V{coord(cy + 8)}"/></g>'
    )


def points(px: FloatArray, py: FloatArray) -> str:
    return " ".join(f"{coord(a)},{coord(b)}" for a, b in zip(px, py, strict=True))


@dataclass(frozen=True)
class Frame:
    """The plot area (``left``, ``top``, ``width``, ``height`` in viewBox units) and the data
    ranges it shows."""

    left: float
    top: float
    width: float
    height: float
    x0: float
    x1: float
    y0: float
    y1: float
    #: a symmetric-log y axis: linear within +-linthresh, logarithmic beyond (None: linear)
    linthresh: float | None = None

    def _t(self, values: FloatArray) -> FloatArray:
        if self.linthresh is None:
            return values
        return np.sign(values) * np.log10(1.0 + np.abs(values) / self.linthresh)

    @property
    def right(self) -> float:
        return self.left + self.width

    @property
    def bottom(self) -> float:
        return self.top + self.height

    def x(self, value: float) -> float:
        return self.left + (value - self.x0) / (self.x1 - self.x0) * self.width

    def y(self, value: float) -> float:
        return float(self.ys(np.array([value], dtype=np.float64))[0])

    def xs(self, values: FloatArray) -> FloatArray:
        return self.left + (values - self.x0) / (self.x1 - self.x0) * self.width

    def ys(self, values: FloatArray) -> FloatArray:
        if self.linthresh is None:
            return self.top + (self.y1 - values) / (self.y1 - self.y0) * self.height
        ends = self._t(np.array([self.y0, self.y1], dtype=np.float64))
        v = self._t(np.asarray(values, dtype=np.float64))
        return self.top + (ends[1] - v) / (ends[1] - ends[0]) * self.height

    def box(self) -> str:
        """The frame drawn around the plot area (drawn last, over the data's edges)."""
        return (
            f'<rect x="{coord(self.left)}" y="{coord(self.top)}" width="{coord(self.width)}" '
            f'height="{coord(self.height)}" fill="none" stroke="{INK}" stroke-width="0.9"/>'
        )
