"""What a campaign is asked to do: the campaign file (:class:`CampaignDefinition`) and the
options of one run (:class:`CampaignOptions`, from the command line or a caller)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import coupling_problem
from lbsc_fmi.schema import load, read_toml, spec
from lbsc_fmi.settings import RunSettings

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding

__all__ = [
    "SCHEMA",
    "CampaignDefinition",
    "CampaignOptions",
    "Mode",
    "load_campaign",
]

SCHEMA = "lbsc-fmi/campaign/1"
Mode = Literal["search", "statistical"]


@dataclass(frozen=True)
class CampaignDefinition:
    """A campaign file (``verification/<problem>/campaigns/*.toml``); its ``[space]`` table is the
    problem's scenario space (loaded separately, by the problem's generator type)."""

    name: str
    base: str | None = None  # the base scenario, relative to the campaign file (default:
    # the problem's built-in scenario)
    problem: str | None = None  # the problem the campaign is for (checked)
    seed: int = spec(0, ge=0)
    examples: int = spec(200, ge=1)
    compare_controllers: tuple[str, ...] = CONTROLLERS
    compare_examples: int = spec(20, ge=0)

    def problems(self) -> list[str]:
        unknown = [c for c in self.compare_controllers if c not in CONTROLLERS]
        return (
            [f"compare_controllers: unknown controller(s) {unknown}; known: {list(CONTROLLERS)}"]
            if unknown
            else []
        )


def load_campaign(
    path: str | Path | None, binding: ProblemBinding
) -> tuple[CampaignDefinition, Any, Any]:
    """The campaign file at ``path`` (default: the problem's campaign), its scenario space and
    its base scenario."""
    path = Path(path) if path is not None else binding.campaign
    data = read_toml(path, "campaign file")
    if data.pop("schema", None) != SCHEMA:
        raise ConfigError(f"{path}: not a campaign file (expected schema = {SCHEMA!r})")
    space_data = data.pop("space", {})
    try:
        definition = load(CampaignDefinition, data)
        space: Any = load(binding.generator.space_type, space_data, "space")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    found = binding.space_problems(space)
    if found:
        raise ConfigError(f"{path}: " + "; ".join(found))
    if definition.problem is not None and definition.problem != binding.name:
        raise ConfigError(
            f"{path}: problem: the campaign is for {definition.problem!r}, not {binding.name!r}"
        )
    if definition.base is None:
        return definition, space, binding.load_scenario(binding.default_scenario)
    base = (path.parent / definition.base).resolve()
    if not base.is_file():
        what = "is not a file" if base.exists() else "does not exist"
        raise ConfigError(
            f"{path}: base: the base scenario {base} {what} "
            f"(base = {definition.base!r} is relative to the campaign file)"
        )
    return definition, space, binding.load_scenario(base)


@dataclass(frozen=True)
class CampaignOptions:
    controller: str
    out: Path
    mode: Mode = "statistical"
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
    settings: RunSettings = field(default_factory=RunSettings)  # every run's problem, engine, ...
    coupling: str | None = None  # override the base scenario's (and so every drawn one's)
    max_episodes: int | None = None  # search mode: episode budget (None: 20 per example)

    def problems(self) -> list[str]:
        out = []
        wrong = coupling_problem(self.coupling) if self.coupling is not None else None
        wrong = wrong or self.settings.coupling_problem(self.coupling)
        if wrong:
            out.append(wrong)
        out.extend(self.settings.problems())
        if self.controller not in CONTROLLERS:
            out.append(f"controller: {self.controller!r} is not one of {', '.join(CONTROLLERS)}")
        if self.mode not in ("search", "statistical"):
            out.append(f"mode: {self.mode!r} is not 'search' or 'statistical'")
        if self.examples is not None and self.examples < 1:
            out.append(f"examples: must be >= 1, got {self.examples}")
        if self.max_episodes is not None and self.max_episodes < 1:
            out.append(f"max_episodes: must be >= 1, got {self.max_episodes}")
        if self.workers < 1:
            out.append(f"workers: must be >= 1, got {self.workers}")
        if self.duration is not None and not (self.duration > 0 and math.isfinite(self.duration)):
            out.append(f"duration: must be a positive number of seconds, got {self.duration}")
        return out
