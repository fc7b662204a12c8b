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
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import RunResult, plant_session, run_episode
from lbsc_fmi.master.emulation import emulation_of
from lbsc_fmi.master.engines import run_in_engine
from lbsc_fmi.master.summary import summarize
from lbsc_fmi.master.truth import true_barrier_columns

__all__ = ["compare", "format_phase_table", "problem_report", "simulate"]


def _write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def simulate(
    scenario: Any,
    controller: str,
    out: str | Path | None = None,
    *,
    problem: ProblemBinding | str | None = None,
    fmi_version: int = 2,
    core: str | None = None,
    engine: str = "native",
    emulate: str | None = None,
) -> tuple[RunResult, dict[str, Any]]:
    """Run one episode; with ``out``, write ``trajectory.csv`` and ``summary.json`` there.
    ``core``: ``compiled`` or ``reference`` (None: compiled when built). ``engine``
    (``libcosim``, ``fmpy-ssp``): the exported loop run in that engine instead of the native
    master (Jacobi, FMI 2.0); ``emulate`` (the same names): the native master reproducing that
    engine's run (:mod:`lbsc_fmi.master.emulation`)."""
    binding = load_problem(problem)
    if engine != "native":
        if emulate is not None:
            raise ConfigError(
                "engine and engine emulation: choose one (the emulation is the "
                "native master reproducing the engine)"
            )
        if fmi_version != 2:
            raise ConfigError(f"fmi_version: the exported loop is FMI 2.0, got {fmi_version}")
        result = run_in_engine(
            scenario.replace(coupling="jacobi"), controller, engine=engine, problem=binding
        )
    else:
        scenario = _emulated_scenario(scenario, emulate)
        result = run_episode(
            scenario,
            make_controller(controller, scenario, core=core),
            problem=binding,
            fmi_version=fmi_version,
            core=core,
            **_emulation(emulate),
        )
    summary = summarize(result, binding)
    if out is not None:
        out = Path(out)
        result.trajectory.to_csv(out / "trajectory.csv")
        _write_json(out / "summary.json", summary)
    return result, summary


def _emulation(emulate: str | None) -> dict[str, Any]:
    emulation = emulation_of(emulate)
    return emulation.master_keywords() if emulation else {}


def _emulated_scenario(scenario: Any, emulate: str | None) -> Any:
    """An emulated engine is Jacobi: the scenario says so, so the controller learns against
    the input the plant really ran with (as the exported controller does)."""
    if emulation_of(emulate) is None:
        return scenario
    if scenario.coupling != "jacobi":
        scenario = scenario.replace(coupling="jacobi")
    return scenario


def compare(
    scenario: Any,
    out: str | Path | None = None,
    *,
    problem: ProblemBinding | str | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    fmi_version: int = 2,
    core: str | None = None,
    emulate: str | None = None,
) -> dict[str, tuple[RunResult, dict[str, Any]]]:
    """Run every controller on the same scenario and plant FMU (one instance, reset between);
    ``core`` and ``emulate`` as for :func:`simulate`."""
    binding = load_problem(problem)
    scenario = _emulated_scenario(scenario, emulate)
    results: dict[str, tuple[RunResult, dict[str, Any]]] = {}
    with plant_session(fmi_version, problem=binding) as slave:
        for name in controllers:
            result = run_episode(
                scenario,
                make_controller(name, scenario, core=core),
                problem=binding,
                slave=slave,
                core=core,
                **_emulation(emulate),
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
                "controllers": {n: s for n, (_, s) in results.items()},
            },
        )
    return results


def format_phase_table(summaries: dict[str, dict[str, Any]]) -> str:
    """Per-phase MAE and the range of each safety quantity per controller, as plain text."""
    names = list(summaries)
    first = next(iter(summaries.values()))
    phases = [p["name"] for p in first["phases"]]
    quantities = [k[4:] for k in first if k.startswith("min_")]
    head = f"{'controller':<12} {'status':<10} " + " ".join(f"{p + ' MAE':>13}" for p in phases)
    for q in quantities:
        head += f" {'min ' + q:>12} {'max ' + q:>12}"
    head += f" {'violations':>10}"
    lines = [head, "-" * len(head)]
    for name in names:
        s = summaries[name]
        row = f"{name:<12} {s['status']:<10} " + " ".join(
            f"{_num(p['mae'], '.3f'):>13}" for p in s["phases"]
        )
        for q in quantities:
            row += f" {_num(s[f'min_{q}'], '.2f'):>12} {_num(s[f'max_{q}'], '.2f'):>12}"
        lines.append(row + f" {s['safety_violation_steps']:>10}")
    return "\n".join(lines)


def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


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
    scenario: Any = None,
    fmi_version: int = 2,
) -> dict[str, Any]:
    """Run the four controllers on the problem's built-in scenario (or ``scenario``) and write
    the reproduction report: figures, per-phase table, the problem's claims checked and its
    own analysis (``binding.analysis``, e.g. CCC's linear analysis with python-control)."""
    from lbsc_fmi.binding.analysis import AnalysisSection
    from lbsc_fmi.errors import LbscError
    from lbsc_fmi.report import PaperRun, write_paper_report
    from lbsc_fmi.verification.provenance import provenance

    binding = load_problem(problem)
    scenario = scenario if scenario is not None else binding.load_scenario()
    results = compare(scenario, Path(out), problem=binding, fmi_version=fmi_version)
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
        fmi_version=fmi_version,
        problem=binding,
    )
    prov["problem"] = binding.name
    prov["scenario"] = scenario.name
    prov["coupling"] = scenario.coupling
    analysis: list[AnalysisSection] = []
    if binding.analysis is not None:  # the problem's own sections; a failure is shown as one
        try:
            analysis = list(binding.analysis(scenario))
        except LbscError as exc:
            analysis = [AnalysisSection("The analysis failed", str(exc), (), ())]
    files = write_paper_report(
        runs,
        Path(out),
        layout=binding.report_layout(scenario),
        claims=claims,
        provenance=prov,
        gp_controller="lbsc-paper",
        analysis=analysis,
    )
    return {"files": files, "claims": claims, "summaries": summaries, "analysis": analysis}
