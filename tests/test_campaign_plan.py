"""The typed pieces of a campaign: plan resolution, tasks (picklable, keyed), the task lists
of a run, error outcomes. Fast: nothing here runs an episode."""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import pytest

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.problems.ccc import binding
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign import CampaignOptions, load_campaign
from lbsc_fmi.verification.campaign.dispatch import as_outcome, statistical_tasks
from lbsc_fmi.verification.campaign.executors import WorkerDied
from lbsc_fmi.verification.campaign.plan import CampaignPlan, resolve_plan
from lbsc_fmi.verification.campaign.tasks import EvaluationTask, SearchResult, scenario_key

QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"


def _plan(tmp_path: Path, **options: object) -> CampaignPlan:
    if "core" in options:
        options["settings"] = RunSettings(core=options.pop("core"))  # type: ignore[arg-type]
    return resolve_plan(
        CampaignOptions(controller="lbsc", out=tmp_path, campaign=QUICK, **options)  # type: ignore[arg-type]
    )


def test_plan_resolution_names_every_invalid_option(tmp_path):
    with pytest.raises(ConfigError) as info:
        resolve_plan(
            CampaignOptions(
                controller="nope", out=tmp_path, examples=0, workers=0, duration=float("nan")
            )
        )
    message = str(info.value)
    for option in ("controller:", "examples:", "workers:", "duration:"):
        assert option in message


def test_plan_merges_the_options_into_the_campaign_file(tmp_path):
    definition, space, base = load_campaign(QUICK, binding())
    plan = _plan(tmp_path)
    assert (plan.seed, plan.examples, plan.name) == (definition.seed, definition.examples, "quick")
    assert plan.space == space and plan.base == base
    assert plan.database == Path(".lbsc-fmi") / "hypothesis" / "lbsc"
    assert plan.store_path == tmp_path / "results.sqlite" and plan.problem == "ccc"
    plan = _plan(tmp_path, seed=3, examples=5, duration=2.0, database=tmp_path / "db")
    assert (plan.seed, plan.examples, plan.space.duration) == (3, 5, 2.0)
    assert plan.space.segments == space.segments
    assert plan.database == tmp_path / "db" / "lbsc"


def test_the_campaign_id_depends_on_the_results_not_on_how_they_are_run(tmp_path):
    plan = _plan(tmp_path)
    assert _plan(tmp_path, workers=1, progress=False).campaign_id() == plan.campaign_id()
    assert _plan(tmp_path, seed=1).campaign_id() != plan.campaign_id()
    assert _plan(tmp_path, compare=False).campaign_id() != plan.campaign_id()
    # the reference core (what every campaign ran before the compiled one): no "core" key,
    # so the ids and resumable stores of those campaigns stay what they were
    reference = _plan(tmp_path, core="reference")
    assert reference.description() == {
        "problem": "ccc",
        "mode": "statistical",
        "controller": "lbsc",
        "seed": plan.seed,
        "examples": plan.examples,
    }
    compiled = {"core": "compiled"} if plan.core == "compiled" else {}
    assert plan.description() == {**reference.description(), **compiled}


def test_tasks_are_keyed_and_survive_pickling(tmp_path):
    base = _plan(tmp_path)
    settings = dataclasses.replace(base.settings, problem="/some/problem.py")
    plan = dataclasses.replace(base, settings=settings)
    task = plan.evaluation_task(plan.base, "cbf-clf-qp", 4)
    assert task.key == scenario_key(plan.base, "cbf-clf-qp") and task.settings == settings
    assert pickle.loads(pickle.dumps(task)) == task
    search = plan.search_task(1, 7, plan.store_path)
    assert (search.seed, search.examples, search.settings) == (plan.seed + 1, 7, settings)
    assert Path(search.store).is_absolute() and Path(search.database).is_absolute()
    assert pickle.loads(pickle.dumps(search)) == search
    result = SearchResult(counterexamples=(task.error("x"),), notes=("n",))
    assert pickle.loads(pickle.dumps(result)) == result


def test_statistical_tasks_skip_what_is_stored_and_compare_the_first_examples(tmp_path):
    plan = _plan(tmp_path)  # quick campaign: 8 examples, the first 2 with both controllers
    tasks = statistical_tasks(plan, set())
    assert [(t.index, t.controller) for t in tasks][:5] == [
        (0, "lbsc"), (0, "cbf-clf-qp"), (1, "lbsc"), (1, "cbf-clf-qp"), (2, "lbsc"),
    ]  # fmt: skip
    assert len(tasks) == plan.examples + 2 and len({t.key for t in tasks}) == len(tasks)
    rest = statistical_tasks(plan, {tasks[0].key, tasks[3].key})
    assert rest == [t for t in tasks if t.key not in (tasks[0].key, tasks[3].key)]
    alone = statistical_tasks(dataclasses.replace(plan, compare=False), set())
    assert [t.controller for t in alone] == ["lbsc"] * plan.examples


def test_a_task_that_died_is_an_error_outcome_of_that_task():
    task = EvaluationTask(key="k", index=2, controller="lbsc", scenario={"name": "s"}, catalogue={})
    outcome = as_outcome(task, WorkerDied("gone"))
    assert (outcome.status, outcome.error) == ("error", "WorkerDied: gone")
    assert (outcome.key, outcome.name, outcome.index, outcome.scenario) == (
        "k",
        "s",
        2,
        {"name": "s"},
    )
    assert as_outcome(task, outcome) is outcome
