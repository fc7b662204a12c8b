"""The plan of one campaign run: the options, the campaign file, its base scenario and the
catalogue, resolved once (defaults applied, overrides merged) into one frozen value that
every stage of the campaign reads.

How each episode is run (the problem, FMI version, engine, core) is one
:class:`~lbsc_fmi.settings.RunSettings`, carried whole from the options to every task and on
to ``run_episode``: a new setting of the runs is a field there, and nothing in between
changes. A new setting of the campaign itself is a field of :class:`CampaignPlan` and its
value in :func:`resolve_plan`.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.files import scenario_to_dict
from lbsc_fmi.schema import dump
from lbsc_fmi.settings import Engine, RunSettings
from lbsc_fmi.verification.campaign.options import CampaignOptions, Mode, load_campaign
from lbsc_fmi.verification.campaign.tasks import EvaluationTask, SearchTask, catalogue_id, data_key
from lbsc_fmi.verification.requirements.catalogue import Catalogue, load_catalogue
from lbsc_fmi.verification.results.kept import KEPT_DIR

__all__ = [
    "DEFAULT_DATABASE",
    "EPISODES_PER_EXAMPLE",
    "CampaignPlan",
    "engine_available",
    "resolve_plan",
]

DEFAULT_DATABASE = Path(".lbsc-fmi") / "hypothesis"  # relative to the working directory
#: A search's default episode budget per example (``--max-episodes``): generation, the
#: database's replays, targeting and shrinking together; without a budget a 40-example
#: search of lbsc ran 1720 episodes (issue 17), most of them shrinking.
EPISODES_PER_EXAMPLE = 20


@dataclass(frozen=True, kw_only=True)
class CampaignPlan:
    """Everything one campaign run needs, resolved (see :func:`resolve_plan`)."""

    mode: Mode
    controller: str
    out: Path
    name: str  # the campaign file's name
    binding: ProblemBinding
    base: Any
    space: Any  # the problem's scenario space, with the options' episode duration
    catalogue: Catalogue
    seed: int
    examples: int
    compare: bool
    compare_controllers: tuple[str, ...]
    compare_examples: int  # statistical mode: the first examples every controller runs
    workers: int
    scheduler: str | None = None
    database: Path = DEFAULT_DATABASE  # this controller's example database (search mode)
    fresh: bool = False
    progress: bool | None = None  # None: only on a terminal
    settings: RunSettings  # every episode's (problem, FMI version, engine, core resolved)
    max_episodes: int = 0  # search mode: the episode budget of all searches together

    @property
    def problem(self) -> str:
        """How workers find the problem again (a name or a file path)."""
        return self.settings.problem

    @property
    def engine(self) -> str:
        """What runs the episodes (``native`` or an engine's name)."""
        return self.settings.engine.name

    @property
    def emulation(self) -> str | None:
        """With the native master, the engine it emulates."""
        return self.settings.emulation.name if self.settings.emulation else None

    @property
    def core(self) -> str:
        return str(self.settings.core)

    @property
    def fmi_version(self) -> int:
        return self.settings.fmi_version

    @property
    def coupling(self) -> str:
        """The master's coupling, the base scenario's (every drawn scenario has it too)."""
        return str(self.base.coupling)

    @property
    def store_path(self) -> Path:
        return self.out / "results.sqlite"

    @property
    def kept_dir(self) -> Path:
        """Where the trajectories the report may draw are kept (:mod:`.kept`)."""
        return self.out / KEPT_DIR

    @functools.cached_property
    def _catalogue_data(self) -> tuple[dict[str, Any], str]:
        """The catalogue as data and its id, made once for all the plan's tasks."""
        data = self.catalogue.to_dict()
        return data, catalogue_id(data)

    def _settings_key(self) -> dict[str, str]:
        """The engine, its emulation and the core, each only when not the default (native,
        none, reference): the ids of campaigns from before each existed (and their
        resumable stores) stay what they were."""
        return {
            **({"engine": self.engine} if self.engine != "native" else {}),
            **({"emulation": self.emulation} if self.emulation else {}),
            **({"core": self.core} if self.core != "reference" else {}),
        }

    def identity(self) -> dict[str, Any]:
        """What stored results depend on: a store written under another identity is refused.
        (A new key here changes every campaign id, so earlier stores no longer resume.)"""
        return {
            "problem": self.binding.name,
            "mode": self.mode,
            "controller": self.controller,
            "seed": self.seed,
            "examples": self.examples,
            "space": dump(self.space),
            "base": scenario_to_dict(self.base),
            "catalogue": self.catalogue.to_dict(),
            "compare": self.compare,
            "fmi_version": self.fmi_version,
            **self._settings_key(),
        }

    def campaign_id(self) -> str:
        canonical = json.dumps(self.identity(), sort_keys=True)
        return hashlib.sha256(canonical.encode()).hexdigest()[:16]

    def description(self) -> dict[str, Any]:
        """The identity in brief, for the message when a store belongs to another campaign."""
        return {
            "problem": self.binding.name,
            "mode": self.mode,
            "controller": self.controller,
            "seed": self.seed,
            "examples": self.examples,
            **self._settings_key(),
        }

    def others(self) -> list[str]:
        """The controllers compared with this one (none when not comparing)."""
        if not self.compare:
            return []
        return [c for c in self.compare_controllers if c != self.controller]

    def evaluation_task(
        self,
        scenario: ScenarioBase,
        controller: str,
        index: int | None,
        data: dict[str, Any] | None = None,
    ) -> EvaluationTask:
        """The task of ``scenario`` (validated: it travels as the object too, so the worker
        does not validate it again) with ``controller``; the controller under verification's
        tasks return the columns the report may draw (:mod:`.kept`). ``data``: the
        scenario's ``scenario_to_dict`` when the caller has it (dumped once per scenario)."""
        catalogue, catalogue_key = self._catalogue_data
        data = scenario_to_dict(scenario) if data is None else data
        return EvaluationTask(
            key=data_key(data, controller),
            index=index,
            controller=controller,
            scenario=data,
            catalogue=catalogue,
            settings=self.settings,
            trace=controller == self.controller,
            catalogue_id=catalogue_key,
            built=scenario,
        )

    def search_task(
        self, index: int, examples: int, store: Path, max_episodes: int = 0
    ) -> SearchTask:
        """Search ``index`` (seed: the campaign's seed + index) over ``examples`` examples,
        running at most ``max_episodes`` episodes (0: no budget)."""
        return SearchTask(
            index=index,
            controller=self.controller,
            space=dump(self.space),
            base=scenario_to_dict(self.base),
            catalogue=self.catalogue.to_dict(),
            examples=examples,
            seed=self.seed + index,
            database=str(self.database.resolve()),
            store=str(store.resolve()),
            settings=self.settings,
            max_episodes=max_episodes,
        )


def resolve_plan(options: CampaignOptions) -> CampaignPlan:
    """Check ``options``, load the campaign file, its base scenario and the catalogue, and
    merge the options' overrides; ConfigError names every invalid option."""
    problems = options.problems()
    if problems:
        raise ConfigError("; ".join(problems))
    binding = load_problem(options.settings.problem)
    settings = dataclasses.replace(options.settings, problem=binding.ref or binding.name)
    settings = settings.resolved()
    definition, space, base = load_campaign(options.campaign, binding)
    catalogue = load_catalogue(options.catalogue, binding)
    if options.duration is not None:
        space = dataclasses.replace(space, duration=options.duration)
    if settings.engine.exported:
        engine_available(settings.engine)
    if options.coupling is not None:
        base = base.replace(coupling=options.coupling)
    base = settings.for_scenario(base)  # an engine's campaign is Jacobi, every drawn scenario too
    examples = options.examples or definition.examples
    return CampaignPlan(
        mode=options.mode,
        controller=options.controller,
        out=Path(options.out),
        name=definition.name,
        binding=binding,
        base=base,
        space=space,
        catalogue=catalogue,
        seed=definition.seed if options.seed is None else options.seed,
        examples=examples,
        max_episodes=options.max_episodes or EPISODES_PER_EXAMPLE * examples,
        compare=options.compare,
        compare_controllers=definition.compare_controllers,
        compare_examples=definition.compare_examples,
        workers=options.workers,
        scheduler=options.scheduler,
        database=(options.database or DEFAULT_DATABASE) / options.controller,
        fresh=options.fresh,
        progress=options.progress,
        settings=settings,
    )


def engine_available(engine: Engine) -> None:
    """Raise ConfigError when a package ``engine``'s runs need does not import: checked once
    here, not found missing by every scenario's run."""
    for module, package in engine.modules:
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise ConfigError(
                f"engine: {engine.name} needs the package {package}, which does not import "
                f"({exc}); install it: pip install {package} (or pip install 'lbsc-fmi[export]')"
            ) from None
