"""The controllers compared on the same scenarios: failure rate, depth of the barrier
violations and tracking error of each (the report's comparison table)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

from lbsc_fmi.verification.requirements.catalogue import Catalogue
from lbsc_fmi.verification.requirements.monitors import MONITORS
from lbsc_fmi.verification.results.outcomes import (
    JUDGED,
    ControllerComparison,
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
)

__all__ = ["controller_comparison"]


def controller_comparison(
    catalogue: Catalogue, runs: Mapping[str, Sequence[ScenarioOutcome]]
) -> tuple[ControllerComparison, ...]:
    """Each controller of ``runs`` (controller -> its outcomes) over the scenarios that every
    controller with outcomes ran; nothing when fewer than two controllers have any."""
    safety = [r.id for r in catalogue.requirement if MONITORS[r.monitor].safety]
    by_controller: dict[str, dict[str, ScenarioOutcome]] = {}
    for controller, outcomes in runs.items():
        by_scenario = {json.dumps(o.scenario, sort_keys=True): o for o in outcomes}
        if by_scenario:
            by_controller[controller] = by_scenario
    if len(by_controller) < 2:
        return ()
    common = set.intersection(*(set(by_scenario) for by_scenario in by_controller.values()))
    rows = []
    for controller, by_scenario in by_controller.items():
        outcomes = [by_scenario[k] for k in sorted(common)]
        judged = [
            o
            for o in outcomes
            if o.status != ScenarioStatus.ERROR and all(o.verdicts.get(r) in JUDGED for r in safety)
        ]
        violating = [
            o for o in judged if any(o.verdicts[r] == ScenarioVerdict.FAIL for r in safety)
        ]
        depths = [-min(m for r in safety if (m := o.margins.get(r)) is not None) for o in violating]
        maes = [
            o.metrics["mae"]
            for o in outcomes
            if o.status != ScenarioStatus.ERROR and o.metrics.get("mae") is not None
        ]
        rows.append(
            ControllerComparison(
                controller=controller,
                scenarios=len(outcomes),
                failure_rate=len(violating) / len(judged) if judged else None,
                mean_violation=sum(depths) / len(depths) if depths else (0.0 if judged else None),
                mae=sum(maes) / len(maes) if maes else None,
                errors=sum(o.status == ScenarioStatus.ERROR for o in outcomes),
            )
        )
    return tuple(rows)
