"""Axis ticks at "nice" values (1, 2, 2.5 or 5 times a power of ten) and their labels."""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise

__all__ = [
    "axis_ticks",
    "axis_ticks_and_ends",
    "format_number",
    "format_ticks",
    "nice_step",
    "nice_ticks",
    "symlog_labels",
    "symlog_ticks",
]

_MANTISSAS = (1.0, 2.0, 2.5, 5.0, 10.0)
MINUS = "\u2212"


def nice_step(span: float, target: int = 5) -> float:
    """The smallest nice step that cuts ``span`` into at most about ``target`` intervals."""
    if not (math.isfinite(span) and span > 0):
        raise ValueError(f"span must be finite and positive, got {span!r}")
    raw = span / max(target, 1)
    magnitude = 10.0 ** math.floor(math.log10(raw))
    for mantissa in _MANTISSAS:
        if raw <= mantissa * magnitude * (1 + 1e-9):
            return mantissa * magnitude
    return 10.0 * magnitude  # pragma: no cover - the loop always returns


def nice_ticks(lo: float, hi: float, target: int = 5) -> list[float]:
    """Ticks at multiples of a nice step, from at or below ``lo`` to at or above ``hi``.

    A zero-width range is widened (by 10 % of its value, or by 1 around zero) so that a constant
    series still gets an axis.
    """
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"range must be finite, got [{lo!r}, {hi!r}]")
    lo, hi = min(lo, hi), max(lo, hi)
    if hi - lo <= 1e-12 * max(abs(lo), abs(hi), 1e-300):
        pad = abs(lo) * 0.1 if lo != 0 else 1.0
        lo, hi = lo - pad, hi + pad
    step = nice_step(hi - lo, target)
    first = math.floor(lo / step + 1e-9)
    last = math.ceil(hi / step - 1e-9)
    digits = _decimals(step) + 2
    return [round(k * step, digits) + 0.0 for k in range(first, last + 1)]


def symlog_ticks(lo: float, hi: float, linthresh: float, every: int = 1) -> list[float]:
    """Ticks of a symmetric-log axis inside [``lo``, ``hi``]: 0 and +-``linthresh`` times
    every ``every``-th power of ten from 10."""
    out = [0.0] if lo <= 0 <= hi else []
    for sign, end in ((-1.0, -lo), (1.0, hi)):
        k = 1  # +-linthresh itself would crowd 0's label
        while linthresh * 10.0**k <= end * (1 + 1e-9):
            out.append(sign * round(linthresh * 10.0**k, 12))
            k += max(every, 1)
    return sorted(out)


def symlog_labels(ticks: Sequence[float]) -> list[str]:
    """Labels of symmetric-log ticks (decades apart: each with its own decimals)."""
    return [format_number(t, 1) for t in ticks]


def _decimals(step: float) -> int:
    """Decimals needed to write every multiple of ``step`` exactly (in plain notation)."""
    for d in range(0, 16):
        if abs(round(step, d) - step) <= 1e-9 * step:
            return d
    return 16


def _minus(text: str) -> str:
    return MINUS + text[1:] if text.startswith("-") else text


def format_ticks(ticks: Sequence[float]) -> list[str]:
    """Labels for ``ticks`` with one common number of decimals (scientific for huge or tiny)."""
    if not ticks:
        return []
    step = min((b - a for a, b in pairwise(ticks) if b > a), default=1.0)
    biggest = max(abs(t) for t in ticks)
    if biggest >= 1e6 or (biggest > 0 and step < 1e-4):
        for digits in range(3, 17):  # as many significant digits as it takes to tell apart
            labels = [f"{t:.{digits}g}" for t in ticks]
            if len(set(labels)) == len(labels):
                break
    else:
        d = _decimals(step)
        labels = [f"{t:.{d}f}" for t in ticks]
    return [_minus("0" if float(s) == 0 else s) for s in labels]


def format_number(value: float | None, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits for reading; an em dash for missing/NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "\u2014"
    if math.isinf(value):
        return "\u221e" if value > 0 else MINUS + "\u221e"
    if value == 0:
        return "0"
    if isinstance(value, int) and not isinstance(value, bool):
        return _minus(str(value))
    magnitude = math.floor(math.log10(abs(value)))
    if -4 <= magnitude < 6:
        decimals = max(0, digits - 1 - magnitude)
        return _minus(f"{value:.{decimals}f}")
    return _minus(f"{value:.{digits - 1}e}")


def axis_ticks(
    x_range: tuple[float, float], y_range: tuple[float, float] | None, width: float, height: float
) -> tuple[list[float], list[float]]:
    """The x and y ticks :func:`~lbsc_fmi.report.svg.line_plot` draws for these ranges (the axes run from the first
    tick to the last): a caption stating a plot's ranges takes them from here."""
    x_ticks = nice_ticks(*x_range, target=max(3, int(width / 90)))
    y_ticks = nice_ticks(*y_range, target=max(3, int(height / 60))) if y_range else []
    return x_ticks, y_ticks


def _symlog_ticks(ends: tuple[float, float], linthresh: float, height: float) -> list[float]:
    """Symmetric-log ticks, every decade or every few (labels at least 20 units apart)."""
    span = sum(math.log10(1 + abs(e) / linthresh) for e in ends if e != 0) or 1.0
    every = max(1, math.ceil(20.0 / max(height - 90, 60) * span))
    return symlog_ticks(*ends, linthresh, every)


def axis_ticks_and_ends(
    x_ext: tuple[float, float],
    y_ext: tuple[float, float],
    symlog: float | None,
    width: float,
    height: float,
) -> tuple[list[float], list[float], list[str], tuple[float, float]]:
    """x ticks, y ticks, y tick labels and the y axis' ends (the ticks' for a linear axis,
    the extent itself for a symmetric-log one)."""
    x_ticks, y_ticks = axis_ticks(x_ext, y_ext, width, height)
    if symlog is None:
        return x_ticks, y_ticks, format_ticks(y_ticks), (y_ticks[0], y_ticks[-1])
    y_ticks = _symlog_ticks(y_ext, symlog, height)
    return x_ticks, y_ticks, symlog_labels(y_ticks), y_ext
