"""The main jobs: run one controller on a scenario, or all four for the paper's comparison."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.master.cosim import RunResult, plant_session, run_episode
from lbsc_fmi.master.summary import summarize
from lbsc_fmi.scenario.model import Scenario, paper_scenario

__all__ = [
    "PUBLISHED_COST",
    "compare",
    "format_phase_table",
    "paper_claims",
    "paper_report",
    "simulate",
]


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
        _write_json(
            Path(out) / "summary.json", {"controllers": {n: s for n, (_, s) in results.items()}}
        )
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


# -- the paper-reproduction report -----------------------------------------------------------

#: The paper's published cost (Python 3.6, CVXOPT): per QP, per control step, per episode.
PUBLISHED_COST = {"qp_ms": 2.45, "step_ms": 9.8, "episode_s": 49.0}


def _phase(summary: dict[str, Any], index: int) -> dict[str, Any]:
    return summary["phases"][index]


def paper_claims(
    summaries: dict[str, dict[str, Any]], runs: dict[str, RunResult] | None = None
) -> list[dict[str, Any]]:
    """Each claim of the paper (SPEC) with whether it reproduces here, and the numbers."""
    lbsc, lbsc_n = summaries.get("lbsc"), summaries.get("lbsc-n")
    claims: list[dict[str, Any]] = []

    def add(claim: str, reproduced: bool | None, evidence: str) -> None:
        claims.append({"claim": claim, "reproduced": reproduced, "evidence": evidence})

    if lbsc:
        bad = [p["name"] for p in lbsc["phases"] if p["safety_violation_steps"]]
        add(
            "LBSC keeps the headway inside [25, 100] m in every phase",
            not bad and lbsc["status"] == "completed",
            f"headway range {lbsc['min_headway']:.2f} .. {lbsc['max_headway']:.2f} m; "
            f"violation steps per phase {[p['safety_violation_steps'] for p in lbsc['phases']]}",
        )
    if lbsc_n and len(lbsc_n["phases"]) >= 3:
        v = [p["safety_violation_steps"] for p in lbsc_n["phases"]]
        add(
            "LBSC-N violates the headway constraint in phases 2 and 3",
            v[1] > 0 and v[2] > 0,
            f"LBSC-N violation steps per phase {v}; headway range "
            f"{lbsc_n['min_headway']:.2f} .. {lbsc_n['max_headway']:.2f} m",
        )
    if lbsc:
        for other in ("cbf-clf-qp", "gpas"):
            if other not in summaries:
                continue
            mine = [p["mae"] for p in lbsc["phases"]]
            theirs = [p["mae"] for p in summaries[other]["phases"]]
            below = [
                a is not None and b is not None and a < b for a, b in zip(mine, theirs, strict=True)
            ]
            overall_mine, overall_theirs = lbsc["mae"], summaries[other]["mae"]
            add(
                f"LBSC's tracking MAE is well below {other.upper()}'s",
                overall_mine < overall_theirs,
                f"episode MAE {overall_mine:.3f} vs {overall_theirs:.3f} m/s; per phase "
                + ", ".join(f"{a:.3f} vs {b:.3f}" for a, b in zip(mine, theirs, strict=True))
                + f" (LBSC lower in {sum(below)} of {len(below)} phases)",
            )
        if "gpas" in summaries:
            a, b = _phase(lbsc, 0)["mae"], _phase(summaries["gpas"], 0)["mae"]
            add(
                "In phase 1 LBSC converges to v_d faster than GPAS",
                a < b,
                f"phase-1 MAE {a:.3f} vs {b:.3f} m/s",
            )
        p1, p2 = _phase(lbsc, 0)["mae"], _phase(lbsc, 1)["mae"]
        add(
            "LBSC's phase-2 MAE is much larger than its phase-1 MAE (safety wins the conflict)",
            p2 > 2.0 * p1,
            f"phase 1 {p1:.3f} m/s, phase 2 {p2:.3f} m/s (ratio {p2 / p1:.1f})",
        )
        cov = lbsc["gp_coverage"]
        add(
            "The true model errors of cars 3 and 4 lie inside the GP's mu +- 3 sigma band",
            all(v is not None and v >= 0.95 for v in cov.values()),
            "fraction of steps inside the band: "
            + ", ".join(f"{k} {v:.4f}" for k, v in cov.items() if v is not None),
        )
        step = lbsc["step_time_us"]["median"]
        qp = lbsc["qp_time_us"]["median"]
        add(
            "Real-time cost (paper: 2.45 ms per QP, 9.8 ms per step, 49 s per 100-s episode)",
            None,
            f"here: {qp / 1000:.4f} ms per QP, {step / 1000:.4f} ms per step (medians), "
            f"{lbsc['wall_time_s']:.2f} s per episode including the FMU",
        )
    if runs and "lbsc" in runs and "gpas" in runs:
        tv = {n: float(np.sum(np.abs(np.diff(runs[n].trajectory["u4"])))) for n in ("lbsc", "gpas")}
        add(
            "LBSC's wheel force is smoother than GPAS's",
            tv["lbsc"] < tv["gpas"],
            f"total variation of u4: LBSC {tv['lbsc']:.3g} N, GPAS {tv['gpas']:.3g} N",
        )
    return claims


def paper_report(
    out: str | Path, *, scenario: Scenario | None = None, fmi_version: int = 2
) -> dict[str, Any]:
    """Run the four controllers on the paper scenario and write the reproduction report."""
    from lbsc_fmi.report import PaperRun, write_paper_report
    from lbsc_fmi.verification.provenance import provenance

    scenario = scenario or paper_scenario()
    results = compare(scenario, Path(out), fmi_version=fmi_version)
    summaries = {name: s for name, (_, s) in results.items()}
    claims = paper_claims(summaries, {name: r for name, (r, _) in results.items()})
    runs = {
        name: PaperRun(
            controller=name,
            columns={c: result.trajectory[c].tolist() for c in result.trajectory.columns},
            summary=summary,
        )
        for name, (result, summary) in results.items()
    }
    bounds = scenario.limits()
    prov = provenance(
        seeds={"gpas": scenario.design.gpas.seed, "sensors": scenario.sensors.seed},
        fmi_version=fmi_version,
    )
    prov["scenario"] = scenario.name
    files = write_paper_report(
        runs, Path(out), bounds=bounds, claims=claims, provenance=prov, gp_controller="lbsc"
    )
    return {"files": files, "claims": claims, "summaries": summaries}
