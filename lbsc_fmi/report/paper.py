"""The paper-reproduction report's data: one :class:`PaperRun` per controller on the paper
scenario, and what the template shows (the paper's Fig. 2-4 panels and tables)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.report._json import jsonable
from lbsc_fmi.report.downsample import as_array
from lbsc_fmi.report.figures import (
    Figure,
    bound_lines,
    gp_channels,
    gp_figure,
    phase_spans,
    signal_figure,
)
from lbsc_fmi.report.svg import BarSeries, bar_chart

__all__ = ["PaperRun", "paper_context", "paper_summary"]

DEFAULT_GP_CONTROLLER = "LBSC"


@dataclass(frozen=True)
class PaperRun:
    """One controller's episode on the paper scenario: the master's recorded columns (time,
    p1..p5, v1..v5, headway, u4, V, mu_car4, ...) and its run summary (phases with MAE,
    headway extremes, violation steps, GP coverage, compute times, status)."""

    controller: str
    columns: dict[str, list[float]]
    summary: dict[str, Any]


@dataclass(frozen=True)
class PhaseRow:
    controller: str
    phase: str
    t_start: float | None
    t_end: float | None
    mae: float | None
    min_headway: float | None
    max_headway: float | None
    violation_steps: int | None


@dataclass(frozen=True)
class RunRow:
    controller: str
    status: str
    step_median_ms: float | None
    step_p99_ms: float | None
    qp_median_ms: float | None
    qp_p99_ms: float | None
    coverage: dict[str, float | None]


@dataclass(frozen=True)
class ClaimRow:
    claim: str
    reproduced: bool | None
    evidence: str


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _int(value: Any) -> int | None:
    return int(value) if isinstance(value, int | float) and math.isfinite(value) else None


def _ms(times: Any, key: str) -> float | None:
    value = _num(times.get(key)) if isinstance(times, Mapping) else None
    return value / 1000.0 if value is not None else None


def _finite_any(cols: Mapping[str, Sequence[float]], name: str) -> bool:
    return name in cols and bool(np.isfinite(as_array(cols[name])).any())


def _gp_run(runs: Mapping[str, PaperRun], wanted: str | None) -> PaperRun | None:
    """The run whose GP is plotted (Fig. 3): ``wanted``, else LBSC, else the first that
    predicted anything."""
    if wanted is not None:
        return runs.get(wanted)
    if DEFAULT_GP_CONTROLLER in runs:
        return runs[DEFAULT_GP_CONTROLLER]
    for run in runs.values():
        if any(_finite_any(run.columns, f"mu_{ch}") for ch in gp_channels(run.columns)):
            return run
    return None


def _phase_rows(runs: Mapping[str, PaperRun]) -> list[PhaseRow]:
    """Per controller its phases, then a whole-episode row (no MAE: the paper gives none)."""
    rows = []
    for name, run in runs.items():
        phases = run.summary.get("phases") or []
        for p in phases:
            rows.append(
                PhaseRow(
                    controller=name,
                    phase=str(p.get("name", "")),
                    t_start=_num(p.get("t_start")),
                    t_end=_num(p.get("t_end")),
                    mae=_num(p.get("mae")),
                    min_headway=_num(p.get("min_headway")),
                    max_headway=_num(p.get("max_headway")),
                    violation_steps=_int(p.get("safety_violation_steps")),
                )
            )
        s = run.summary
        rows.append(
            PhaseRow(
                controller=name,
                phase="whole episode",
                t_start=_num(phases[0].get("t_start")) if phases else None,
                t_end=_num(phases[-1].get("t_end")) if phases else None,
                mae=_num(s.get("mae")),
                min_headway=_num(s.get("min_headway")),
                max_headway=_num(s.get("max_headway")),
                violation_steps=_int(s.get("safety_violation_steps")),
            )
        )
    return rows


def _run_rows(runs: Mapping[str, PaperRun]) -> list[RunRow]:
    rows = []
    for name, run in runs.items():
        s = run.summary
        coverage = s.get("gp_coverage") or {}
        rows.append(
            RunRow(
                controller=name,
                status=str(s.get("status", "")),
                step_median_ms=_ms(s.get("step_time_us"), "median"),
                step_p99_ms=_ms(s.get("step_time_us"), "p99"),
                qp_median_ms=_ms(s.get("qp_time_us"), "median"),
                qp_p99_ms=_ms(s.get("qp_time_us"), "p99"),
                coverage={str(k): _num(v) for k, v in coverage.items()},
            )
        )
    return rows


def _mae_chart(runs: Mapping[str, PaperRun], styles: Mapping[str, int]) -> Figure:
    title = "Fig. 4 (d) MAE of v4 \u2212 v_d per phase"
    phases: list[str] = []
    for run in runs.values():
        for p in run.summary.get("phases") or []:
            if str(p.get("name", "")) not in phases:
                phases.append(str(p.get("name", "")))
    if not phases:
        return Figure(title, note="No run summary has phases; no MAE to chart.")
    bars = []
    for name, run in runs.items():
        by_phase = {
            str(p.get("name", "")): _num(p.get("mae")) for p in run.summary.get("phases") or []
        }
        bars.append(BarSeries(name, [by_phase.get(ph) for ph in phases], styles[name]))
    svg = bar_chart(phases, bars, title=title, y_label="MAE |v4 \u2212 v_d| [m/s]")
    return Figure(title, svg=svg, caption="Paper eq. 24, per phase of the scenario.")


def paper_context(
    runs: Mapping[str, PaperRun],
    *,
    bounds: Mapping[str, Any],
    claims: Sequence[Mapping[str, Any]],
    provenance: Mapping[str, Any],
    title: str,
    gp_controller: str | None,
) -> dict[str, Any]:
    """Everything ``paper.html`` renders."""
    styles = {name: i for i, name in enumerate(runs)}
    first = next(iter(runs.values()), None)
    spans = phase_spans(first.summary.get("phases") or []) if first else []
    columns = {name: run.columns for name, run in runs.items()}
    road = {"": first.columns} if first else {}  # one unlabelled series: no legend
    notes: list[str] = []

    fig2 = [
        signal_figure("Fig. 2 (a) Velocity of the lead car", road, "v1", "v1 [m/s]", spans=spans),
        signal_figure(
            "Fig. 2 (b) Rolling-resistance coefficient",
            road,
            "f_roll",
            "f_roll [\u2013]",
            spans=spans,
        ),
        signal_figure(
            "Fig. 2 (b, cont.) Grade disturbance g\u00b7d\u03b8",
            road,
            "g_dtheta",
            "g\u00b7d\u03b8 [m/s\u00b2]",
            spans=spans,
        ),
    ]
    if first is not None and len(runs) > 1:
        notes.append(
            f"Fig. 2 shows the exogenous inputs of the {first.controller} run; "
            "they are the same in every run."
        )

    fig3: list[Figure] = []
    gp_run = _gp_run(runs, gp_controller)
    c_delta = _num(bounds.get("c_delta"))
    if gp_run is None:
        fig3.append(
            Figure("Fig. 3", note=f"No run of {gp_controller or 'a GP controller'}; no GP to plot.")
        )
    else:
        for letter, channel in zip("abcdefgh", gp_channels(gp_run.columns), strict=False):
            car = channel.replace("car", "car ")
            fig3.append(
                gp_figure(
                    f"Fig. 3 ({letter}) {car}: GP mean \u03bc and band \u03bc \u00b1 "
                    f"c_\u03b4\u03c3 ({gp_run.controller}) against the true model error",
                    gp_run.columns,
                    channel,
                    c_delta,
                    spans=spans,
                )
            )
        if not fig3:
            fig3.append(Figure("Fig. 3", note=f"The {gp_run.controller} run recorded no GP."))

    fig4 = [
        signal_figure(
            "Fig. 4 (a) Wheel force u4 of car 4",
            columns,
            "u4",
            "u4 [N]",
            hlines=bound_lines(bounds, [("u_max", "max"), ("u_min", "min")]),
            spans=spans,
            styles=styles,
        ),
        signal_figure(
            "Fig. 4 (b) Velocity v4 of car 4",
            columns,
            "v4",
            "v4 [m/s]",
            hlines=bound_lines(bounds, [("desired_velocity", "v_d")]),
            spans=spans,
            styles=styles,
        ),
        signal_figure(
            "Fig. 4 (c) Headway p3 \u2212 p4",
            columns,
            "headway",
            "headway [m]",
            hlines=bound_lines(bounds, [("headway_max", "max"), ("headway_min", "min")]),
            spans=spans,
            styles=styles,
        ),
        _mae_chart(runs, styles),
    ]
    claim_rows = [
        ClaimRow(
            claim=str(c.get("claim", "")),
            reproduced=c.get("reproduced") if isinstance(c.get("reproduced"), bool) else None,
            evidence=str(c.get("evidence", "")),
        )
        for c in claims
    ]
    channels = list(dict.fromkeys(ch for r in _run_rows(runs) for ch in r.coverage))
    return {
        "title": title,
        "runs": runs,
        "bounds": bounds,
        "claims": claim_rows,
        "provenance": provenance,
        "fig2": fig2,
        "fig3": fig3,
        "fig4": fig4,
        "phase_rows": _phase_rows(runs),
        "run_rows": _run_rows(runs),
        "coverage_channels": channels,
        "notes": notes,
    }


def paper_summary(
    runs: Mapping[str, PaperRun],
    *,
    bounds: Mapping[str, Any],
    claims: Sequence[Mapping[str, Any]],
    provenance: Mapping[str, Any],
    title: str,
) -> dict[str, Any]:
    """The paper report's summary.json content (JSON-ready)."""
    return jsonable(
        {
            "title": title,
            "controllers": {name: run.summary for name, run in runs.items()},
            "claims": list(claims),
            "bounds": bounds,
            "provenance": provenance,
        }
    )
