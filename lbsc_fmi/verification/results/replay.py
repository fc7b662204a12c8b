"""Replay files: a failing scenario written as a scenario file with a ``[replay]`` table (the
controller, the requirements it failed, its key, the margins the campaign found, the core and
the numerics platform it ran on and, for a campaign not run by the native master, its
engine), read back by ``lbsc-fmi replay``, which says whether the violation reproduces and how
far each margin moved (README, "Reproducibility")."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.core import CORES
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.files import read_scenario_data
from lbsc_fmi.settings import ENGINE_NAMES
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome, ScenarioVerdict

__all__ = ["REPLAY_SCHEMA", "Replay", "load_replay", "replay_engine", "with_replay"]

REPLAY_SCHEMA = "lbsc-fmi/replay/1"


@dataclass(frozen=True)
class Replay:
    """A replay file, read: its problem and scenario, the controller, the requirements it
    failed, and what the campaign that wrote it ran and found (older files: empty)."""

    binding: ProblemBinding
    scenario: ScenarioBase
    controller: str
    failing: tuple[str, ...]
    engine: str = "native"
    core: str | None = None  # None: not recorded (the default core)
    margins: dict[str, float] = field(default_factory=dict)  # requirement id -> margin found
    platform: dict[str, Any] = field(default_factory=dict)  # provenance.numerics_platform()


def with_replay(
    outcome: ScenarioOutcome,
    out: Path,
    problem: str,
    engine: str = "native",
    core: str | None = None,
    platform: dict[str, Any] | None = None,
) -> ScenarioOutcome:
    """Write ``outcome``'s replay file under ``out/counterexamples`` (``engine``: what ran the
    campaign's episodes, ``core`` the controller's per-step core, ``platform`` the numerics
    platform they ran on); the outcome with its path (relative to ``out``) and the command
    that replays it."""
    failing = [rid for rid, v in outcome.verdicts.items() if v == ScenarioVerdict.FAIL]
    path = out / "counterexamples" / f"{outcome.controller}-{outcome.key}.toml"
    data = {
        "replay": {
            "schema": REPLAY_SCHEMA,
            "problem": problem,
            "controller": outcome.controller,
            "failing": failing,
            "key": outcome.key,
            **({"engine": engine} if engine != "native" else {}),
            **({"core": core} if core is not None else {}),
            "margins": {k: m for k, m in outcome.margins.items() if m is not None},
            **({"platform": _toml_ready(platform)} if platform else {}),
        }
    }
    data.update(outcome.scenario)
    atomic_write_text(path, tomli_w.dumps(data))
    relative = path.relative_to(out).as_posix()
    return dataclasses.replace(
        outcome, replay_file=relative, replay_command=f"lbsc-fmi replay {path.as_posix()}"
    )


def _toml_ready(value: Any) -> Any:
    """``value`` without the None TOML cannot hold (dict entries and list items dropped)."""
    if isinstance(value, dict):
        return {str(k): _toml_ready(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [_toml_ready(v) for v in value if v is not None]
    return value


def load_replay(path: str | Path, problem: str | ProblemBinding | None = None) -> Replay:
    """A replay file: its problem (the file's, unless ``problem`` is given), the scenario, the
    controller, the requirements it failed and what the campaign found."""
    path = Path(path)
    data = read_scenario_data(path)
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
    binding = load_problem(problem if problem is not None else replay.get("problem"))
    scenario = binding.scenario_from_dict(data, source=str(path))
    margins = replay.get("margins", {})
    if not isinstance(margins, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in margins.values()
    ):
        raise ConfigError(f"{path}: replay.margins must map requirement ids to numbers")
    core = replay.get("core")
    if core is not None and core not in CORES:
        raise ConfigError(f"{path}: replay.core {core!r} is not one of {', '.join(CORES)}")
    platform = replay.get("platform", {})
    return Replay(
        binding=binding,
        scenario=scenario,
        controller=controller,
        failing=tuple(replay.get("failing", [])),
        engine=replay_engine(path),
        core=core,
        margins={str(k): float(v) for k, v in margins.items()},
        platform=platform if isinstance(platform, dict) else {},
    )


def replay_engine(path: str | Path) -> str:
    """What ran the episodes of the campaign that wrote the replay file at ``path`` (files
    without ``replay.engine``: the native master)."""
    replay = read_scenario_data(Path(path)).get("replay")
    engine = replay.get("engine", "native") if isinstance(replay, dict) else "native"
    if engine not in ENGINE_NAMES:
        raise ConfigError(
            f"{path}: replay.engine {engine!r} is not one of {', '.join(ENGINE_NAMES)}"
        )
    return str(engine)
