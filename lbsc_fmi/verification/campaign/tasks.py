"""What crosses the process boundary between a campaign and its workers.

Tasks and search results are frozen, picklable values holding plain data (the scenario and
the catalogue as dicts): a spawned worker process or a Dask worker rebuilds what it needs from
them and shares no object with the campaign. Two shortcuts keep that rebuilding to once: an
evaluation task also carries the scenario object the campaign already validated (``built``,
a small frozen value: validated once per scenario, not again in the worker), and the id of
its catalogue (``catalogue_id``), so a worker builds each catalogue once, not once per task.
A task's ``key`` is the identity of its result in the store (:func:`scenario_key`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.files import scenario_to_dict
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome, ScenarioStatus

__all__ = [
    "Evaluated",
    "EvaluationTask",
    "SearchResult",
    "SearchTask",
    "catalogue_id",
    "data_key",
    "scenario_key",
]


def scenario_key(scenario: ScenarioBase, controller: str) -> str:
    """Content hash of the scenario data and the controller: the identity of a result."""
    return data_key(scenario_to_dict(scenario), controller)


def data_key(data: dict[str, Any], controller: str) -> str:
    """:func:`scenario_key` of a scenario already turned into data (``scenario_to_dict``):
    a campaign dumps each scenario once, whatever the number of controllers and keys."""
    canonical = json.dumps({"controller": controller, "scenario": data}, sort_keys=True)
    return hashlib.sha256(canonical.encode()).hexdigest()[:20]


def catalogue_id(catalogue: dict[str, Any]) -> str:
    """Content hash of a catalogue's data: what a worker caches the built catalogue under."""
    return hashlib.sha256(json.dumps(catalogue, sort_keys=True).encode()).hexdigest()[:20]


@dataclass(frozen=True)
class EvaluationTask:
    """One scenario to evaluate with one controller (:func:`.evaluate.evaluate_task`)."""

    key: str  # scenario_key of the scenario and controller
    index: int | None  # position in a statistical campaign (or in the comparison)
    controller: str
    scenario: dict[str, Any]  # scenario_to_dict
    catalogue: dict[str, Any]  # Catalogue.to_dict
    settings: RunSettings = field(default_factory=RunSettings)  # how the episode runs
    trace: bool = False  # return the columns the report may draw (evaluate_task_traced)
    catalogue_id: str = ""  # catalogue_id(catalogue), "" when not known: built every time
    built: Any = field(default=None, compare=False)  # the validated scenario object, or None

    def error(self, reason: str) -> ScenarioOutcome:
        """The outcome of this task when it could not be evaluated at all."""
        return ScenarioOutcome(
            key=self.key,
            name=str(self.scenario.get("name", "?")),
            controller=self.controller,
            status=ScenarioStatus.ERROR,
            scenario=self.scenario,
            margins={},
            verdicts={},
            error=reason,
            index=self.index,
        )


@dataclass(frozen=True)
class Evaluated:
    """What :func:`.evaluate.evaluate_task_traced` returns: the outcome, and the columns a
    report may draw of its run (:func:`.kept.trace_arrays`; None when there was no run)."""

    outcome: ScenarioOutcome
    trace: dict[str, Any] | None = None  # column name -> float64 array


@dataclass(frozen=True)
class SearchTask:
    """One of the K hypothesis searches of a search campaign (:func:`.search.search_task`)."""

    index: int
    controller: str
    space: dict[str, Any]  # dump of the problem's scenario space
    base: dict[str, Any]  # scenario_to_dict of the base scenario
    catalogue: dict[str, Any]  # Catalogue.to_dict
    examples: int  # this search's share of the campaign's examples
    seed: int
    database: str  # hypothesis example database directory (absolute)
    store: str  # the campaign's result store (absolute), opened by the worker
    settings: RunSettings = field(default_factory=RunSettings)
    max_episodes: int = 0  # this search's share of the episode budget (0: none)


@dataclass(frozen=True)
class SearchResult:
    """What one search found: a minimal counterexample per violated requirement, and notes."""

    counterexamples: tuple[ScenarioOutcome, ...] = ()
    notes: tuple[str, ...] = ()
