"""A safety quantity's margins to its bounds: the worst point of each run, the violation
intervals, and the thresholds that decide when a figure gets a zoomed panel."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.figures import Columns
from lbsc_fmi.report.ticks import format_number

__all__ = [
    "ZOOM_BELOW",
    "ZOOM_HEIGHT",
    "Worst",
    "axis_unit",
    "bound_pair",
    "format_time",
    "violation_intervals",
    "worst_point",
]


#: A worst margin below this fraction of the plotted range gets a zoomed panel of its own.
ZOOM_BELOW = 0.03
ZOOM_HEIGHT = 230.0

_Bounds = tuple[float | None, float | None]  # (lower, upper); None: no such bound


def axis_unit(y_label: str) -> str:
    """The unit in an axis label's brackets (``"headway [m]"``: ``"m"``; none: "")."""
    return y_label[y_label.find("[") + 1 : y_label.rfind("]")] if "[" in y_label else ""


def format_time(value: float) -> str:
    """A time (or a duration) in s for a caption: 4 significant digits from 1 s up, 3 below."""
    return format_number(value, 4) if abs(value) >= 1 else format_number(value, 3)


def bound_pair(lines: Mapping[str, float]) -> tuple[float | None, float | None]:
    """The lower and upper bound among a plot's lines (labels ``min``/``max``...), if any."""
    lows = [float(v) for k, v in lines.items() if k.lower().startswith(("min", "lower"))]
    highs = [float(v) for k, v in lines.items() if k.lower().startswith(("max", "upper"))]
    return (max(lows) if lows else None, min(highs) if highs else None)


@dataclass(frozen=True)
class Worst:
    """Where a signal comes closest to (or goes furthest beyond) its bounds."""

    run: str
    time: float
    value: float
    margin: float | None  # value - lower or upper - value (None: no bound, the minimum)
    bound: float | None
    side: str  # "min", "max" or "" (no bound)


def _margins(y: Any, lower: float | None, upper: float | None) -> Any:
    out = np.full(len(y), np.inf)
    if lower is not None:
        out = np.minimum(out, y - lower)
    if upper is not None:
        out = np.minimum(out, upper - y)
    return out


def worst_point(
    runs: Mapping[str, Columns], column: str, lower: float | None, upper: float | None
) -> Worst | None:
    """The sample of all runs with the smallest margin to the bounds (no bound: the minimum)."""
    best: Worst | None = None
    for name, cols in runs.items():
        if column not in cols or "time" not in cols:
            continue
        t, y = as_array(cols["time"]), as_array(cols[column])
        ok = np.isfinite(y) & np.isfinite(t[: len(y)])
        if not ok.any():
            continue
        score = _margins(y, lower, upper) if (lower, upper) != (None, None) else y
        score = np.where(ok, score, np.inf)
        i = int(np.argmin(score))
        m = float(score[i]) if (lower, upper) != (None, None) else None
        if best is None or (m if m is not None else y[i]) < (
            best.margin if best.margin is not None else best.value
        ):
            side = ""
            if lower is not None and (upper is None or y[i] - lower <= upper - y[i]):
                side = "min"
            elif upper is not None:
                side = "max"
            bound = lower if side == "min" else upper if side == "max" else None
            best = Worst(name, float(t[i]), float(y[i]), m, bound, side)
    return best


def violation_intervals(
    t: Any, y: Any, lower: float | None, upper: float | None
) -> list[tuple[float, float]]:
    """The time intervals (first to last sample) over which ``y`` is beyond a bound."""
    t, y = as_array(t), as_array(y)
    bad = np.isfinite(y) & (_margins(y, lower, upper) < 0)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(np.int8), [0]))))
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[0::2], edges[1::2], strict=True)]
