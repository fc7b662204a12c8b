"""What the ACC benchmark is expected to show, each checked against a run of the four
controllers on a scenario (the published case by default): safety kept by LBSC under the
stated model mismatch and lost by the nominal CBF-CLF-QP, the following distance, the GP band."""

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
    return claims
