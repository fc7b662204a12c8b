"""What the ACC benchmark is expected to show, each checked against a run of the four
controllers on a scenario (the published case by default): safety kept by LBSC under the
stated model mismatch and lost by the nominal CBF-CLF-QP, the following distance, the GP band,
and (when the scenario's design states ``accel_max`` / ``decel_max``) lbsc's acceleration level
holding COMF-ACCEL where the paper's LBSC does not."""

from __future__ import annotations

from typing import Any

from lbsc_fmi.master.summary import RunSummary

__all__ = ["acc_claims"]


def acc_claims(summaries: dict[str, RunSummary], runs: dict[str, Any]) -> list[dict[str, Any]]:
    claims: list[dict[str, Any]] = []

    def add(claim: str, reproduced: bool | None, evidence: str, reason: str = "") -> None:
        """``reason``: the measured facts behind a claim that does not hold (shown with it)."""
        claims.append(
            {
                "claim": claim,
                "reproduced": reproduced,
                "evidence": evidence,
                "reason": reason if reproduced is not True else "",
            }
        )

    lbsc, nominal = summaries.get("lbsc"), summaries.get("cbf-clf-qp")
    if lbsc:
        add(
            "LBSC keeps h >= 0 at every step under the stated model mismatch",
            lbsc.completed and lbsc.safety_violation_steps == 0,
            f"violation steps {lbsc.safety_violation_steps}; h on the true state in "
            f"[{lbsc.ranges['true_h'].min:.4g}, {lbsc.ranges['true_h'].max:.4g}] m",
            f"run status {lbsc.status}; {lbsc.safety_violation_steps} of "
            f"{lbsc.steps} steps with h < 0 on the true state",
        )
    if nominal:
        add(
            "CBF-CLF-QP on the nominal model leaves the safe set under the same mismatch",
            nominal.safety_violation_steps > 0,
            f"violation steps {nominal.safety_violation_steps} of {nominal.steps}",
            f"no step with h < 0: the stated mismatch is not enough for the nominal QP to leave "
            f"the safe set on this scenario (h on the true state >= "
            f"{nominal.ranges['true_h'].min:.4g} m)",
        )
    if lbsc and "lbsc" in runs:
        trajectory, scenario = runs["lbsc"].trajectory, runs["lbsc"].scenario
        gap = scenario.settings["time_headway"] * float(trajectory["v_lead"][-1])
        z_end = float(trajectory["z"][-1])
        add(
            "Once the barrier is active LBSC follows at the barrier's distance T_h v0",
            abs(z_end - gap) < 1.0,
            f"final distance {z_end:.2f} m against T_h v0 = {gap:.2f} m",
            f"the final distance is {z_end - gap:+.2f} m from T_h v0 (allowed: 1 m); the "
            "barrier may not be active at the end of the episode",
        )
        coverage = lbsc.gp_coverage.get("ego")
        add(
            "The true model error lies inside LBSC's GP band mu +- 3 sigma on >= 95 % of steps",
            coverage is not None and coverage >= 0.95,
            f"fraction inside the band {coverage:.4f}" if coverage is not None else "no GP",
            f"{100 * (1 - coverage):.2f} % of the steps outside the band (allowed: 5 %)"
            if coverage is not None
            else "the LBSC run recorded no GP prediction",
        )
    comfort = _comfort_claim(runs)
    if comfort is not None:
        add(*comfort)
    return claims


def _comfort_claim(runs: dict[str, Any]) -> tuple[str, bool | None, str, str] | None:
    """lbsc's acceleration level against COMF-ACCEL (judged as the catalogue's monitor
    judges it: ISO 15622's 2-s mean of the true acceleration, barrier-active windows not
    judged), with lbsc-paper (no comfort level) for contrast; None when the scenario's design
    has no acceleration bound."""
    run = runs.get("lbsc")
    if run is None or (run.scenario.design.accel_max, run.scenario.design.decel_max) == (
        None,
        None,
    ):
        return None
    # imported here: the problem registry and the catalogue import this problem's package
    from lbsc_fmi.binding.registry import load_problem
    from lbsc_fmi.verification.requirements import monitors
    from lbsc_fmi.verification.requirements.catalogue import load_catalogue

    binding = load_problem("acc")
    requirement = {r.id: r for r in load_catalogue(None, binding).requirement}["COMF-ACCEL"]
    margins = {
        name: monitors.margin(requirement, runs[name].trajectory, runs[name].scenario, binding)
        for name in ("lbsc", "lbsc-paper")
        if name in runs
    }
    mine = margins["lbsc"]
    design = run.scenario.design
    evidence = (
        f"COMF-ACCEL margin (distance of the 2-s mean acceleration to the nearer bound): lbsc "
        f"{_number(mine)} m/s2 with its level [-{_number(design.decel_max)}, "
        f"{_number(design.accel_max)}] m/s2"
        + (
            f"; lbsc-paper (without) {_number(margins['lbsc-paper'])} m/s2"
            if len(margins) > 1
            else ""
        )
    )
    return (
        "lbsc's acceleration level keeps the 2-s mean acceleration within ISO 15622's "
        "[-3.5, 2.0] m/s2 where no barrier binds (COMF-ACCEL)",
        None if mine is None else mine >= 0.0,
        evidence,
        "the 2-s mean leaves the bounds by more than the level's margin: the learned error "
        "lags the true one (a mass or resistance change faster than the GP follows)",
    )


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3g}"
