"""The reproduction report's comfort table: per controller and phase, how much the input
moves (total variation, the largest single step, the steps above the chatter bound) and what
the passenger feels (RMS per-step jerk, worst windowed jerk, range of the windowed mean
acceleration). The signals, windows and the chatter bound are the problem's own comfort
requirements (COMF-* in its catalogue); a problem without them gets no table."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from lbsc_fmi.errors import LbscError
from lbsc_fmi.master.summary import RunSummary
from lbsc_fmi.verification.requirements.comfort import PhaseComfort, phase_comfort

__all__ = ["ComfortRow", "ComfortSpec", "comfort_rows", "comfort_spec", "comfort_summary"]

WHOLE = "whole episode"


@dataclass(frozen=True)
class ComfortSpec:
    """What the table measures, taken from the problem's comfort requirements."""

    input: str
    input_unit: str
    signal: str
    jump_max: float | None
    jerk_window: float = 1.0
    accel_window: float = 2.0

    @property
    def scale(self) -> tuple[float, str]:
        """The total variation's display unit: kN for a force in N."""
        return (1000.0, "kN") if self.input_unit == "N" else (1.0, self.input_unit)


@dataclass(frozen=True)
class ComfortRow:
    controller: str
    phase: str
    figures: PhaseComfort
    total_variation: float | None  # in ``ComfortSpec.scale`` units


def comfort_spec(problem: str) -> ComfortSpec | None:
    """The comfort requirements of ``problem``'s catalogue as a table spec (None: it has no
    jerk or chatter requirement, or its catalogue cannot be read)."""
    from lbsc_fmi.binding.registry import load_problem
    from lbsc_fmi.verification.requirements.catalogue import load_catalogue

    try:
        binding = load_problem(problem)
        catalogue = load_catalogue(None, binding)
    except LbscError:
        return None
    by_monitor = {r.monitor: r for r in catalogue.requirement}
    jerk, accel, jumps = (by_monitor.get(k) for k in ("jerk", "acceleration", "input_jumps"))
    # the passenger's true acceleration: COMF-ACCEL's signal (COMF-JERK judges the commanded
    # acceleration, an input times a scale)
    signal = accel.params.signal if accel is not None else None
    name = jumps.params.input if jumps is not None else None
    inputs = {i.name: i.unit or "" for i in binding.inputs}
    if name is None and len(inputs) == 1:
        name = next(iter(inputs))
    if signal is None or name is None or name not in inputs:
        return None
    return ComfortSpec(
        input=name,
        input_unit=inputs[name],
        signal=signal,
        jump_max=jumps.params.jump_max if jumps is not None else None,
        jerk_window=jerk.params.window if jerk is not None and jerk.params.window else 1.0,
        accel_window=accel.params.window if accel is not None and accel.params.window else 2.0,
    )


def _phases(summary: RunSummary) -> list[tuple[str, float, float]]:
    out = [(p.name, float(p.t_start), float(p.t_end)) for p in summary.phases]
    return [*out, (WHOLE, -np.inf, np.inf)]


def comfort_rows(runs: Mapping[str, Any], spec: ComfortSpec | None) -> list[ComfortRow]:
    """Per run (a :class:`~lbsc_fmi.report.paper.PaperRun`: ``columns`` and ``summary``)
    its phases, then the whole episode; empty without a spec or the columns it needs."""
    if spec is None:
        return []
    factor, _ = spec.scale
    rows = []
    for name, run in runs.items():
        cols: Mapping[str, Sequence[float]] = run.columns
        if not all(c in cols for c in ("time", spec.input, spec.signal)):
            continue
        figures = phase_comfort(
            np.asarray(cols["time"], dtype=float),
            np.asarray(cols[spec.input], dtype=float),
            np.asarray(cols[spec.signal], dtype=float),
            _phases(run.summary),
            jump_max=spec.jump_max,
            jerk_window=spec.jerk_window,
            accel_window=spec.accel_window,
        )
        for f in figures:
            tv = f.total_variation / factor if f.total_variation is not None else None
            rows.append(ComfortRow(name, f.name, f, tv))
    return rows


def comfort_summary(rows: Sequence[ComfortRow], spec: ComfortSpec | None) -> dict[str, Any]:
    """The table as summary.json carries it: the spec and per controller its phase rows."""
    if spec is None:
        return {}
    out: dict[str, Any] = {"spec": asdict(spec), "controllers": {}}
    for row in rows:
        out["controllers"].setdefault(row.controller, []).append(asdict(row.figures))
    return out
