"""Adaptive cruise control (Ames, Grizzle, Tabuada, CDC 2014; the CBF-CLF-Helper ACC demo).

A car at speed v follows a lead car at speed v0 (an exogenous input: scenarios vary it; the
published case holds it at 13.89 m/s) at the distance z. Safety: the barrier
``h = z - T_h v - (v0 - v)^2 / (2 c_d g) >= 0`` (a time gap T_h plus the distance to stop
behind a stopped car at the braking bound). Stability: the CLF ``V = (v - v_d)^2``. Its plant
is the built-in ``ACCPlant`` FMU; its scenarios are generic (start values and the lead
speed by FMU variable name, the controller's beliefs as settings).
"""

from __future__ import annotations

from lbsc_fmi._resources import verification_dir
from lbsc_fmi.binding.model import (
    BuiltinFmu,
    ControlInput,
    Measurement,
    ProblemBinding,
    Setting,
    Trace,
    Variable,
)
from lbsc_fmi.problems.acc.claims import acc_claims
from lbsc_fmi.problems.acc.plant import MODEL, AccPlantParameters
from lbsc_fmi.problems.acc.problem import AccProblem
from lbsc_fmi.scenario.generic import (
    GenericGenerator,
    GenericScenario,
    generic_exogenous,
    generic_start_values,
)
from lbsc_fmi.scenario.signals import communication_times

__all__ = ["AccProblem", "binding"]

_UNITS = {
    "m": "kg", "g": "m/s2", "f0": "N", "f1": "N.s/m", "f2": "N.s2/m2", "c_a": "1", "c_d": "1",
    "p_init": "m", "v_init": "m/s", "z_init": "m", "internal_step": "s",
}  # fmt: skip

EXOGENOUS = (Variable("v_lead", "m/s", "the lead car's speed"),)

SETTINGS = (
    Setting("desired_speed", 24.0, "m/s", "v_d, the speed the driver set"),
    Setting("time_headway", 1.8, "s", "T_h of the barrier"),
    Setting("nominal_m", 1650.0, "kg", "the mass the controller believes"),
    Setting("nominal_f0", 0.1, "N", "believed rolling resistance f0"),
    Setting("nominal_f1", 5.0, "N.s/m", "believed resistance f1"),
    Setting("nominal_f2", 0.25, "N.s2/m2", "believed aerodynamic drag f2"),
    Setting(
        "lead_accel_max",
        2.5,
        "m/s2",
        "bound on the lead car's acceleration the barrier is made robust against",
    ),
    Setting("g", 9.81, "m/s2", "gravity"),
    Setting("c_a", 0.3, "1", "acceleration bound c_a (u <= c_a m g)"),
    Setting("c_d", 0.3, "1", "braking bound c_d (u >= -c_d m g)"),
)


def _start_values(scenario: GenericScenario) -> dict[str, float]:
    """The published plant, overridden by the scenario's parameters."""
    values = AccPlantParameters().start_values()
    values.update(generic_start_values(scenario))
    return values


def _problems(scenario: GenericScenario) -> list[str]:
    out = []
    if "v_lead" in scenario.exogenous:
        time = communication_times(scenario.n_steps, scenario.control_period)
        v = scenario.exogenous["v_lead"].sample(time)
        if (v < 0).any():
            k = int((v < 0).argmax())
            out.append(
                f"exogenous.v_lead: the lead car's speed is {v[k]:.3g} m/s at t={time[k]:.2f} s (< 0)"
            )
    known = {k: v for k, v in scenario.parameters.items() if k in _UNITS}  # others: named
    plant = AccPlantParameters().replace(**known)  # by the binding's generic rules
    out += [f"parameters: {p}" for p in plant.problems()]
    return out


def binding() -> ProblemBinding[GenericScenario]:
    root = verification_dir() / "acc"
    return ProblemBinding(
        name="acc",
        title="Adaptive cruise control (Ames, Grizzle, Tabuada 2014)",
        description=__doc__ or "",
        fmu=BuiltinFmu(MODEL),
        measurements=(
            Measurement("p", "m", noise="position"),
            Measurement("v", "m/s", noise="velocity"),
            Measurement("z", "m", noise="position", remote=True),
            Measurement("a", "m/s2", noise="acceleration"),
            Measurement("z_dot", "m/s", noise="velocity", remote=True),
            Measurement("F", "N"),
        ),
        inputs=(ControlInput("F_w", "N", description="Wheel force F_w"),),
        exogenous=EXOGENOUS,
        parameters=tuple(Variable(name, unit) for name, unit in _UNITS.items()),
        settings=SETTINGS,
        scenario_type=GenericScenario,
        control_problem=AccProblem,
        start_values=_start_values,
        exogenous_inputs=generic_exogenous(EXOGENOUS),
        tracked=Trace(
            "v", "Speed of the car", "m/s", lambda s: {"v_d": s.settings["desired_speed"]}
        ),
        reference=lambda s: s.settings["desired_speed"],
        safety_traces=(Trace("true_h", "Barrier h (true state)", "m", lambda s: {"min": 0.0}),),
        default_scenario=root / "scenarios" / "ames2014.toml",
        catalogue=root / "requirements.toml",
        campaign=root / "campaigns" / "default.toml",
        generator=GenericGenerator(check=_problems),
        scenario_problems=_problems,
        context_traces=(Trace("v_lead", "Speed of the lead car", "m/s"),),
        channel_labels={"ego": "the car's acceleration"},
        channel_units={"ego": "m/s2"},  # the model error of v'
        claims=acc_claims,
        report_title="LBSC on adaptive cruise control (Ames et al. 2014)",
    )
