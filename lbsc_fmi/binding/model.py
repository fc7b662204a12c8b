"""The problem binding: one object that tells the rest of lbsc-fmi everything about a problem.

A binding names the plant FMU (built in, or a user's ``.fmu`` files), the FMU variables that
are the controller's measurements, the controlled inputs, the exogenous inputs and the
parameters a scenario sets; it builds, for a scenario, the FMU start values, the exogenous
inputs per step and the :class:`~lbsc_fmi.control.problem.ControlProblem` (nominal f and g,
barriers, CLF, learned channels); it says which signals the report plots and which
envelope checks its catalogue may use. The master, the sensor model, the monitors, the
envelope, the campaign generator and the reports take this object and nothing else.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Generic, Literal, Protocol, TypeVar

from lbsc_fmi.binding.reference import reference_problems
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.files import read_scenario_data, scenario_from_dict
from lbsc_fmi.scenario.generic import (
    GenericScenario,
    GenericSpace,
    Setting,
    generic_scenario_problems,
    generic_space_problems,
    with_defaults,
)
from lbsc_fmi.scenario.signals import ExogenousInputs

if TYPE_CHECKING:
    from lbsc_fmi.binding.analysis import AnalysisSection
    from lbsc_fmi.control.problem import ControlProblem

__all__ = [
    "BuiltinFmu",
    "CheckKind",
    "ControlInput",
    "FmuFiles",
    "FmuSource",
    "Measurement",
    "ProblemBinding",
    "ScenarioGenerator",
    "Setting",
    "Trace",
    "Variable",
]

#: ``angle``: wrapped to [-pi, pi) after its noise, as a compass reports a heading
NoiseKind = Literal["position", "velocity", "acceleration", "angle"]

#: A problem's scenario type (the binding is generic over it).
S = TypeVar("S", bound=ScenarioBase)


@dataclass(frozen=True)
class Variable:
    """An FMU variable the binding uses; ``unit``, when given, must match the FMU's."""

    name: str
    unit: str | None = None
    description: str = ""


@dataclass(frozen=True)
class Measurement(Variable):
    """An FMU output the controller measures. ``noise``: which sensor noise level of a
    scenario applies to it (none: exact); ``remote``: received over a link (V2V, radar), so
    dropout and delay faults apply."""

    noise: NoiseKind | None = None
    remote: bool = False


@dataclass(frozen=True)
class ControlInput(Variable):
    """An FMU input the controller sets."""


@dataclass(frozen=True)
class Trace(Generic[S]):
    """A recorded signal the reports plot, with the horizontal lines drawn with it."""

    column: str
    label: str
    unit: str
    lines: Callable[[S], Mapping[str, float]] = lambda scenario: {}


@dataclass(frozen=True)
class BuiltinFmu:
    """A plant FMU built by lbsc-fmi from the C sources in ``fmus/<model>/``."""

    model: str

    def path(self, fmi_version: int) -> Path:
        from lbsc_fmi.plant.build import fmu_path

        return fmu_path(fmi_version, model=self.model)

    def describe(self) -> str:
        return f"built-in {self.model} (FMI 2.0 and 3.0, built from fmus/{self.model})"


@dataclass(frozen=True)
class FmuFiles:
    """A user's plant FMU files, by FMI version."""

    paths: Mapping[int, Path]

    def path(self, fmi_version: int) -> Path:
        if fmi_version not in self.paths:
            have = ", ".join(f"FMI {v}" for v in sorted(self.paths)) or "none"
            raise ConfigError(f"fmi_version: this problem has no FMI {fmi_version} FMU ({have})")
        path = Path(self.paths[fmi_version])
        if not path.is_file():
            raise ConfigError(f"fmu: {path} does not exist")
        return path

    def describe(self) -> str:
        return ", ".join(f"FMI {v}: {p}" for v, p in sorted(self.paths.items()))


FmuSource = BuiltinFmu | FmuFiles


@dataclass(frozen=True)
class CheckKind:
    """An envelope check a catalogue's assumptions may name: its parameters (a dataclass
    loaded from the assumption's other keys) and ``check(params, context) -> what is
    violated, or None``."""

    name: str
    params: type
    check: Callable[[Any, Any], str | None]
    doc: str = ""


