"""Regenerate ``ACCPlant_in.csv``, the cross-check input of the ACC plant FMU (100 s).

Run from the repository root: ``python fmus/ACCPlant/make_crosscheck_input.py``. The file it
writes is the ground truth of the cross-check; this script only documents how it was made.

Signals (columns time,F_w,v_lead; every breakpoint on the 0.1 s grid, so on the 0.02 s
communication grid; duplicate time rows mark jumps):

* v_lead: 13.89 m/s until 10 s, a ramp to 20 m/s until 20 s, 20 m/s until 30 s, then
  20 + 2 sin(0.3 (t - 30)) sampled every 0.1 s until 60 s, a ramp down to 10 m/s until 65 s
  (-2 m/s2), 10 m/s until 80 s, a jump to 15 m/s at 80 s, 15 m/s until 100 s.
* F_w: a wheel-force command with a breakpoint every 0.5 s, taken from a closed-loop run of
  the plant equations (RK4, 1 ms) under a headway law that drives z to 1.8 v + 5 m (with
  feed-forward of the resistance), the command clipped to 1.5 times the force bounds, except
  in two bursts beyond the bounds, +8000 N on [40, 42) and -9000 N on [70, 71.5) (jumps). The
  command saturates at the start (closing a 64 m excess gap) and in the bursts. Replayed open
  loop it keeps 0 < z < 150 m and v > 0 (the script checks).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
T_END = 100.0
M, G, F0, F1, F2, C_A, C_D = 1650.0, 9.81, 0.1, 5.0, 0.25, 0.3, 0.3
U_MAX, U_MIN = C_A * M * G, -C_D * M * G
BURSTS = ((40.0, 42.0, 8000.0), (70.0, 71.5, -9000.0))  # (t0, t1, F_w)


def v_lead(t: float, right: bool) -> float:
    """The lead's speed at t; at the jump (80 s) the value after it when ``right``."""
    if t < 10.0:
        return 13.89
    if t < 20.0:
        return 13.89 + (20.0 - 13.89) * (t - 10.0) / 10.0
    if t < 30.0:
        return 20.0
    if t < 60.0:
        return 20.0 + 2.0 * math.sin(0.3 * (t - 30.0))
    if t < 65.0:
        return 20.0 + 2.0 * math.sin(9.0) - (10.0 + 2.0 * math.sin(9.0)) * (t - 60.0) / 5.0
    if t < 80.0 or (t == 80.0 and not right):
        return 10.0
    return 15.0


def _rhs(x: np.ndarray, f_w: float, vl: float) -> np.ndarray:
    v = x[1]
    force = min(max(f_w, U_MIN), U_MAX)
    return np.array([v, (force - (F0 + F1 * v + F2 * v * v)) / M, vl - v])


def _simulate(command: Callable[[float, np.ndarray], float], h: float = 1e-3) -> list[np.ndarray]:
    """States every 0.5 s under ``command(t, x)`` (RK4, inputs held over each 1 ms step)."""
    x = np.array([0.0, 20.0, 100.0])
    out = [x.copy()]
    for k in range(round(T_END / h)):
        t = k * h
        f_w, vl = command(t, x), v_lead(t, True)
        k1 = _rhs(x, f_w, vl)
        k2 = _rhs(x + 0.5 * h * k1, f_w, vl)
        k3 = _rhs(x + 0.5 * h * k2, f_w, vl)
        k4 = _rhs(x + h * k3, f_w, vl)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % 500 == 0:
            out.append(x.copy())
    return out


def _headway_law(t: float, x: np.ndarray) -> float:
    _, v, z = x
    drag = F0 + F1 * v + F2 * v * v
    command = drag + M * (0.25 * (z - (1.8 * v + 5.0)) + 1.2 * (v_lead(t, True) - v))
    return min(max(command, 1.5 * U_MIN), 1.5 * U_MAX)


def _burst(t: float, right: bool) -> float | None:
    for t0, t1, value in BURSTS:
        if (t0 <= t < t1) if right else (t0 < t <= t1):
            return value
    return None


def main() -> int:
    def closed_loop(t: float, x: np.ndarray) -> float:
        burst = _burst(t, True)
        return _headway_law(t, x) if burst is None else burst

    states = _simulate(closed_loop)
    breakpoints = np.arange(0.0, T_END + 1e-9, 0.5)
    samples = [round(_headway_law(t, x), 2) for t, x in zip(breakpoints, states, strict=True)]

    def force(t: float, right: bool) -> float:
        burst = _burst(t, right)
        return float(np.interp(t, breakpoints, samples)) if burst is None else burst

    grid = sorted(
        {round(t, 1) for t in breakpoints}
        | {round(t, 1) for t in np.arange(30.0, 60.0 + 1e-9, 0.1)}
        | {10.0, 20.0, 65.0, 80.0}
        | {t for burst in BURSTS for t in burst[:2]}
    )
    jumps = {80.0} | {t for burst in BURSTS for t in burst[:2]}
    rows = []
    for t in grid:
        sides = (False, True) if t in jumps else (True,)
        for right in sides:
            rows.append((t, force(t, right), v_lead(t, right)))

    # Replayed open loop (linear between the rows, the value after a jump) the run is sane.
    replayed = _simulate(lambda t, _x: force(t, True))
    z = np.array([s[2] for s in replayed])
    v = np.array([s[1] for s in replayed])
    if not (np.all((z > 0.0) & (z < 150.0)) and np.all(v > 0.0)):
        print(f"replay leaves the intended range: z in [{z.min()}, {z.max()}], v >= {v.min()}")
        return 1
    lines = ["time,F_w,v_lead"] + [f"{t:g},{f:.2f},{vl:.12g}" for t, f, vl in rows]
    (HERE / "ACCPlant_in.csv").write_text("\n".join(lines) + "\n")
    print(
        f"{len(rows)} rows; z in [{z.min():.2f}, {z.max():.2f}] m, v in [{v.min():.2f}, "
        f"{v.max():.2f}] m/s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
