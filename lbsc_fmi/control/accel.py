"""LBSC's acceleration rows: the comfort level's bound on each learned channel's predicted
acceleration (``design.accel_max``, ``design.decel_max``; README, "Ride quality")."""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["acceleration_rows"]


def acceleration_rows(
    error_map: Sequence[Sequence[float]],
    bounds: Sequence[tuple[float, float]],
    f: Sequence[float],
    g: Sequence[Sequence[float]],
    mu: Sequence[float],
) -> tuple[list[list[float]], list[float]]:
    """The rows ``A u + b <= 0``, one per learned channel and ``(sign, limit)`` of
    ``bounds`` (+1 with accel_max, -1 with decel_max): the channel's predicted acceleration
    ``a = a0 + a1 u``, ``a0 = B^+ f + mu`` (``mu`` the GP's mean error, zeros when nothing is
    learned), ``a1 = B^+ g`` (``B^+`` the ``error_map``, by rows; g by rows), within
    ``[-decel_max, accel_max]``; each row divided by ``|a1|``, so its residual is in the
    input's unit (for ACC: ``F_w <= F_r(v) + m (accel_max - mu)``) as the rate rows'. A
    channel the input does not move has no rows (nothing the input can do). Plain floats
    summed in order: a few products per step, cheaper than NumPy's call overhead and the same
    bits on every CPU."""
    m = len(g[0]) if len(g) else 0
    rows: list[list[float]] = []
    offsets: list[float] = []
    for k, emap in enumerate(error_map):
        drift = sum(e * fi for e, fi in zip(emap, f, strict=True))
        gain = [sum(e * gi[j] for e, gi in zip(emap, g, strict=True)) for j in range(m)]
        norm = math.sqrt(sum(gj * gj for gj in gain))
        if not norm > 0.0:
            continue
        accel = drift + float(mu[k])
        for sign, limit in bounds:
            rows.append([sign * gj / norm for gj in gain])
            offsets.append((sign * accel - limit) / norm)
    return rows, offsets