class ScenarioGenerator(Protocol):
    """Random scenarios of a problem: a ``[space]`` table type and a draw function."""

    @property
    def space_type(self) -> type: ...

    def draw(self, draw: Any, space: Any, base: Any, name: str) -> Any: ...


@dataclass(frozen=True)
class ProblemBinding(Generic[S]):
    """A problem for lbsc-fmi (module docstring); ``S`` its scenario type."""

    name: str
    title: str
    fmu: FmuSource
    measurements: tuple[Measurement, ...]
    inputs: tuple[ControlInput, ...]
    exogenous: tuple[Variable, ...]
    scenario_type: type[S]
    control_problem: Callable[[S], ControlProblem]
    start_values: Callable[[S], dict[str, float]]
    exogenous_inputs: Callable[[S], ExogenousInputs]
    # each barrier's quantity with its bounds: a measurement, or ``true_<barrier>`` (the
    # barrier's h on the true state, derived from the record)
    safety_traces: tuple[Trace[S], ...]
    default_scenario: Path
    catalogue: Path
    campaign: Path
    generator: ScenarioGenerator
    # a set-point, if the problem has one: the tracked signal (a measurement) and what it
    # should be; both or neither. Without them no tracking MAE, tracked plot or claims on it
    tracked: Trace[S] | None = None
    reference: Callable[[S], float] | None = None
    parameters: tuple[Variable, ...] = ()  # FMU parameters a scenario sets
    # FMU variables a scenario may give start values for as the initial state (outputs,
    # locals or states with initial exact or approx; they may also be measurements)
    initial_state: tuple[Variable, ...] = ()
    settings: tuple[Setting, ...] = ()
    checks: tuple[CheckKind, ...] = ()
    scenario_problems: Callable[[S], list[str]] = lambda scenario: []
    description: str = ""
    # reports: the scenario's own signals, figure titles by column, labels of the learned
    # channels, and the claims a reproduction report checks (summaries, runs) -> rows
    context_traces: tuple[Trace[S], ...] = ()
    figure_titles: Mapping[str, str] = dataclasses.field(default_factory=dict)
    channel_labels: Mapping[str, str] = dataclasses.field(default_factory=dict)
    # the unit of each learned channel's model error (the GP plots' axis; none: unitless)
    channel_units: Mapping[str, str] = dataclasses.field(default_factory=dict)
    claims: Callable[[Any, Any], list[dict[str, Any]]] | None = None
    report_title: str = ""
    # the reproduction report's problem-specific analysis: (this binding, scenario) -> sections
    analysis: Callable[[ProblemBinding[S], S], Sequence[AnalysisSection]] | None = None
    ref: str = ""  # how load_problem finds it again (a name or a file path); set on load
    source: str = ""  # where it was defined, for messages

    # -- names -------------------------------------------------------------------------------

    @property
    def measurement_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.measurements)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(u.name for u in self.inputs)

    @property
    def exogenous_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.exogenous)

    def problems(self) -> list[str]:
        """What is wrong with the binding itself (before the FMU is looked at)."""
        out = []
        groups = {
            "measurements": self.measurement_names,
            "inputs": self.input_names,
            "exogenous": self.exogenous_names,
            "parameters": tuple(p.name for p in self.parameters),
        }
        seen: dict[str, str] = {}
        for group, names in groups.items():
            for name in names:
                if name in seen:
                    out.append(f"{group}: {name!r} is also in {seen[name]}")
                seen.setdefault(name, group)
        out += self._initial_state_problems(seen)
        if not self.inputs:
            out.append("inputs: a problem needs at least one controlled input")
        if (self.tracked is None) != (self.reference is None):
            given = "tracked" if self.tracked is not None else "reference"
            missing = "reference" if given == "tracked" else "tracked"
            out.append(
                f"tracked, reference: give both (the tracked signal and its set-point) or "
                f"neither; {given} is given without {missing}"
            )
        known = set(self.measurement_names)
        for trace in self.plotted_traces:
            derived = trace is not self.tracked and trace.column.startswith("true_")
            if trace.column not in known and not derived:
                out.append(f"plots: {trace.column!r} is neither a measurement nor true_<barrier>")
        return out

    def _initial_state_problems(self, seen: Mapping[str, str]) -> list[str]:
        """An initial-state variable may be a measurement, never an input or a parameter."""
        out, named = [], set()
        for name in (v.name for v in self.initial_state):
            if name in named:
                out.append(f"initial_state: {name!r} is named twice")
            elif seen.get(name, "measurements") != "measurements":
                out.append(f"initial_state: {name!r} is also in {seen[name]}")
            named.add(name)
        return out

    @property
    def plotted_traces(self) -> tuple[Trace[S], ...]:
        """The tracked signal (when the problem has a set-point), then each barrier's."""
        tracked = (self.tracked,) if self.tracked is not None else ()
        return (*tracked, *self.safety_traces)

    # -- scenarios ---------------------------------------------------------------------------

    def scenario_from_dict(self, data: dict[str, Any], source: str = "scenario") -> S:
        scenario = scenario_from_dict(data, self.scenario_type, source)
        if isinstance(scenario, GenericScenario):
            scenario = with_defaults(scenario, self.settings)  # type: ignore[assignment]
        found = self.validate_scenario(scenario)
        if found:
            raise ConfigError(f"{source}: " + "; ".join(found))
        return scenario

    def load_scenario(self, path: str | Path | None = None) -> S:
        """A scenario file of this problem (default: the problem's built-in scenario)."""
        path = Path(path) if path is not None else self.default_scenario
        return self.scenario_from_dict(read_scenario_data(path), source=str(path))

    def validate_scenario(self, scenario: S) -> list[str]:
        """What is wrong with ``scenario`` for this problem (empty: nothing)."""
        out = []
        if scenario.problem is not None and scenario.problem != self.name:
            out.append(f"problem: the scenario is for {scenario.problem!r}, not {self.name!r}")
        measured = set(self.measurement_names)
        for i, fault in enumerate(scenario.sensors.faults):
            if fault.signal is not None and fault.signal not in measured:
                out.append(f"sensors.faults[{i}].signal: {fault.signal!r} is not a measured output")
        if isinstance(scenario, GenericScenario):
            out += generic_scenario_problems(
                scenario,
                parameters={p.name for p in self.parameters},
                exogenous=self.exogenous_names,
                settings=self.settings,
                initial_state={v.name for v in self.initial_state},
            )
        out += self.scenario_problems(scenario)
        if scenario.reference_input is not None and scenario.reference_input.active and not out:
            out += self._reference_problems(scenario)
        return out

    def _reference_problems(self, scenario: S) -> list[str]:
        """What is wrong with the scenario's reference input for this problem."""
        assert scenario.reference_input is not None
        try:
            problem = self.control_problem(scenario)
        except Exception as exc:  # the problem's own message about the scenario
            return [f"reference_input: the control problem cannot be built: {exc}"]
        return reference_problems(
            scenario.reference_input,
            problem=problem,
            input_names=tuple(problem.input_names),
            measurement_names=self.measurement_names,
        )

    def space_problems(self, space: Any) -> list[str]:
        """What a campaign's ``[space]`` names that this problem does not have (a generic
        space: FMU parameters, settings, initial-state variables, exogenous inputs)."""
        if not isinstance(space, GenericSpace):
            return []
        return generic_space_problems(
            space,
            parameters={p.name for p in self.parameters},
            exogenous=self.exogenous_names,
            settings={s.name for s in self.settings},
            initial_state={v.name for v in self.initial_state},
        )

    def trace_lines(self, scenario: S) -> dict[str, dict[str, float]]:
        """Per plotted column, the horizontal lines drawn with it (bounds and references)."""
        problem = self.control_problem(scenario)
        lines = {t.column: dict(t.lines(scenario)) for t in self.plotted_traces}
        for j, name in enumerate(problem.input_names):
            lines[name] = {"min": float(problem.u_min[j]), "max": float(problem.u_max[j])}
        return lines

    def replace(self, **changes: Any) -> ProblemBinding[S]:
        return dataclasses.replace(self, **changes)
