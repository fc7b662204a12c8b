"""The main jobs: run one controller on a scenario, all four on the same scenario, and the
reproduction report of a problem's built-in scenario."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.binding.session import plant_session
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.engines import run_in_engine
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import RunResult, run_episode
from lbsc_fmi.master.summary import ACTIVE_TOLERANCE, RunSummary, summarize
from lbsc_fmi.master.truth import true_barrier_columns
from lbsc_fmi.report.ticks import format_number
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.settings import RunSettings

__all__ = ["compare", "format_phase_table", "problem_report", "simulate"]


def _write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def simulate(
    scenario: ScenarioBase,
    controller: str,
    out: str | Path | None = None,
    *,
    problem: ProblemBinding | str | None = None,
    settings: RunSettings | None = None,
) -> tuple[RunResult, RunSummary]:
    """Run one episode as ``settings`` say (:class:`~lbsc_fmi.settings.RunSettings`: the FMI
    version, the core, the native master or an engine's exported loop, an engine's
    emulation; an engine is Jacobi, so the scenario is run so); with ``out``, write
    ``trajectory.csv`` and ``summary.json`` there. ``problem``: the binding or its reference
    (default: ``settings.problem``'s)."""
    settings = settings or RunSettings()
    binding = load_problem(problem if problem is not None else settings.problem)
    scenario = settings.for_scenario(scenario)
    if settings.engine.exported:
        result = run_in_engine(scenario, controller, engine=settings.engine, problem=binding)
    else:
        result = run_episode(
            scenario,
            make_controller(controller, scenario, core=settings.core),
            problem=binding,
            settings=settings,
        )
    summary = summarize(result, binding)
    if out is not None:
        out = Path(out)
        result.trajectory.to_csv(out / "trajectory.csv")
        _write_json(out / "summary.json", summary.to_dict())
    return result, summary


def compare(
    scenario: ScenarioBase,
    out: str | Path | None = None,
    *,
    problem: ProblemBinding | str | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    settings: RunSettings | None = None,
) -> dict[str, tuple[RunResult, RunSummary]]:
    """Run every controller on the same scenario and plant FMU (one instance, reset between)
    on the native master, as ``settings`` say (see :func:`simulate`)."""
    settings = settings or RunSettings()
    if settings.engine.exported:
        raise ConfigError("compare runs the native master: an engine's runs are simulate's")
    binding = load_problem(problem if problem is not None else settings.problem)
    scenario = settings.for_scenario(scenario)
    results: dict[str, tuple[RunResult, RunSummary]] = {}
    with plant_session(settings.fmi_version, problem=binding) as slave:
        for name in controllers:
            result = run_episode(
                scenario,
                make_controller(name, scenario, core=settings.core),
                problem=binding,
                slave=slave,
                settings=settings,
            )
            results[name] = (result, summarize(result, binding))
            if out is not None:
                result.trajectory.to_csv(Path(out) / name / "trajectory.csv")
    if out is not None:
        _write_json(
            Path(out) / "summary.json",
            {
                "problem": binding.name,
                "coupling": scenario.coupling,
                "controllers": {n: s.to_dict() for n, (_, s) in results.items()},
            },
        )
    return results


def format_phase_table(summaries: dict[str, RunSummary]) -> str:
    """Per-phase MAE (for a problem with a set-point) and the range of each safety quantity
    per controller, as plain text; with a reference input, then the filter's intervention
    per controller and input."""
    names = list(summaries)
    first = next(iter(summaries.values()))
    phases = [p.name for p in first.phases] if first.tracked is not None else []
    quantities = list(first.ranges)
    head = f"{'controller':<12} {'status':<10} " + " ".join(f"{p + ' MAE':>13}" for p in phases)
    for q in quantities:
        head += f" {'min ' + q:>12} {'max ' + q:>12}"
    head += f" {'violations':>10}"
    lines = [head, "-" * len(head)]
    for name in names:
        s = summaries[name]
        row = f"{name:<12} {s.status:<10} " + " ".join(
            f"{_num(p.mae, '.3f'):>13}" for p in (s.phases if phases else ())
        )
        for q in quantities:
            r = s.ranges[q]
            row += f" {_sig(r.min):>12} {_sig(r.max):>12}"
        lines.append(row + f" {s.safety_violation_steps:>10}")
    return "\n".join(lines + _intervention_lines(summaries))


def _intervention_lines(summaries: dict[str, RunSummary]) -> list[str]:
    """The filter's departure from u_ref per controller and input (none: no reference)."""
    rows = [
        (name, input_name, i)
        for name, s in summaries.items()
        if s.intervention is not None
        for input_name, i in s.intervention.inputs.items()
    ]
    if not rows:
        return []
    kind = next(s.intervention.reference_input for s in summaries.values() if s.intervention)
    head = (
        f"{'controller':<12} {'input':<10} {'active %':>9} {'mean |u-u_ref|':>16} "
        f"{'max |u-u_ref|':>16} {'at t [s]':>9}"
    )
    lines = [
        "",
        f"filter intervention (u_ref: {kind}; a step is active when |u - u_ref| > "
        f"{ACTIVE_TOLERANCE:.0e}".replace("e-0", "e-")
        + " (u_max - u_min))",
        head,
        "-" * len(head),
    ]
    for name, input_name, i in rows:
        unit = f" {i.unit}" if i.unit else ""
        share = None if i.active_fraction is None else 100.0 * i.active_fraction
        lines.append(
            f"{name:<12} {input_name:<10} {_num(share, '.1f'):>9} "
            f"{_num(i.mean_abs, '.4g') + unit:>16} {_num(i.max_abs, '.4g') + unit:>16} "
            f"{_num(i.t_max, '.2f'):>9}"
        )
    return lines


def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _sig(value: float | None) -> str:
    """Three significant digits, as the report states them (0.00112, not 0.00), in ASCII."""
    return "n/a" if value is None else format_number(value, 3).replace("\u2212", "-")


def _columns(binding: ProblemBinding, result: RunResult) -> dict[str, list[float]]:
    """A run's recorded columns and the derived ``true_<barrier>`` ones, for the figures."""
    traj = result.trajectory
    columns = {c: traj[c].tolist() for c in traj.columns}
    problem = binding.control_problem(result.scenario)
    columns.update({k: v.tolist() for k, v in true_barrier_columns(binding, problem, traj).items()})
    return columns


def problem_report(
    out: str | Path,
    *,
    problem: ProblemBinding | str | None = None,
    scenario: ScenarioBase | None = None,
    settings: RunSettings | None = None,
) -> dict[str, Any]:
    """Run the four controllers on the problem's built-in scenario (or ``scenario``) and write
    the reproduction report: figures, per-phase table, the problem's claims checked and its
    own analysis (``binding.analysis``, e.g. CCC's linear analysis with python-control)."""
    from lbsc_fmi.binding.analysis import AnalysisSection
    from lbsc_fmi.errors import LbscError
    from lbsc_fmi.report import PaperRun, write_paper_report
    from lbsc_fmi.report.layout import report_layout
    from lbsc_fmi.verification.results.provenance import provenance

    settings = settings or RunSettings()
    binding = load_problem(problem if problem is not None else settings.problem)
    scenario = scenario if scenario is not None else binding.load_scenario()
    results = compare(scenario, Path(out), problem=binding, settings=settings)
    summaries = {name: s for name, (_, s) in results.items()}
    runs_by_name = {name: r for name, (r, _) in results.items()}
    claims = binding.claims(summaries, runs_by_name) if binding.claims is not None else []
    runs = {
        name: PaperRun(
            controller=name,
            columns=_columns(binding, result),
            summary=summary,
        )
        for name, (result, summary) in results.items()
    }
    prov = provenance(
        seeds={"gpas": scenario.design.gpas.seed, "sensors": scenario.sensors.seed},
        fmi_version=settings.fmi_version,
        problem=binding,
    )
    prov["problem"] = binding.name
    prov["scenario"] = scenario.name
    prov["coupling"] = scenario.coupling
    analysis: list[AnalysisSection] = []
    if binding.analysis is not None:  # the problem's own sections; a failure is shown as one
        try:
            analysis = list(binding.analysis(binding, scenario))
        except LbscError as exc:
            analysis = [AnalysisSection("The analysis failed", str(exc), (), ())]
    files = write_paper_report(
        runs,
        Path(out),
        layout=report_layout(binding, scenario),
        claims=claims,
        provenance=prov,
        gp_controller="lbsc-paper",
        analysis=analysis,
    )
    return {"files": files, "claims": claims, "summaries": summaries, "analysis": analysis}
