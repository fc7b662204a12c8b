"""The scenarios the report plots: the counterexamples first (the worst first, see
:func:`worst_first`: the command line suggests the same one), then the worst case of each
violated requirement (any monitor), then of each safety and stability requirement,
:data:`MAX_TRACED` at most. Their columns come from the
trajectory kept from the evaluation (:mod:`.kept`) when there is one; a scenario without a
kept trajectory (or one that lacks a signal an STL requirement reads) is re-run
(deterministic) to record them. Each case carries the catalogue that judged it
(:class:`JudgedCase`): the report shows the STL requirements' formulas and draws their
robustness from its columns."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.master.cosim import RunResult
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign.evaluate import evaluate
from lbsc_fmi.verification.requirements.catalogue import Catalogue
from lbsc_fmi.verification.requirements.monitors import MONITORS
from lbsc_fmi.verification.results.kept import (
    read_kept,
    stl_signals,
    trace_arrays,
    trace_columns,
)
from lbsc_fmi.verification.results.outcomes import (
    JUDGED,
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
    TracedCase,
)

__all__ = [
    "MAX_TRACED",
    "JudgedCase",
    "trace",
    "trace_columns",
    "traced_case",
    "traced_cases",
    "worst",
    "worst_first",
]

MAX_TRACED = 6


@dataclass(frozen=True)
class JudgedCase(TracedCase):
    """A traced case with the catalogue that judged it (the requirement results carry no
    monitor parameters: the report reads the STL formulas here)."""

    catalogue: Catalogue | None = None


def trace(
    outcome: ScenarioOutcome,
    catalogue: Catalogue,
    reason: str,
    binding: ProblemBinding,
    settings: RunSettings,
    *,
    kept: Path | None = None,
) -> TracedCase:
    """The traced case of a scenario: its columns kept from the evaluation (``kept``: the
    directory of :mod:`.kept`), or else re-run (deterministic) as the ``settings`` that
    judged it say, so the drawn trajectory is the judged one."""
    scenario = binding.scenario_from_dict(outcome.scenario)
    columns = read_kept(kept, outcome.key)
    if columns is not None and set(stl_signals(catalogue, binding)) <= columns.keys():
        return _case(outcome, columns, scenario, reason, catalogue)
    _, result = evaluate(
        scenario, outcome.controller, catalogue, settings=settings, binding=binding
    )
    return traced_case(outcome, result, scenario, reason, binding, catalogue)


def traced_case(
    outcome: ScenarioOutcome,
    result: RunResult | None,
    scenario: ScenarioBase,
    reason: str,
    binding: ProblemBinding,
    catalogue: Catalogue | None = None,
) -> TracedCase:
    """The traced case of a run already made (``result``: None when there was none), judged
    by ``catalogue`` (None: unknown)."""
    columns: dict[str, list[float]] = {}
    if result is not None:
        extra = stl_signals(catalogue, binding) if catalogue is not None else ()
        arrays = trace_arrays(result, scenario, binding, extra)
        columns = {k: v.tolist() for k, v in arrays.items()}
    return _case(outcome, columns, scenario, reason, catalogue)


def _case(
    outcome: ScenarioOutcome,
    columns: dict[str, list[float]],
    scenario: ScenarioBase,
    reason: str,
    catalogue: Catalogue | None,
) -> TracedCase:
    return JudgedCase(
        outcome=outcome, columns=columns, scenario=scenario, reason=reason, catalogue=catalogue
    )


def worst(outcomes: Sequence[ScenarioOutcome], requirement_id: str) -> ScenarioOutcome | None:
    """The judged outcome with the smallest margin of the requirement (None: none judged)."""
    judged = [
        (m, o)
        for o in outcomes
        if o.verdicts.get(requirement_id) in JUDGED
        and (m := o.margins.get(requirement_id)) is not None
    ]
    return min(judged, key=lambda pair: pair[0])[1] if judged else None


def _first_failure(outcome: ScenarioOutcome, requirement_ids: Sequence[str]) -> tuple[int, float]:
    """(position in the catalogue of the first requirement the outcome fails, its margin)."""
    for i, rid in enumerate(requirement_ids):
        if outcome.verdicts.get(rid) == ScenarioVerdict.FAIL:
            m = outcome.margins.get(rid)
            return i, m if m is not None else 0.0
    return len(requirement_ids), 0.0


def worst_first(
    outcomes: Sequence[ScenarioOutcome], requirement_ids: Sequence[str]
) -> list[ScenarioOutcome]:
    """``outcomes`` ordered the worst first: by the first requirement each fails in catalogue
    order (``requirement_ids``), then by its margin (smallest first); outcomes failing nothing
    last. The report's traced cases and the command line's suggestion both use this order."""
    return sorted(outcomes, key=lambda o: _first_failure(o, requirement_ids))


def traced_cases(
    catalogue: Catalogue,
    outcomes: Sequence[ScenarioOutcome],
    counterexamples: Sequence[ScenarioOutcome],
    binding: ProblemBinding,
    settings: RunSettings,
    *,
    kept: Path | None = None,
) -> tuple[TracedCase, ...]:
    """The search's (shrunk) ``counterexamples`` (none: the worst failing one of
    ``outcomes``), the worst first, then the worst of ``outcomes`` for each traced
    requirement; each scenario once (``settings``, ``kept``: see :func:`trace`)."""
    traced: list[TracedCase] = []

    def draw(o: ScenarioOutcome, reason: str) -> TracedCase:
        return trace(o, catalogue, reason, binding, settings, kept=kept)

    seen: set[str] = set()
    ids = [r.id for r in catalogue.requirement]
    if not counterexamples:
        failing = worst_first([o for o in outcomes if o.status == ScenarioStatus.FAILED], ids)
        if failing:
            o = failing[0]
            rid = next(r for r in ids if o.verdicts.get(r) == ScenarioVerdict.FAIL)
            reason = f"counterexample: smallest margin of {rid}"
            traced.append(draw(o, reason))
            seen.add(o.key)
    for o in worst_first(counterexamples, ids):
        if o.key not in seen and len(traced) < MAX_TRACED:
            violated = ", ".join(rid for rid, v in o.verdicts.items() if v == ScenarioVerdict.FAIL)
            reason = f"counterexample (shrunk by hypothesis) of {violated}"
            traced.append(draw(o, reason))
            seen.add(o.key)
    # every violated requirement's worst case (whatever its monitor), then the worst case of
    # each traced requirement that holds everywhere
    worst_cases = [(req.id, worst(outcomes, req.id)) for req in catalogue.requirement]
    broken = [(rid, c) for rid, c in worst_cases if _violated(c, rid)]
    holding = [
        (req.id, c)
        for req, (_, c) in zip(catalogue.requirement, worst_cases, strict=True)
        if MONITORS[req.monitor].traced and not _violated(c, req.id)
    ]
    for rid, case in (*broken, *holding):
        if case is not None and case.key not in seen and len(traced) < MAX_TRACED:
            kind = "counterexample" if _violated(case, rid) else "worst case"
            traced.append(draw(case, f"{kind}: smallest margin of {rid}"))
            seen.add(case.key)
    return tuple(traced)


def _violated(case: ScenarioOutcome | None, requirement_id: str) -> bool:
    return case is not None and case.verdicts.get(requirement_id) == ScenarioVerdict.FAIL
