"""Running a plan's work on an executor: the scenarios still to evaluate, each outcome
committed to the store as it arrives (and its trajectory kept while the report may draw it,
:mod:`.kept`), and the K hypothesis searches of search mode."""

from __future__ import annotations

import threading

from lbsc_fmi.scenario.draw import sample_scenario
from lbsc_fmi.scenario.files import scenario_to_dict
from lbsc_fmi.verification.campaign.evaluate import evaluate_task_traced
from lbsc_fmi.verification.campaign.executors import Executor
from lbsc_fmi.verification.campaign.plan import CampaignPlan
from lbsc_fmi.verification.campaign.progress import Progress
from lbsc_fmi.verification.campaign.search import search_task
from lbsc_fmi.verification.campaign.tasks import Evaluated, EvaluationTask, data_key, scenario_key
from lbsc_fmi.verification.results.kept import Keeper
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome
from lbsc_fmi.verification.results.store import ResultStore

__all__ = [
    "as_outcome",
    "comparison_tasks",
    "evaluate_all",
    "phases",
    "search",
    "statistical_tasks",
]


def statistical_tasks(plan: CampaignPlan, done: set[str]) -> list[EvaluationTask]:
    """The i.i.d. scenarios not yet in ``done`` (stored keys); the first
    ``compare_examples`` of them with every compared controller too."""
    others = plan.others()
    tasks: list[EvaluationTask] = []
    for i in range(plan.examples):
        scenario = sample_scenario(plan.binding.generator, plan.space, plan.base, plan.seed, i)
        data = scenario_to_dict(scenario)  # once per scenario: every key and task reuses it
        controllers = [plan.controller, *(others if i < plan.compare_examples else [])]
        tasks.extend(
            plan.evaluation_task(scenario, c, i, data)
            for c in controllers
            if data_key(data, c) not in done
        )
    return tasks


def comparison_tasks(plan: CampaignPlan, store: ResultStore) -> list[EvaluationTask]:
    """Search mode: the other controllers on the first examples the search evaluated."""
    done = store.keys()
    mine = [o for o in store.outcomes(plan.controller) if o.status != "error"]
    tasks: list[EvaluationTask] = []
    for i, outcome in enumerate(mine[: plan.compare_examples]):
        scenario = plan.binding.scenario_from_dict(outcome.scenario)
        tasks.extend(
            plan.evaluation_task(scenario, c, i)
            for c in plan.compare_controllers
            if c != plan.controller and scenario_key(scenario, c) not in done
        )
    return tasks


def as_outcome(
    task: EvaluationTask, result: Evaluated | ScenarioOutcome | Exception
) -> ScenarioOutcome:
    """The outcome of a task, also when its worker raised or died (an error outcome)."""
    if isinstance(result, Evaluated):
        return result.outcome
    if isinstance(result, ScenarioOutcome):
        return result
    return task.error(f"{type(result).__name__}: {result}")


def phases(tasks: list[EvaluationTask], label: str) -> list[tuple[str, list[EvaluationTask]]]:
    """``tasks`` grouped by controller, one phase each: the controller under verification
    first (``label`` is "verify NAME"), then each comparison controller in order of appearance."""
    main = label.removeprefix("verify ") if label.startswith("verify ") else None
    groups: dict[str, list[EvaluationTask]] = {}
    for task in tasks:
        groups.setdefault(task.controller, []).append(task)
    order = sorted(groups, key=lambda c: c != main)  # stable: the main controller first
    return [(f"verify {c}" if c == main else f"compare {c}", groups[c]) for c in order]


def evaluate_all(
    executor: Executor,
    tasks: list[EvaluationTask],
    store: ResultStore,
    label: str,
    progress: bool | None,
    keeper: Keeper | None = None,
) -> None:
    """Evaluate ``tasks``, committing each outcome to ``store`` as it arrives, and offering
    its trajectory to ``keeper`` (the controller under verification's); one phase (and one
    progress bar, with that phase's counts) per controller."""
    for name, group in phases(tasks, label):
        bar = Progress(len(group), name, enabled=progress)
        try:
            for task, result in executor.imap(evaluate_task_traced, group):
                outcome = as_outcome(task, result)
                if store.put(outcome) and keeper is not None and isinstance(result, Evaluated):
                    keeper.offer(outcome, result.trace)
                bar.update(outcome.status)
        finally:
            bar.close()


def _share(total: int, k: int, j: int) -> int:
    return total // k + (1 if j < total % k else 0)


def search(
    plan: CampaignPlan, executor: Executor, store: ResultStore
) -> tuple[list[ScenarioOutcome], list[str]]:
    """K independent hypothesis searches (one per worker), sharing the example database and
    the episode budget: their counterexamples and notes. The searches store what they
    evaluate themselves; the progress counts every episode they store (generation, targeting
    and shrinking alike) and the failing ones, read from the store as they arrive."""
    k = max(1, min(executor.workers, plan.examples))
    tasks = [
        plan.search_task(
            j, _share(plan.examples, k, j), store.path, _share(plan.max_episodes, k, j)
        )
        for j in range(k)
    ]
    bar = Progress(
        plan.max_episodes,
        f"search {plan.controller} ({plan.examples} examples, at most {plan.max_episodes} "
        f"episodes, {k} searches)",
        enabled=plan.progress,
    )
    before = ResultStore.tally(store.path, plan.controller)
    stop = threading.Event()

    def update() -> None:
        now = ResultStore.tally(store.path, plan.controller)
        bar.set_counts({s: n - before.get(s, 0) for s, n in now.items()})

    def watch() -> None:
        while not stop.wait(1.0):
            update()

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    found: list[ScenarioOutcome] = []
    notes: list[str] = []
    try:
        for task, result in executor.imap(search_task, tasks):
            if isinstance(result, Exception):
                notes.append(
                    f"search {task.index} ended with an error: {type(result).__name__}: {result}"
                )
                continue
            notes.extend(result.notes)
            found.extend(result.counterexamples)
    finally:
        stop.set()
        watcher.join()
        update()  # the last episodes, stored after the watcher's last look
        bar.close()
    return found, notes
