"""A scenario as plain data: plant truth, lead-car motion, road, sensors, controller design.

Everything the paper leaves unspecified is a named field here, and the paper scenario file
(``verification/scenarios/paper.toml``) states each value. Files are TOML; loading validates
every key (see :mod:`lbsc_fmi.schema`) and then the physics (a lead car beyond its input
bounds is refused, naming the segment).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tomli_w

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi._resources import verification_dir
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.plant.parameters import PlantParameters
from lbsc_fmi.schema import dump, load, read_toml, spec

__all__ = [
    "ControllerDesign",
    "Fault",
    "GpDesign",
    "GpasDesign",
    "GradeSegment",
    "LeadSegment",
    "NominalModel",
    "Phase",
    "Road",
    "SafetySpec",
    "Scenario",
    "Sensors",
    "load_scenario",
    "paper_scenario",
    "paper_scenario_path",
    "save_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
]

SCHEMA = "lbsc-fmi/scenario/1"


@dataclass(frozen=True)
class LeadSegment:
    """One piece of the lead car's velocity profile, active from ``start`` to the next segment.

    ``accelerate``/``brake``: velocity ramps at ``acceleration`` (a magnitude) to
    ``target_velocity`` and then holds it. ``cruise``: velocity holds. ``sine``:
    ``v(t) = v(start) + amplitude * (sin(omega t + phase) - sin(omega start + phase))``
    with absolute time t.
    """

    kind: Literal["accelerate", "brake", "cruise", "sine"]
    start: float = spec(unit="s", ge=0.0)
    target_velocity: float | None = spec(None, unit="m/s", ge=0.0)
    acceleration: float | None = spec(None, unit="m/s2", gt=0.0)
    amplitude: float | None = spec(None, unit="m/s")
    omega: float | None = spec(None, unit="rad/s", gt=0.0)
    phase: float | None = spec(None, unit="rad")

    def problems(self) -> list[str]:
        needs = {
            "accelerate": ("target_velocity", "acceleration"),
            "brake": ("target_velocity", "acceleration"),
            "cruise": (),
            "sine": ("amplitude", "omega", "phase"),
        }[self.kind]
        out = [
            f"{name} is required for kind {self.kind!r}"
            for name in needs
            if getattr(self, name) is None
        ]
        for f in dataclasses.fields(self):
            if f.name not in (*needs, "kind", "start") and getattr(self, f.name) is not None:
                out.append(f"{f.name} does not apply to kind {self.kind!r}")
        return out


@dataclass(frozen=True)
class GradeSegment:
    """``g*dtheta = offset + amplitude*sin(omega t + phase)`` for ``start <= t < end``."""

    start: float = spec(unit="s", ge=0.0)
    end: float = spec(math.inf, unit="s")
    amplitude: float = spec(0.0, unit="m/s2")
    omega: float = spec(0.0, unit="rad/s", ge=0.0)
    phase: float = spec(0.0, unit="rad")
    offset: float = spec(0.0, unit="m/s2")

    def problems(self) -> list[str]:
        return (
            []
            if self.end > self.start
            else [f"end ({self.end}) must be after start ({self.start})"]
        )


@dataclass(frozen=True)
class Road:
    """Road seen by every car at the same time (paper Fig. 2b and Sec. V-A)."""

    rolling_resistance: tuple[tuple[float, float], ...] = spec(
        ((0.0, 0.015),), doc="piecewise-constant schedule of (time s, coefficient) pairs"
    )
    grade: tuple[GradeSegment, ...] = ()

    def problems(self) -> list[str]:
        out = []
        times = [t for t, _ in self.rolling_resistance]
        if not times or times[0] != 0.0:
            out.append("rolling_resistance must start at time 0")
        if any(b <= a for a, b in itertools.pairwise(times)):
            out.append("rolling_resistance times must increase strictly")
        for i, (t, c) in enumerate(self.rolling_resistance):
            if not (math.isfinite(t) and math.isfinite(c) and 0.0 <= c < 1.0):
                out.append(f"rolling_resistance[{i}] = ({t}, {c}): coefficient must lie in [0, 1)")
        return out


@dataclass(frozen=True)
class Phase:
    name: str
    start: float = spec(unit="s", ge=0.0)
    end: float = spec(unit="s", gt=0.0)

    def problems(self) -> list[str]:
        return (
            []
            if self.end > self.start
            else [f"end ({self.end}) must be after start ({self.start})"]
        )


@dataclass(frozen=True)
class SafetySpec:
    """The safe set of car 4: ``headway_min <= p3 - p4 - l <= headway_max``."""

    headway_min: float = spec(25.0, unit="m", ge=0.0)
    headway_max: float = spec(100.0, unit="m", gt=0.0)

    def problems(self) -> list[str]:
        ok = self.headway_max > self.headway_min
        return (
            []
            if ok
            else [f"headway_max ({self.headway_max}) must exceed headway_min ({self.headway_min})"]
        )


@dataclass(frozen=True)
class NominalModel:
    """Car 4's crude prior knowledge (paper Sec. V-A, "Model Uncertainties").

    Mass, gravity, input bounds and the optimal-velocity law's shape are taken as known
    (equal to the true plant's); these fields are what the paper makes wrong.
    """

    f_roll: float = spec(
        0.2, unit="1", ge=0.0, doc="rolling-resistance coefficient believed for all cars"
    )
    f0: float = spec(0.0, unit="N", ge=0.0)
    f1: float = spec(0.0, unit="N.s/m", ge=0.0)
    f2: float = spec(0.0, unit="N.s2/m2", ge=0.0)
    k_b: float = spec(20.0, unit="N.s/m", ge=0.0, doc="believed human headway gain")
    k_p: float = spec(1000.0, unit="N.s/m", ge=0.0, doc="believed human relative-velocity gain")


@dataclass(frozen=True)
class GpDesign:
    """GP model-error learner (paper: T_s = 30 observations at 50 Hz, c_delta = 3).

    Kernel: signal_variance * ARD-RBF over each channel's features (car 4: time, v4;
    car 3: time, v3, v2 - v3) plus white noise, prior mean = window mean. The band is the
    predictive one, mu +- c_delta sqrt(sigma_latent^2 + noise_variance) (what scikit-learn's
    predict gives with a WhiteKernel). Hyper-parameters are refitted by marginal likelihood
    when the window first fills, every ``refit_every`` steps, and at once when the newest
    observation falls outside the band (``surprise_refit``: a change of the road or plant).
    """

    window: int = spec(30, ge=2)
    c_delta: float = spec(3.0, ge=0.0)
    signal_variance: float = spec(1.0, unit="m2/s4", gt=0.0)
    length_scale_time: float = spec(0.5, unit="s", gt=0.0)
    length_scale_velocity: float = spec(2.0, unit="m/s", gt=0.0)
    noise_variance: float = spec(1e-4, unit="m2/s4", gt=0.0)
    noise_variance_min: float = spec(1e-6, unit="m2/s4", gt=0.0, doc="lower bound of the refit")
    length_scale_min: float = spec(
        0.1, gt=0.0, doc="lower bound of every length scale (s, m/s): no faster than 5 samples"
    )
    surprise_refit: bool = spec(True, doc="refit at once when an observation leaves the band")
    refit_every: int = spec(
        1000, ge=0, doc="steps between periodic marginal-likelihood refits (0: never)"
    )
    refit_max_iter: int = spec(10, ge=1)
    refit_time_limit: float | None = spec(
        None,
        unit="s",
        gt=0.0,
        doc="stop a refit at its best iterate after this long; makes runs depend on timing, "
        "so replays and shrinking are no longer exact (off by default)",
    )


@dataclass(frozen=True)
class GpasDesign:
    """GP-based adaptive-sampling MPC with the cross-entropy method (paper baseline)."""

    horizon: int = spec(20, ge=1, doc="prediction steps")
    step: float = spec(0.1, unit="s", gt=0.0, doc="prediction step")
    samples: int = spec(64, ge=4)
    iterations: int = spec(3, ge=1)
    elite_fraction: float = spec(0.125, gt=0.0, le=1.0)
    tracking_weight: float = spec(1.0, ge=0.0)
    headway_weight: float = spec(100.0, ge=0.0, doc="weight of squared headway violation")
    smoothness_weight: float = spec(0.05, ge=0.0)
    seed: int = spec(0, ge=0)


@dataclass(frozen=True)
class ControllerDesign:
    """The controller numbers the paper gives (weights, rates) and those it leaves open."""

    desired_velocity: float = spec(20.0, unit="m/s", gt=0.0)
    clf_rate: float = spec(0.6, unit="1/s", gt=0.0, doc="c in V' + c V <= eta")
    cbf_alpha1: float = spec(0.3, unit="1/s", gt=0.0, doc="inner gain: psi = h' + alpha1 h")
    cbf_alpha2: float = spec(
        5.0, unit="1/s", gt=0.0, doc="outer class-K gain: psi' + alpha2 psi >= 0"
    )
    K_eps: float = spec(1e30, gt=0.0, doc="safety slack weight")
    K_eta: float = spec(1e20, gt=0.0, doc="stability slack weight")
    K_equal: float = spec(1e30, gt=0.0, doc="both slack weights of LBSC-N")
    gp: GpDesign = dataclasses.field(default_factory=GpDesign)
    gpas: GpasDesign = dataclasses.field(default_factory=GpasDesign)


@dataclass(frozen=True)
class Fault:
    """A sensor or V2V fault over ``[start, start + duration)``.

    ``dropout``: car 3's V2V data (p3, v3, a3 and car 2's p2, v2) freeze at their last value.
    ``delay``: that V2V data arrives ``delay`` seconds late. ``stuck``: the measured
    ``signal`` (an output name such as ``v4``) freezes.
    """

    kind: Literal["dropout", "delay", "stuck"]
    start: float = spec(unit="s", ge=0.0)
    duration: float = spec(unit="s", gt=0.0)
    delay: float | None = spec(None, unit="s", gt=0.0)
    signal: str | None = None

    def problems(self) -> list[str]:
        out = []
        if (self.kind == "delay") != (self.delay is not None):
            out.append("delay is required for kind 'delay' and only for it")
        if (self.kind == "stuck") != (self.signal is not None):
            out.append("signal is required for kind 'stuck' and only for it")
        return out


@dataclass(frozen=True)
class Sensors:
    """Measurement noise (zero-mean Gaussian, standard deviations) and faults."""

    position_noise: float = spec(0.0, unit="m", ge=0.0)
    velocity_noise: float = spec(0.0, unit="m/s", ge=0.0)
    acceleration_noise: float = spec(0.0, unit="m/s2", ge=0.0)
    seed: int = spec(0, ge=0)
    faults: tuple[Fault, ...] = ()


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str = ""
    duration: float = spec(100.0, unit="s", gt=0.0)
    control_period: float = spec(0.02, unit="s", gt=0.0)
    plant: PlantParameters = dataclasses.field(default_factory=PlantParameters)
    lead: tuple[LeadSegment, ...] = ()
    road: Road = dataclasses.field(default_factory=Road)
    safety: SafetySpec = dataclasses.field(default_factory=SafetySpec)
    nominal: NominalModel = dataclasses.field(default_factory=NominalModel)
    design: ControllerDesign = dataclasses.field(default_factory=ControllerDesign)
    sensors: Sensors = dataclasses.field(default_factory=Sensors)
    phases: tuple[Phase, ...] = ()

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.control_period)

    def limits(self) -> dict[str, float]:
        """The limits a run is judged and plotted against: headway bounds, u4 bounds, v_d and
        the GP band's c_delta."""
        return {
            "headway_min": self.safety.headway_min,
            "headway_max": self.safety.headway_max,
            "u_min": self.plant.u_min,
            "u_max": self.plant.u_max,
            "desired_velocity": self.design.desired_velocity,
            "c_delta": self.design.gp.c_delta,
        }

    def problems(self) -> list[str]:
        out = [f"plant: {p}" for p in self.plant.problems()]
        steps = self.duration / self.control_period
        if abs(steps - round(steps)) > 1e-9 * steps:
            out.append(f"duration ({self.duration}) must be a whole number of control periods")
        starts = [s.start for s in self.lead]
        if any(b < a for a, b in itertools.pairwise(starts)):
            out.append("lead segments must be in order of start time")
        for i, phase in enumerate(self.phases):
            if phase.end > self.duration + 1e-9:
                out.append(f"phases[{i}] ends after the episode ({phase.end} > {self.duration})")
        for i, fault in enumerate(self.sensors.faults):
            if fault.signal is not None and fault.signal not in _MEASURED_SIGNALS:
                out.append(f"sensors.faults[{i}].signal: {fault.signal!r} is not a measured output")
        return out

    def replace(self, **changes: Any) -> Scenario:
        return dataclasses.replace(self, **changes)


