"""Fewer points for long series without hiding spikes: per pixel column keep the minimum and
the maximum (in the order they occur), and cut at non-finite values so gaps stay gaps."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

__all__ = ["as_array", "band_envelope", "finite_runs", "minmax_columns"]

FloatArray = NDArray[np.float64]


def as_array(values: Sequence[float | None] | FloatArray) -> FloatArray:
    """``values`` as float64, ``None`` read as NaN."""
    if isinstance(values, np.ndarray):
        return values.astype(np.float64, copy=False)
    return np.array([np.nan if v is None else v for v in values], dtype=np.float64)


def finite_runs(*arrays: FloatArray) -> list[slice]:
    """The maximal index ranges over which every one of ``arrays`` is finite."""
    n = min((len(a) for a in arrays), default=0)
    ok = np.ones(n, dtype=bool)
    for a in arrays:
        ok &= np.isfinite(a[:n])
    edges = np.flatnonzero(np.diff(np.concatenate(([0], ok.astype(np.int8), [0]))))
    return [slice(int(s), int(e)) for s, e in zip(edges[0::2], edges[1::2], strict=True)]


def _columns(px: FloatArray) -> list[slice]:
    """Consecutive points that fall into the same pixel column."""
    col = np.floor(px).astype(np.int64)
    cuts = np.flatnonzero(np.diff(col)) + 1
    bounds = [0, *cuts.tolist(), len(px)]
    return [slice(a, b) for a, b in pairwise(bounds)]


def minmax_columns(
    px: FloatArray, py: FloatArray, *, flat: float = 0.5
) -> tuple[FloatArray, FloatArray]:
    """Pixel coordinates reduced to at most two points per pixel column.

    ``px`` and ``py`` are finite pixel coordinates of one unbroken run. A column whose values
    span less than ``flat`` pixels becomes one point (its mean); otherwise its minimum and its
    maximum are both kept, so a single-sample spike survives.
    """
    if len(px) <= 2:
        return px, py
    xs: list[float] = []
    ys: list[float] = []
    for s in _columns(px):
        cx, cy = px[s], py[s]
        if len(cx) == 1:
            xs.append(float(cx[0]))
            ys.append(float(cy[0]))
            continue
        i_lo, i_hi = int(np.argmin(cy)), int(np.argmax(cy))
        if cy[i_hi] - cy[i_lo] < flat:
            xs.append(float(cx.mean()))
            ys.append(float(cy.mean()))
            continue
        for i in sorted((i_lo, i_hi)):
            xs.append(float(cx[i]))
            ys.append(float(cy[i]))
    return np.array(xs), np.array(ys)


def band_envelope(
    px: FloatArray, lower: FloatArray, upper: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per pixel column the lowest ``lower`` and the highest ``upper`` (pixel coordinates of
    one unbroken run), so the reduced band never looks narrower than the data."""
    if len(px) <= 2:
        return px, lower, upper
    cols = _columns(px)
    xs = np.array([px[s].mean() for s in cols])
    # Pixel y grows downwards: the band's visual top is the smallest pixel value.
    lo = np.array([lower[s].max() for s in cols])
    hi = np.array([upper[s].min() for s in cols])
    return xs, lo, hi
