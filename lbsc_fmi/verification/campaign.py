"""Verification campaigns: statistical (i.i.d. scenarios) and search (hypothesis-driven).

Every finished scenario is stored durably as it completes (:mod:`.store`); a restarted
campaign skips what is stored. The result is a :class:`CampaignReport` with a verdict per
requirement, counterexamples with replay files, worst cases traced for plots, a comparison
of the controllers on the same scenarios, and provenance.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import tomli_w

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi._resources import verification_dir
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.model import Scenario, load_scenario, scenario_from_dict, scenario_to_dict
from lbsc_fmi.schema import dump, load, read_toml, spec
from lbsc_fmi.verification.catalogue import Catalogue, load_catalogue
from lbsc_fmi.verification.evaluate import evaluate, evaluate_task, scenario_key
from lbsc_fmi.verification.executors import WorkerDied, make_executor
from lbsc_fmi.verification.progress import Progress
from lbsc_fmi.verification.provenance import provenance
from lbsc_fmi.verification.results import (
    CampaignReport,
    ControllerComparison,
    RequirementResult,
    ScenarioOutcome,
    TracedCase,
)
from lbsc_fmi.verification.search import search_task
from lbsc_fmi.verification.stats import clopper_pearson, verdict
from lbsc_fmi.verification.store import ResultStore, outcome_from_dict
from lbsc_fmi.verification.strategies import ScenarioSpace, sample_scenario

__all__ = [
    "CampaignDefinition",
    "CampaignOptions",
    "default_campaign_path",
    "load_campaign",
    "load_replay",
    "run_campaign",
    "trace",
]

SCHEMA = "lbsc-fmi/campaign/1"
REPLAY_SCHEMA = "lbsc-fmi/replay/1"
SAFETY_MONITORS = ("barrier_min", "barrier_max")
TRACE_COLUMNS = (
    "time", "headway", "v4", "u4", "V", "slack_safety", "slack_stability",
    "mu_car4", "sigma_car4", "error_car4", "mu_car3", "sigma_car3", "error_car3",
)  # fmt: skip
MAX_TRACED = 6


@dataclass(frozen=True)
class CampaignDefinition:
    """A campaign file (``verification/campaigns/*.toml``)."""

    name: str
    base: str = "../scenarios/paper.toml"  # relative to the campaign file
    seed: int = spec(0, ge=0)
    examples: int = spec(200, ge=1)
    compare_controllers: tuple[str, ...] = CONTROLLERS
    compare_examples: int = spec(20, ge=0)
    space: ScenarioSpace = dataclasses.field(default_factory=ScenarioSpace)

    def problems(self) -> list[str]:
        unknown = [c for c in self.compare_controllers if c not in CONTROLLERS]
        return (
            [f"compare_controllers: unknown controller(s) {unknown}; known: {list(CONTROLLERS)}"]
            if unknown
            else []
        )


def default_campaign_path() -> Path:
    return verification_dir() / "campaigns" / "default.toml"


def load_campaign(path: str | Path | None = None) -> tuple[CampaignDefinition, Scenario]:
    path = Path(path) if path is not None else default_campaign_path()
    data = read_toml(path, "campaign file")
    if data.pop("schema", None) != SCHEMA:
        raise ConfigError(f"{path}: not a campaign file (expected schema = {SCHEMA!r})")
    try:
        definition = load(CampaignDefinition, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return definition, load_scenario((path.parent / definition.base).resolve())


@dataclass(frozen=True)
class CampaignOptions:
    controller: str
    out: Path
    mode: Literal["search", "statistical"] = "statistical"
    examples: int | None = None
    workers: int = 2
    scheduler: str | None = None
    campaign: Path | None = None
    catalogue: Path | None = None
    seed: int | None = None
    duration: float | None = None  # override the space's episode length (quick runs)
    database: Path | None = None  # hypothesis example database (search mode)
    compare: bool = True
    fresh: bool = False
    progress: bool | None = None  # None: only on a terminal
    fmi_version: int = 2

    def problems(self) -> list[str]:
        out = []
        if self.controller not in CONTROLLERS:
            out.append(f"controller: {self.controller!r} is not one of {', '.join(CONTROLLERS)}")
        if self.mode not in ("search", "statistical"):
            out.append(f"mode: {self.mode!r} is not 'search' or 'statistical'")
        if self.examples is not None and self.examples < 1:
            out.append(f"examples: must be >= 1, got {self.examples}")
        if self.workers < 1:
            out.append(f"workers: must be >= 1, got {self.workers}")
        if self.duration is not None and not (self.duration > 0 and math.isfinite(self.duration)):
            out.append(f"duration: must be a positive number of seconds, got {self.duration}")
        return out


# -- running -------------------------------------------------------------------------------


def _campaign_id(parts: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:16]


def run_campaign(options: CampaignOptions) -> CampaignReport:
    problems = options.problems()
    if problems:
        raise ConfigError("; ".join(problems))
    definition, base = load_campaign(options.campaign)
    catalogue = load_catalogue(options.catalogue)
    space = definition.space
    if options.duration is not None:
        space = dataclasses.replace(space, duration=options.duration)
    seed = definition.seed if options.seed is None else options.seed
    examples = options.examples or definition.examples
    out = Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    identity = {
        "mode": options.mode,
        "controller": options.controller,
        "seed": seed,
        "examples": examples,
        "space": dump(space),
        "base": scenario_to_dict(base),
        "catalogue": catalogue.to_dict(),
        "compare": options.compare,
        "fmi_version": options.fmi_version,
    }
    store_path = out / "results.sqlite"
    if options.fresh:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{store_path}{suffix}").unlink(missing_ok=True)
    description = {k: identity[k] for k in ("mode", "controller", "seed", "examples")}
    store = ResultStore(store_path, _campaign_id(identity), description)
    executor = make_executor(options.workers, options.scheduler)
    notes: list[str] = []
    counterexamples: list[ScenarioOutcome] = []
    try:
        if options.mode == "statistical":
            tasks = _statistical_tasks(
                options, definition, space, base, catalogue, seed, examples, store
            )
            _run_and_store(executor, tasks, store, options, f"verify {options.controller}")
        else:
            counterexamples, notes = _search(
                options, executor, space, base, catalogue, seed, examples, store
            )
            if options.compare:
                tasks = _comparison_tasks(options, definition, store, catalogue)
                _run_and_store(executor, tasks, store, options, "compare controllers")
    finally:
        executor.close()
    outcomes = store.outcomes(options.controller)
    report = _build_report(
        options,
        definition,
        catalogue,
        base,
        outcomes,
        counterexamples,
        store,
        seed,
        examples,
        notes,
    )
    store.close()
    return report


def _task(
    scenario: Scenario, controller: str, catalogue: Catalogue, index: int | None, fmi_version: int
) -> dict[str, Any]:
    return {
        "key": scenario_key(scenario, controller),
        "index": index,
        "controller": controller,
        "scenario": scenario_to_dict(scenario),
        "catalogue": catalogue.to_dict(),
        "fmi_version": fmi_version,
    }


def _statistical_tasks(
    options: CampaignOptions,
    definition: CampaignDefinition,
    space: ScenarioSpace,
    base: Scenario,
    catalogue: Catalogue,
    seed: int,
    examples: int,
    store: ResultStore,
) -> list[dict[str, Any]]:
    done = store.keys()
    others = (
        [c for c in definition.compare_controllers if c != options.controller]
        if options.compare
        else []
    )
    tasks = []
    for i in range(examples):
        scenario = sample_scenario(space, base, seed, i)
        for controller in [options.controller] + (
            others if i < definition.compare_examples else []
        ):
            if scenario_key(scenario, controller) not in done:
                tasks.append(_task(scenario, controller, catalogue, i, options.fmi_version))
    return tasks


def _comparison_tasks(
    options: CampaignOptions,
    definition: CampaignDefinition,
    store: ResultStore,
    catalogue: Catalogue,
) -> list[dict[str, Any]]:
    """Search mode: the other controllers on the first examples the search evaluated."""
    done = store.keys()
    mine = [o for o in store.outcomes(options.controller) if o.status != "error"][
        : definition.compare_examples
    ]
    tasks = []
    for i, outcome in enumerate(mine):
        scenario = scenario_from_dict(outcome.scenario)
        for controller in definition.compare_controllers:
            if controller != options.controller and scenario_key(scenario, controller) not in done:
                tasks.append(_task(scenario, controller, catalogue, i, options.fmi_version))
    return tasks


def _run_and_store(
    executor: Any,
    tasks: list[dict[str, Any]],
    store: ResultStore,
    options: CampaignOptions,
    label: str,
) -> None:
    if not tasks:
        return
    progress = Progress(len(tasks), label, enabled=options.progress)
    try:
        for task, result in executor.imap(evaluate_task, tasks):
            outcome = _as_outcome(task, result)
            store.put(outcome)
            progress.update(outcome.status)
    finally:
        progress.close()


def _as_outcome(task: dict[str, Any], result: Any) -> ScenarioOutcome:
    if isinstance(result, dict) and "verdicts" in result:
        return outcome_from_dict(result)
    if isinstance(result, WorkerDied | Exception):
        reason = f"{type(result).__name__}: {result}"
    else:
        reason = str(result.get("error") if isinstance(result, dict) else result)
    return ScenarioOutcome(
        key=task["key"],
        name=str(task["scenario"].get("name", "?")),
        controller=task["controller"],
        status="error",
        scenario=task["scenario"],
        margins={},
        verdicts={},
        error=reason,
        index=task.get("index"),
    )


def _search(
    options: CampaignOptions,
    executor: Any,
    space: ScenarioSpace,
    base: Scenario,
    catalogue: Catalogue,
    seed: int,
    examples: int,
    store: ResultStore,
) -> tuple[list[ScenarioOutcome], list[str]]:
    """K independent hypothesis searches (one per worker), sharing the example database."""
    k = max(1, min(executor.workers, examples))
    database = options.database or Path(".lbsc-fmi") / "hypothesis"
    database = database / options.controller
    tasks = [
        {
            "index": j,
            "controller": options.controller,
            "space": dump(space),
            "base": scenario_to_dict(base),
            "catalogue": catalogue.to_dict(),
            "examples": examples // k + (1 if j < examples % k else 0),
            "seed": seed + j,
            "database": str(database.resolve()),
            "store": str(store.path.resolve()),
            "fmi_version": options.fmi_version,
        }
        for j in range(k)
    ]
    progress = Progress(
        k,
        f"search {options.controller} ({examples} examples, {k} searches)",
        enabled=options.progress,
    )
    found: list[ScenarioOutcome] = []
    notes: list[str] = []
    for task, result in executor.imap(search_task, tasks):
        if isinstance(result, Exception):
            notes.append(
                f"search {task['index']} ended with an error: {type(result).__name__}: {result}"
            )
            progress.update("error")
            continue
        notes.extend(result["notes"])
        found.extend(outcome_from_dict(c) for c in result["counterexamples"])
        progress.update("done")
    progress.close()
    return found, notes


# -- the report ----------------------------------------------------------------------------


def _requirement_results(
    catalogue: Catalogue, outcomes: list[ScenarioOutcome], mode: str
) -> tuple[RequirementResult, ...]:
    results = []
    errors = sum(o.status == "error" for o in outcomes)
    for req in catalogue.requirement:
        verdicts = [o.verdicts.get(req.id) for o in outcomes if o.status != "error"]
        judged = [
            o
            for o in outcomes
            if o.status != "error" and o.verdicts.get(req.id) in ("pass", "fail")
        ]
        n = len(judged)
        violations = sum(o.verdicts[req.id] == "fail" for o in judged)
        margins = [m for o in judged if (m := o.margins.get(req.id)) is not None]
        label, why = verdict(violations, n, req.target, catalogue.confidence, mode)
        lower, upper = clopper_pearson(violations, n, catalogue.confidence) if n else (None, None)
        extras = []
        if verdicts.count("outside"):
            extras.append(f"{verdicts.count('outside')} scenario(s) outside its envelope excluded")
        if errors:
            extras.append(f"{errors} scenario(s) ended in an error (listed below, not counted)")
        if req.remeasure:
            again = [
                o
                for o in judged
                if req.id in o.metrics.get("remeasured", {}).get("first_margins", {})
            ]
            if again:
                cleared = sum(o.verdicts[req.id] == "pass" for o in again)
                extras.append(
                    f"{len(again)} scenario(s) over budget in a first run were re-measured "
                    f"(least CPU time per step over up to {req.remeasure} re-runs); "
                    f"{cleared} of them were then within it"
                )
        results.append(
            RequirementResult(
                id=req.id,
                title=req.title,
                statement=req.statement,
                monitor=req.monitor,
                verdict=label,  # type: ignore[arg-type]
                n=n,
                violations=violations,
                confidence=catalogue.confidence,
                target=req.target,
                lower_bound=lower,
                upper_bound=upper,
                worst_margin=min(margins) if margins else None,
                margin_unit=req.unit,
                evidence=". ".join([why, *extras]) + ".",
                not_applicable=verdicts.count("n/a"),
                outside_envelope=verdicts.count("outside"),
                errors=errors,
            )
        )
    return tuple(results)


def _comparison(
    definition: CampaignDefinition,
    catalogue: Catalogue,
    store: ResultStore,
    options: CampaignOptions,
) -> tuple[ControllerComparison, ...]:
    """Each controller over the scenarios that every compared controller ran."""
    safety = [r.id for r in catalogue.requirement if r.monitor in SAFETY_MONITORS]
    by_controller: dict[str, dict[str, ScenarioOutcome]] = {}
    for controller in definition.compare_controllers:
        runs = {json.dumps(o.scenario, sort_keys=True): o for o in store.outcomes(controller)}
        if runs:
            by_controller[controller] = runs
    if len(by_controller) < 2:
        return ()
    common = set.intersection(*(set(runs) for runs in by_controller.values()))
    rows = []
    for controller, runs in by_controller.items():
        outcomes = [runs[k] for k in sorted(common)]
        judged = [
            o
            for o in outcomes
            if o.status != "error" and all(o.verdicts.get(r) in ("pass", "fail") for r in safety)
        ]
        violating = [o for o in judged if any(o.verdicts[r] == "fail" for r in safety)]
        depths = [-min(m for r in safety if (m := o.margins.get(r)) is not None) for o in violating]
        maes = [
            o.metrics["mae"]
            for o in outcomes
            if o.status != "error" and o.metrics.get("mae") is not None
        ]
        rows.append(
            ControllerComparison(
                controller=controller,
                scenarios=len(outcomes),
                failure_rate=len(violating) / len(judged) if judged else None,
                mean_violation=sum(depths) / len(depths) if depths else (0.0 if judged else None),
                mae=sum(maes) / len(maes) if maes else None,
                errors=sum(o.status == "error" for o in outcomes),
            )
        )
    return tuple(rows)


def _with_replay(outcome: ScenarioOutcome, out: Path, catalogue: Catalogue) -> ScenarioOutcome:
    failing = [rid for rid, v in outcome.verdicts.items() if v == "fail"]
    folder = out / "counterexamples"
    path = folder / f"{outcome.controller}-{outcome.key}.toml"
    data = {
        "replay": {
            "schema": REPLAY_SCHEMA,
            "controller": outcome.controller,
            "failing": failing,
            "key": outcome.key,
        }
    }
    data.update(outcome.scenario)
    atomic_write_text(path, tomli_w.dumps(data))
    relative = path.relative_to(out).as_posix()
    return dataclasses.replace(
        outcome, replay_file=relative, replay_command=f"lbsc-fmi replay {path.as_posix()}"
    )


def load_replay(path: str | Path) -> tuple[Scenario, str, list[str]]:
    """A replay file: the scenario, the controller and the requirements it failed."""
    path = Path(path)
    data = read_toml(path, "replay file")
    replay = data.pop("replay", None)
    if not isinstance(replay, dict) or replay.get("schema") != REPLAY_SCHEMA:
        raise ConfigError(
            f"{path}: not a replay file (no [replay] table with schema = {REPLAY_SCHEMA!r})"
        )
    controller = replay.get("controller")
    if controller not in CONTROLLERS:
        raise ConfigError(
            f"{path}: replay.controller {controller!r} is not one of {', '.join(CONTROLLERS)}"
        )
    return scenario_from_dict(data, source=str(path)), controller, list(replay.get("failing", []))


def trace(
    outcome: ScenarioOutcome, catalogue: Catalogue, reason: str, fmi_version: int = 2
) -> TracedCase:
    """Re-run a scenario (deterministic) to record the columns its plots need."""
    scenario = scenario_from_dict(outcome.scenario)
    _, result = evaluate(scenario, outcome.controller, catalogue, fmi_version=fmi_version)
    columns: dict[str, list[float]] = {}
    if result is not None:
        for name in TRACE_COLUMNS:
            if name in result.trajectory.index:
                columns[name] = result.trajectory[name].tolist()
    bounds = scenario.limits()
    return TracedCase(outcome=outcome, columns=columns, bounds=bounds, reason=reason)


def _worst(outcomes: Iterable[ScenarioOutcome], requirement_id: str) -> ScenarioOutcome | None:
    judged = [o for o in outcomes if o.verdicts.get(requirement_id) in ("pass", "fail")]
    return min(judged, key=lambda o: o.margins[requirement_id], default=None)  # type: ignore[arg-type, return-value]


def _build_report(
    options: CampaignOptions,
    definition: CampaignDefinition,
    catalogue: Catalogue,
    base: Scenario,
    outcomes: list[ScenarioOutcome],
    counterexamples: list[ScenarioOutcome],
    store: ResultStore,
    seed: int,
    examples: int,
    notes: list[str],
) -> CampaignReport:
    out = Path(options.out)
    failing = [o for o in outcomes if o.status == "failed"]
    replayed = {o.key: _with_replay(o, out, catalogue) for o in [*failing, *counterexamples]}
    outcomes = [replayed.get(o.key, o) for o in outcomes]
    traced: list[TracedCase] = []
    seen: set[str] = set()
    for o in counterexamples:
        if o.key not in seen and len(traced) < MAX_TRACED:
            violated = ", ".join(rid for rid, v in o.verdicts.items() if v == "fail")
            reason = f"counterexample (shrunk by hypothesis) of {violated}"
            traced.append(trace(replayed[o.key], catalogue, reason, options.fmi_version))
            seen.add(o.key)
    for req in catalogue.requirement:
        if req.monitor not in (*SAFETY_MONITORS, "clf_decay"):
            continue
        worst = _worst(outcomes, req.id)
        if worst is not None and worst.key not in seen and len(traced) < MAX_TRACED:
            kind = "counterexample" if worst.verdicts.get(req.id) == "fail" else "worst case"
            traced.append(
                trace(worst, catalogue, f"{kind}: smallest margin of {req.id}", options.fmi_version)
            )
            seen.add(worst.key)
    mode = options.mode
    title = f"lbsc-fmi verification of {options.controller} ({mode}, {len(outcomes)} scenarios)"
    prov = provenance(
        seeds={
            "campaign": seed,
            "searches": [seed + j for j in range(max(1, options.workers))]
            if mode == "search"
            else None,
        },
        extra={
            "campaign": definition.name,
            "examples": examples,
            "mode": mode,
            "workers": options.workers,
            "scheduler": options.scheduler,
            "episode_duration_s": options.duration or definition.space.duration,
            "catalogue_sha256": hashlib.sha256(
                json.dumps(catalogue.to_dict(), sort_keys=True).encode()
            ).hexdigest(),
        },
        fmi_version=options.fmi_version,
    )
    if mode == "statistical":
        notes.append(
            f"Scenarios are i.i.d. draws from the campaign's space (seed {seed}); each scenario is one "
            "Bernoulli trial per requirement, which the Clopper-Pearson bounds assume."
        )
    return CampaignReport(
        title=title,
        mode=mode,
        controller=options.controller,
        requirements=_requirement_results(catalogue, outcomes, mode),
        scenarios=tuple(outcomes),
        traced=tuple(traced),
        comparison=_comparison(definition, catalogue, store, options) if options.compare else (),
        provenance=prov,
        notes=tuple(notes),
    )


def outcome_dicts(report: CampaignReport) -> list[dict[str, Any]]:
    return [asdict(o) for o in report.scenarios]