_MEASURED_SIGNALS = {f"{q}{i}" for q in "pva" for i in range(1, 6)}


def scenario_from_dict(data: dict[str, Any], source: str = "scenario") -> Scenario:
    """Validate plain data (a parsed TOML file) into a Scenario; ConfigError names the key."""
    data = dict(data)
    schema = data.pop("schema", SCHEMA)
    if schema != SCHEMA:
        raise ConfigError(f"{source}: schema {schema!r} is not supported (expected {SCHEMA!r})")
    scenario = load(Scenario, data)
    from lbsc_fmi.scenario.signals import physical_problems  # the physics check needs sampling

    problems = physical_problems(scenario)
    if problems:
        raise ConfigError(f"{source}: " + "; ".join(problems))
    return scenario


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    out: dict[str, Any] = {"schema": SCHEMA}
    out.update(dump(scenario))
    return out


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    return scenario_from_dict(read_toml(path, "scenario file"), source=str(path))


def save_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write atomically (temp file + rename), so a reader never sees half a file."""
    path = Path(path)
    atomic_write_text(path, tomli_w.dumps(scenario_to_dict(scenario)))
    return path


def paper_scenario_path() -> Path:
    """The built-in paper scenario file (``verification/scenarios/paper.toml``)."""
    return verification_dir() / "scenarios" / "paper.toml"


def paper_scenario() -> Scenario:
    return load_scenario(paper_scenario_path())
