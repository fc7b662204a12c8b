"""The main jobs: run one controller on a scenario, or all four for the paper's comparison."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.master.cosim import RunResult, plant_session, run_episode
from lbsc_fmi.master.summary import summarize
from lbsc_fmi.scenario.model import Scenario

__all__ = ["compare", "format_phase_table", "simulate"]


def _write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def simulate(
    scenario: Scenario, controller: str, out: str | Path | None = None, *, fmi_version: int = 2
) -> tuple[RunResult, dict[str, Any]]:
    """Run one episode; with ``out``, write ``trajectory.csv`` and ``summary.json`` there."""
    result = run_episode(scenario, make_controller(controller, scenario), fmi_version=fmi_version)
    summary = summarize(result)
    if out is not None:
        out = Path(out)
        result.trajectory.to_csv(out / "trajectory.csv")
        _write_json(out / "summary.json", summary)
    return result, summary


def compare(
    scenario: Scenario,
    out: str | Path | None = None,
    *,
    controllers: Sequence[str] = CONTROLLERS,
    fmi_version: int = 2,
) -> dict[str, tuple[RunResult, dict[str, Any]]]:
    """Run every controller on the same scenario and plant FMU (one instance, reset between)."""
    results: dict[str, tuple[RunResult, dict[str, Any]]] = {}
    with plant_session(fmi_version) as slave:
        for name in controllers:
            result = run_episode(scenario, make_controller(name, scenario), slave=slave)
            results[name] = (result, summarize(result))
            if out is not None:
                result.trajectory.to_csv(Path(out) / name / "trajectory.csv")
    if out is not None:
        _write_json(Path(out) / "summary.json", {"controllers": {n: s for n, (_, s) in results.items()}})
    return results


def format_phase_table(summaries: dict[str, dict[str, Any]]) -> str:
    """Per-phase MAE and headway range per controller, as a plain-text table."""
    names = list(summaries)
    phases = [p["name"] for p in next(iter(summaries.values()))["phases"]]
    head = f"{'controller':<12} {'status':<10} " + " ".join(f"{p + ' MAE':>13}" for p in phases)
    head += f" {'min headway':>12} {'max headway':>12} {'violations':>10}"
    lines = [head, "-" * len(head)]
    for name in names:
        s = summaries[name]
        maes = " ".join(f"{_num(p['mae'], '.3f'):>13}" for p in s["phases"])
        lines.append(
            f"{name:<12} {s['status']:<10} {maes} {_num(s['min_headway'], '.2f'):>12} "
            f"{_num(s['max_headway'], '.2f'):>12} {s['safety_violation_steps']:>10}"
        )
    return "\n".join(lines)


def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)
