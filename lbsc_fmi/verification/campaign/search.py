"""Search mode: one hypothesis-driven falsification search, run inside a worker.

Hypothesis draws scenarios from the same generator as the statistical mode; each run's
margins are passed to ``hypothesis.target`` so the search pushes toward the boundary; the
first in-envelope violation of a deterministic requirement fails the property, hypothesis
shrinks it to a minimal counterexample, and the example database (a project directory)
replays known counterexamples first on the next run. Every evaluated scenario is stored
as it completes (its trajectory kept while the report may draw it, :mod:`.kept`); a scenario
already stored (a restart with the same seed) is not re-run.

``examples`` is hypothesis's ``max_examples``: the scenarios its generate phase evaluates.
Replaying the database, targeting and shrinking run more episodes; ``max_episodes`` bounds
them all: once this search has run that many, every new scenario is rejected unrun, so the
search ends (a counterexample is then as small as the shrinking got within the budget).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Phase, given, reject, seed, settings, target
from hypothesis.database import DirectoryBasedExampleDatabase
from hypothesis.errors import HypothesisException

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.draw import scenarios
from lbsc_fmi.schema import load
from lbsc_fmi.verification.campaign.evaluate import evaluate
from lbsc_fmi.verification.campaign.tasks import SearchResult, SearchTask, scenario_key
from lbsc_fmi.verification.requirements.catalogue import catalogue_from_dict
from lbsc_fmi.verification.results.kept import KEPT_DIR, Keeper, stl_signals, trace_arrays
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome
from lbsc_fmi.verification.results.store import ResultStore

__all__ = ["RequirementViolated", "search_task"]


class RequirementViolated(AssertionError):
    """The property of a search: no in-envelope violation of a deterministic requirement.

    Each requirement raises its own subclass, so hypothesis tells the failures apart and
    shrinks a minimal counterexample for each requirement it violates.
    """

    requirement = ""


def _violation_type(requirement_id: str) -> type[RequirementViolated]:
    name = "Violated_" + "".join(c if c.isalnum() else "_" for c in requirement_id)
    return type(name, (RequirementViolated,), {"requirement": requirement_id})


def search_task(task: SearchTask) -> SearchResult:
    binding = load_problem(task.settings.problem)
    catalogue = catalogue_from_dict(task.catalogue, binding)
    space: Any = load(binding.generator.space_type, task.space)
    base = binding.scenario_from_dict(task.base)
    controller = task.controller
    store = _open_store(task.store)
    keeper = Keeper(Path(task.store).parent / KEPT_DIR, catalogue, every_failure=True)
    read = stl_signals(catalogue, binding)  # kept with each trace: the report draws them
    deterministic = [r.id for r in catalogue.requirement if r.deterministic]
    cached = {o.key: o for o in store.outcomes(controller)}
    last_failure: dict[str, ScenarioOutcome] = {}
    violation_types = {rid: _violation_type(rid) for rid in deterministic}
    budget = task.max_episodes
    episodes = 0
    exhausted = False

    def run(scenario: ScenarioBase) -> ScenarioOutcome:
        nonlocal episodes, exhausted
        scenario = scenario.replace(name=f"search-{scenario_key(scenario, controller)[:10]}")
        key = scenario_key(scenario, controller)
        if key in cached:
            return cached[key]
        if budget and episodes >= budget:
            exhausted = True
            reject()  # over budget: not run, so hypothesis runs out of examples and stops
        episodes += 1
        outcome, result = evaluate(
            scenario, controller, catalogue, settings=task.settings, binding=binding
        )
        if store.put(outcome) and result is not None:
            keeper.offer(outcome, trace_arrays(result, scenario, binding, read))
        cached[key] = outcome
        return outcome

    @settings(
        max_examples=task.examples,
        database=DirectoryBasedExampleDatabase(task.database),
        deadline=None,
        derandomize=False,
        phases=(Phase.explicit, Phase.reuse, Phase.generate, Phase.target, Phase.shrink),
        suppress_health_check=list(HealthCheck),
        report_multiple_bugs=True,
        print_blob=False,
    )
    @seed(task.seed)
    @given(scenarios(binding.generator, space, base))
    def no_violation(scenario: ScenarioBase) -> None:
        outcome = run(scenario)
        if outcome.status == "error":
            return  # recorded as an error; not a counterexample of a requirement
        for rid in deterministic:
            m = outcome.margins.get(rid)
            if outcome.verdicts.get(rid) in ("pass", "fail") and m is not None and math.isfinite(m):
                target(-m, label=rid)
        failing = [rid for rid in deterministic if outcome.verdicts.get(rid) == "fail"]
        if failing:
            first = failing[0]  # catalogue order: safety before stability
            last_failure[first] = outcome
            raise violation_types[first](
                f"{outcome.name}: {first} margin {outcome.margins[first]:.4g}"
            )

    notes: list[str] = []
    found: list[str] = []
    try:
        no_violation()
    except RequirementViolated as exc:
        found = [exc.requirement]
    except BaseExceptionGroup as group:  # several requirements violated: one minimal each
        matched, rest = group.split(RequirementViolated)
        if rest is not None:
            raise rest from None
        found = [e.requirement for e in _leaves(matched)]  # type: ignore[attr-defined]
    except HypothesisException as exc:
        notes.append(f"search {task.index}: hypothesis stopped: {type(exc).__name__}: {exc}")
    finally:
        store.close()
    if exhausted:
        notes.append(
            f"search {task.index} reached its budget of {budget} episodes and stopped there "
            "(--max-episodes); a counterexample it found is as small as shrinking got by then"
        )
    # hypothesis replays each shrunk example last, so the last failure recorded per
    # requirement is that requirement's minimal counterexample
    counterexamples = tuple(
        last_failure[rid] for rid in dict.fromkeys(found) if rid in last_failure
    )
    keeper.settle(o.key for o in counterexamples)
    return SearchResult(counterexamples=counterexamples, notes=tuple(notes))


def _leaves(group: BaseExceptionGroup | None) -> list[BaseException]:
    if group is None:
        return []
    out: list[BaseException] = []
    for exc in group.exceptions:
        out.extend(_leaves(exc) if isinstance(exc, BaseExceptionGroup) else [exc])
    return out


def _open_store(path: str) -> ResultStore:
    """The campaign's store, opened by a worker (the campaign already set its identity)."""
    import sqlite3

    db = sqlite3.connect(path, timeout=60.0)
    (campaign_id,) = db.execute("SELECT value FROM meta WHERE key = 'campaign_id'").fetchone()
    db.close()
    return ResultStore(path, campaign_id, {})
