"""The paper's claims about its benchmark (SPEC), each checked against this run of the four
controllers on the paper scenario: reproduced, not reproduced, or not judged (timing)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from lbsc_fmi.master.cosim import RunResult
from lbsc_fmi.master.summary import PhaseSummary, RunSummary

#: The claims are the paper's: they judge its LBSC as published (lbsc adds a comfort level).
PAPER_LBSC = "lbsc-paper"

__all__ = ["PUBLISHED_COST", "paper_claims"]


#: The paper's published cost (Python 3.6, CVXOPT): per QP, per control step, per episode.
PUBLISHED_COST = {"qp_ms": 2.45, "step_ms": 9.8, "episode_s": 49.0}


def _phase(summary: RunSummary, index: int) -> PhaseSummary:
    return summary.phases[index]


def _known(value: float | None) -> float:
    """A figure a claim computes with (None: a run that ended early did not measure it)."""
    if value is None:
        raise ValueError("a claim needs a figure the run did not measure (did it end early?)")
    return value


def _f(value: Any, fmt: str = ".3f") -> str:
    return format(value, fmt) if isinstance(value, int | float) else "\u2014"


def _headway_text(phase: PhaseSummary) -> str:
    headway = phase.ranges.get("headway")
    low, high = (headway.min, headway.max) if headway else (None, None)
    return f"[{_f(low, '.2f')}, {_f(high, '.2f')}] m"


def _mae_reason(mine: RunSummary, theirs: RunSummary, other: str) -> str:
    """Where LBSC's MAE is not below the other's, phase by phase."""
    worse = [
        f"{p.name} ({_f(a.mae)} vs {_f(p.mae)} m/s)"
        for a, p in zip(mine.phases, theirs.phases, strict=True)
        if a.mae is not None and p.mae is not None and a.mae >= p.mae
    ]
    return (
        f"LBSC's MAE is not below {other.upper()}'s in {', '.join(worse) or 'no phase'}; the "
        f"episode MAE ({_f(mine.mae)} vs {_f(theirs.mae)} m/s) is dominated by phase 2, "
        "where the headway barrier stops both from tracking v_d. The paper gives no numbers "
        f"for {other.upper()}'s design (horizon, sampling, weights): the values in paper.toml "
        "are this reproduction's choice."
    )


def _tv_by_phase(run: RunResult, phases: Sequence[PhaseSummary]) -> list[float]:
    t = np.asarray(run.trajectory["time"], dtype=float)
    du = np.abs(np.diff(np.asarray(run.trajectory["u4"], dtype=float)))
    return [float(np.sum(du[(t[1:] > p.t_start) & (t[1:] <= p.t_end)])) for p in phases]


def paper_claims(
    summaries: dict[str, RunSummary], runs: dict[str, RunResult] | None = None
) -> list[dict[str, Any]]:
    """Each claim of the paper (SPEC) with whether it reproduces here, and the numbers."""
    lbsc, lbsc_n = summaries.get(PAPER_LBSC), summaries.get("lbsc-n")
    claims: list[dict[str, Any]] = []
    if lbsc:
        claims.append(_headway_claim(lbsc))
    if lbsc_n and len(lbsc_n.phases) >= 3:
        claims.append(_lbsc_n_violation_claim(lbsc_n))
    if lbsc:
        claims += _mae_claims(lbsc, summaries)
        if "gpas" in summaries:
            claims.append(_convergence_claim(lbsc, summaries["gpas"], lbsc_n))
        claims.append(_conflict_claim(lbsc))
        claims.append(_coverage_claim(lbsc))
        claims.append(_cost_claim(lbsc))
    if runs and PAPER_LBSC in runs and "gpas" in runs:
        claims.append(_smoothness_claim(summaries, runs))
    return claims


def _claim(claim: str, reproduced: bool | None, evidence: str, reason: str = "") -> dict[str, Any]:
    """``reason``: the measured facts behind a claim that does not reproduce (and what the
    paper leaves open), shown beside it in the report."""
    return {
        "claim": claim,
        "reproduced": reproduced,
        "evidence": evidence,
        "reason": reason if reproduced is not True else "",
    }


def _headway_claim(lbsc: RunSummary) -> dict[str, Any]:
    bad = [p.name for p in lbsc.phases if p.safety_violation_steps]
    headway = lbsc.ranges["headway"]
    return _claim(
        "LBSC keeps the headway inside [25, 100] m in every phase",
        not bad and lbsc.completed,
        f"headway range {headway.min:.2f} .. {headway.max:.2f} m; "
        f"violation steps per phase {[p.safety_violation_steps for p in lbsc.phases]}",
        (
            f"run status {lbsc.status}; "
            + "; ".join(
                f"{p.name}: {p.safety_violation_steps} violation steps, headway " + _headway_text(p)
                for p in lbsc.phases
                if p.safety_violation_steps
            )
        ),
    )


def _lbsc_n_violation_claim(lbsc_n: RunSummary) -> dict[str, Any]:
    v = [p.safety_violation_steps for p in lbsc_n.phases]
    headway = lbsc_n.ranges["headway"]
    return _claim(
        "LBSC-N violates the headway constraint in phases 2 and 3",
        v[1] > 0 and v[2] > 0,
        f"LBSC-N violation steps per phase {v}; headway range "
        f"{headway.min:.2f} .. {headway.max:.2f} m",
        "; ".join(
            f"in {p.name} LBSC-N's headway stays in {_headway_text(p)}, inside [25, 100] m"
            for p in lbsc_n.phases[1:3]
            if not p.safety_violation_steps
        )
        + ". The paper gives the phase-3 grade (2.5 sin(0.5 t)) but not the amplitude of "
        "the lead car's oscillation (\"slightly\"); with paper.toml's 1 m/s sine LBSC-N's "
        "phase-3 headway stays inside the bounds.",
    )


def _mae_claims(lbsc: RunSummary, summaries: dict[str, RunSummary]) -> list[dict[str, Any]]:
    claims = []
    for other in ("cbf-clf-qp", "gpas"):
        if other not in summaries:
            continue
        mine = [p.mae for p in lbsc.phases]
        theirs = [p.mae for p in summaries[other].phases]
        below = [
            a is not None and b is not None and a < b for a, b in zip(mine, theirs, strict=True)
        ]
        overall_mine, overall_theirs = _known(lbsc.mae), _known(summaries[other].mae)
        claims.append(
            _claim(
                f"LBSC's tracking MAE is well below {other.upper()}'s",
                overall_mine < overall_theirs,
                f"episode MAE {overall_mine:.3f} vs {overall_theirs:.3f} m/s; per phase "
                + ", ".join(f"{a:.3f} vs {b:.3f}" for a, b in zip(mine, theirs, strict=True))
                + f" (LBSC lower in {sum(below)} of {len(below)} phases)",
                _mae_reason(lbsc, summaries[other], other),
            )
        )
    return claims


def _convergence_claim(
    lbsc: RunSummary, gpas: RunSummary, lbsc_n: RunSummary | None
) -> dict[str, Any]:
    a, b = _known(_phase(lbsc, 0).mae), _known(_phase(gpas, 0).mae)
    return _claim(
        "In phase 1 LBSC converges to v_d faster than GPAS",
        a < b,
        f"phase-1 MAE {a:.3f} vs {b:.3f} m/s",
        f"LBSC's phase-1 MAE is {a / b:.1f} times GPAS's"
        + (
            f"; LBSC-N's is {_phase(lbsc_n, 0).mae:.3f} m/s, so the learned model "
            "is not what slows it: LBSC's QP asks V to decay only at the CLF's rate "
            "c = 0.6, a constraint GPAS's MPC does not have"
            if lbsc_n
            else ""
        )
        + ". The paper shows the convergence only as a plot (Fig. 4 b) without "
        "numbers and states no GPAS horizon or weights.",
    )


def _conflict_claim(lbsc: RunSummary) -> dict[str, Any]:
    p1, p2 = _known(_phase(lbsc, 0).mae), _known(_phase(lbsc, 1).mae)
    return _claim(
        "LBSC's phase-2 MAE is much larger than its phase-1 MAE (safety wins the conflict)",
        p2 > 2.0 * p1,
        f"phase 1 {p1:.3f} m/s, phase 2 {p2:.3f} m/s (ratio {p2 / p1:.1f})",
        f"the phase-2 MAE is only {p2 / p1:.1f} times the phase-1 MAE (needed: > 2)",
    )


def _coverage_claim(lbsc: RunSummary) -> dict[str, Any]:
    cov = lbsc.gp_coverage
    return _claim(
        "The true model errors of cars 3 and 4 lie inside the GP's mu +- 3 sigma band",
        all(v is not None and v >= 0.95 for v in cov.values()),
        "fraction of steps inside the band: "
        + ", ".join(f"{k} {v:.4f}" for k, v in cov.items() if v is not None),
        "below 95 % inside the band: "
        + ", ".join(f"{k} {v:.4f}" for k, v in cov.items() if v is None or v < 0.95),
    )


def _cost_claim(lbsc: RunSummary) -> dict[str, Any]:
    step = _known(lbsc.step_time_us.median)
    qp = _known(lbsc.qp_time_us.median)
    return _claim(
        "Real-time cost (paper: 2.45 ms per QP, 9.8 ms per step, 49 s per 100-s episode)",
        None,
        f"here: {qp / 1000:.4f} ms per QP, {step / 1000:.4f} ms per step (medians), "
        f"{lbsc.wall_time_s:.2f} s per episode including the FMU",
    )


def _smoothness_claim(
    summaries: dict[str, RunSummary], runs: dict[str, RunResult]
) -> dict[str, Any]:
    tv = {n: float(np.sum(np.abs(np.diff(runs[n].trajectory["u4"])))) for n in (PAPER_LBSC, "gpas")}
    phases = summaries[PAPER_LBSC].phases if PAPER_LBSC in summaries else ()
    per = {n: _tv_by_phase(runs[n], phases) for n in (PAPER_LBSC, "gpas")}
    smooth = runs.get("lbsc")
    smooth_tv = float(np.sum(np.abs(np.diff(smooth.trajectory["u4"])))) if smooth else None
    reason = ""
    if phases and tv[PAPER_LBSC] > 0:
        reason = _smoothness_reason(tv, per, phases)
    return _claim(
        "LBSC's wheel force is smoother than GPAS's",
        tv[PAPER_LBSC] < tv["gpas"],
        f"total variation of u4: LBSC {tv[PAPER_LBSC]:.3g} N, GPAS {tv['gpas']:.3g} N"
        + (
            f"; beyond the paper, lbsc with its input-rate level {smooth_tv:.3g} N"
            if smooth_tv is not None
            else ""
        ),
        reason,
    )


def _smoothness_reason(
    tv: dict[str, float], per: dict[str, list[float]], phases: Sequence[PhaseSummary]
) -> str:
    k = int(np.argmax(per[PAPER_LBSC]))
    return (
        "per phase, LBSC "
        + ", ".join(f"{v:.3g}" for v in per[PAPER_LBSC])
        + " N against GPAS "
        + ", ".join(f"{v:.3g}" for v in per["gpas"])
        + f" N: {100 * per[PAPER_LBSC][k] / tv[PAPER_LBSC]:.0f} % of LBSC's variation is in "
        f"{phases[k].name} (see the wheel-force panels of Fig. 4 a). The paper "
        "does not say how it measures smoothness; here: the total variation of u4."
    )
