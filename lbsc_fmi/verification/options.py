"""What a campaign is asked to do: the campaign file (:class:`CampaignDefinition`) and the
options of one run (:class:`CampaignOptions`, from the command line or a caller)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.core import CORES
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import COUPLINGS, coupling_problem
from lbsc_fmi.schema import load, read_toml, spec

if TYPE_CHECKING:  # the command line's parser reads CAMPAIGN_ENGINES: no bindings loaded
    from lbsc_fmi.binding.model import ProblemBinding

__all__ = [
    "CAMPAIGN_ENGINES",
    "SCHEMA",
    "CampaignDefinition",
    "CampaignOptions",
    "Mode",
    "load_campaign",
]

SCHEMA = "lbsc-fmi/campaign/1"
Mode = Literal["search", "statistical"]
#: What runs a campaign's episodes: lbsc-fmi's own master, or the exported loop (plant,
#: controller and scenario source FMUs as one SSP archive) in libcosim or FMPy's SSP runner
#: (:func:`lbsc_fmi.master.engines.run_in_engine`).
CAMPAIGN_ENGINES: tuple[str, ...] = ("native", "libcosim", "fmpy-ssp")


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
    fmi_version: int = 2
    problem: str | None = None  # a problem name or file (default: the paper's)
    coupling: str | None = None  # override the base scenario's (and so every drawn one's)
    engine: str = "native"  # one of CAMPAIGN_ENGINES; an engine's campaign is Jacobi
    core: str | None = None  # the controllers' per-step core (control.core.CORES; None:
    # compiled when built, else reference)
    max_episodes: int | None = None  # search mode: episode budget (None: 20 per example)
    engine_emulation: str | None = None  # the native master reproducing this engine's runs

    def problems(self) -> list[str]:
        out = []
        if self.coupling is not None and (wrong := coupling_problem(self.coupling)):
            out.append(wrong)
        out.extend(self._engine_problems())
        if self.controller not in CONTROLLERS:
            out.append(f"controller: {self.controller!r} is not one of {', '.join(CONTROLLERS)}")
        if self.core is not None and self.core not in CORES:
            out.append(f"core: {self.core!r} is not one of {', '.join(CORES)}")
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

    def _engine_problems(self) -> list[str]:
        if self.engine not in CAMPAIGN_ENGINES:
            return [f"engine: {self.engine!r} is not one of {', '.join(CAMPAIGN_ENGINES)}"]
        emulated = self.engine_emulation
        if emulated is not None:
            if emulated not in CAMPAIGN_ENGINES[1:]:
                return [
                    f"engine_emulation: {emulated!r} is not one of "
                    f"{', '.join(CAMPAIGN_ENGINES[1:])}"
                ]
            if self.engine != "native":
                return [f"engine_emulation: cannot be used with engine {self.engine!r}"]
            if self.coupling in COUPLINGS and self.coupling != "jacobi":
                return [
                    f"coupling: {self.coupling!r} cannot be used with engine emulation "
                    f"{emulated!r} (Jacobi)"
                ]
            return []
        if self.engine == "native":
            return []
        out = []
        if self.coupling in COUPLINGS and self.coupling != "jacobi":
            out.append(
                f"coupling: {self.coupling!r} cannot be used with engine {self.engine!r}: "
                "the engine steps all FMUs in parallel (Jacobi); use coupling 'jacobi' or "
                "leave it out"
            )
        if self.fmi_version != 2:
            out.append(
                f"fmi_version: {self.fmi_version} cannot be used with engine {self.engine!r}: "
                "the exported loop is FMI 2.0 (libcosim and FMPy's SSP runner read FMI 2.0 "
                "only)"
            )
        return out
