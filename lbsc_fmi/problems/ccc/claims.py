"""The paper's claims about its benchmark (SPEC), each checked against this run of the four
controllers on the paper scenario: reproduced, not reproduced, or not judged (timing)."""

from __future__ import annotations

from typing import Any

import numpy as np

from lbsc_fmi.master.cosim import RunResult

__all__ = ["PUBLISHED_COST", "paper_claims"]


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
