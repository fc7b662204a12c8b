"""Regenerate ``CCCPlant_in.csv``, the cross-check input of the plant FMU (100 s).

Run from the repository root: ``python fmus/CCCPlant/make_crosscheck_input.py``. The file it
writes is the ground truth of the cross-check; this script only documents how it was made.

Signals (columns time,u4,a1_cmd,f_roll,g_dtheta; every breakpoint on the 0.1 s grid, so on the
0.02 s communication grid; duplicate time rows mark jumps):

* a1_cmd: 0.5 m/s2 on [0, 4) (18 -> 20 m/s), 0 until 20 s, 2 m/s2 on [20, 25) (-> 30 m/s), 0
  until 40 s, -2.5 m/s2 on [40, 44) (-> 20 m/s), 0 until 70 s, then 0.1*cos(0.4 (t - 70))
  sampled every 0.1 s (the lead's speed varies by +-0.25 m/s).
* f_roll: 0.015 (t < 10), 0.025 (10 <= t < 45), 0.035 (45 <= t < 75), 0.02 (t >= 75).
* g_dtheta: 0 before 70 s, then 2.5*sin(0.5 t) sampled every 0.1 s.
* u4: an open-loop force for car 4, piecewise linear with a breakpoint every 0.5 s, taken from
  a closed-loop run of the FMU itself in which car 4 holds its headway behind car 3 near 60 m
  with a resistance- and grade-compensating PD law (rounded to 0.01 N). Replayed open loop it
  keeps car 4 between cars 3 and 5 (the script checks headways in (25, 100) m).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
T_END = 100.0
H = 0.02


_A1_PIECES = (  # (t0, t1, a1_cmd) for t < 70 s
    (0.0, 4.0, 0.5),
    (4.0, 20.0, 0.0),
    (20.0, 25.0, 2.0),
    (25.0, 40.0, 0.0),
    (40.0, 44.0, -2.5),
    (44.0, 70.0, 0.0),
)
_EXOGENOUS = ("a1_cmd", "f_roll", "g_dtheta")
_F_ROLL = ((10.0, 0.015), (45.0, 0.025), (75.0, 0.035), (math.inf, 0.02))  # (until, value)


def _a1_cmd(t: float, right: bool) -> float:
    if t > 70.0 or (t == 70.0 and right):
        return 0.1 * math.cos(0.4 * (t - 70.0))
    for t0, t1, a in _A1_PIECES:
        if (t0 <= t < t1) if right else (t0 < t <= t1):
            return a
    return 0.0


def _f_roll(t: float, right: bool) -> float:
    for until, value in _F_ROLL:
        if (t < until) if right else (t <= until):
            return value
    return _F_ROLL[-1][1]


def _g_dtheta(t: float, right: bool) -> float:
    return 2.5 * math.sin(0.5 * t) if t > 70.0 or (t == 70.0 and right) else 0.0


def _rows_without_u4() -> list[list[float]]:
    """Rows (time, a1_cmd, f_roll, g_dtheta): a left-limit row before each jump."""
    times = {0.0, 4.0, 10.0, 20.0, 25.0, 40.0, 44.0, 45.0}
    times |= {round(70.0 + 0.1 * k, 10) for k in range(301)}
    rows: list[list[float]] = []
    for t in sorted(times):
        left = [t, _a1_cmd(t, False), _f_roll(t, False), _g_dtheta(t, False)]
        right = [t, _a1_cmd(t, True), _f_roll(t, True), _g_dtheta(t, True)]
        if t > 0.0 and left != right:
            rows.append(left)
        rows.append(right)
    return rows


def _exogenous_table() -> np.ndarray:
    """The rows of :func:`_rows_without_u4` as a table with named columns (as read_csv gives)."""
    columns = [(name, np.float64) for name in ("time", *_EXOGENOUS)]
    return np.array([tuple(row) for row in _rows_without_u4()], dtype=columns)


def _exogenous_at(exo: np.ndarray, t: float) -> np.ndarray:
    """The exogenous inputs fmpy applies from t (its rule, as lbsc_fmi.plant.crosscheck
    implements it: linear between rows, the later row at a duplicate time)."""
    from lbsc_fmi.plant.crosscheck import input_rule

    return input_rule(exo, t, _EXOGENOUS)


def _closed_loop_u4(fmu: str, exo: np.ndarray) -> np.ndarray:
    """Car 4's force every 0.5 s from a closed-loop run (PD on the headway, 60 m)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(fmu)
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzip,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="gen",
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    M, g, f0, f1, f2 = 1650.0, 9.81, 0.1, 5.0, 0.25
    samples = []
    n = round(T_END / H)
    for k in range(n + 1):
        t = k * H
        a1, fr, gd = _exogenous_at(exo, t)
        p3, p4, v3, v4 = slave.getReal([vr["p3"], vr["p4"], vr["v3"], vr["v4"]])
        a3 = slave.getReal([vr["a3"]])[0]
        headway = p3 - p4
        accel = a3 + 0.4 * (headway - 60.0) + 1.5 * (v3 - v4)
        u4 = M * (accel - gd) + f0 + f1 * v4 + f2 * v4 * v4 + fr * M * g
        if k % 25 == 0:
            samples.append((t, round(u4, 2)))
        if k == n:
            break
        slave.setReal([vr["u4"], vr["a1_cmd"], vr["f_roll"], vr["g_dtheta"]], [u4, a1, fr, gd])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    slave.terminate()
    slave.freeInstance()
    return np.array(samples)


def main() -> int:
    sys.path.insert(0, str(HERE.parent.parent))
    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    from lbsc_fmi.plant.build import fmu_path

    fmu = str(fmu_path(2))
    exo = _exogenous_table()
    u4 = _closed_loop_u4(fmu, exo)
    times = sorted(set(exo["time"]) | set(u4[:, 0]))
    lines = ["time,u4,a1_cmd,f_roll,g_dtheta"]

    def fmt(x: float) -> str:
        return f"{x:.12g}"

    for t in times:
        u = float(np.interp(t, u4[:, 0], u4[:, 1]))
        matching = [r for r in exo if r[0] == t]
        for r in matching or [[t, *_exogenous_at(exo, t)]]:
            lines.append(",".join(fmt(x) for x in (t, round(u, 6), r[1], r[2], r[3])))
    out = HERE / "CCCPlant_in.csv"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")

    result = simulate_fmu(
        fmu, input=read_csv(out), stop_time=T_END, output_interval=H, fmi_type="CoSimulation"
    )
    h34 = result["p3"] - result["p4"]
    h45 = result["p4"] - result["p5"]
    print(f"wrote {out} ({out.stat().st_size} bytes, {len(lines) - 1} rows)")
    print(
        f"open-loop replay: p3-p4 in [{h34.min():.2f}, {h34.max():.2f}] m, "
        f"p4-p5 in [{h45.min():.2f}, {h45.max():.2f}] m"
    )
    ok = h34.min() > 25.0 and h34.max() < 100.0 and h45.min() > 25.0 and h45.max() < 100.0
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
