"""The paper's benchmark: connected cruise control of a five-car platoon (paper Sec. V).

Car 4 is the autonomous car; cars 1-3 and 5 are human-driven. Its binding: the built-in
``CCCPlant`` FMU, all 21 outputs measured (car 2's and car 3's data over V2V), ``u4`` the
controlled wheel force, the lead car's command and the road exogenous.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from lbsc_fmi._resources import verification_dir
from lbsc_fmi.binding.model import (
    BuiltinFmu,
    ControlInput,
    Measurement,
    ProblemBinding,
    Trace,
    Variable,
)
from lbsc_fmi.problems.ccc.analysis import linear_analysis
from lbsc_fmi.problems.ccc.claims import paper_claims
from lbsc_fmi.problems.ccc.envelope import CCC_CHECKS
from lbsc_fmi.problems.ccc.generator import CccGenerator
from lbsc_fmi.problems.ccc.inputs import exogenous_inputs, physical_problems
from lbsc_fmi.problems.ccc.plant import EXOGENOUS_INPUTS, OUTPUTS, PlantParameters
from lbsc_fmi.problems.ccc.problem import CccProblem
from lbsc_fmi.problems.ccc.scenario import CccScenario

__all__ = ["CccProblem", "CccScenario", "binding", "paper_scenario", "paper_scenario_path"]

#: Signals car 4 receives from the cars ahead by V2V communication (paper Sec. V-A).
V2V_SIGNALS = ("p2", "v2", "a2", "p3", "v3", "a3")
_KIND = {"p": ("m", "position"), "v": ("m/s", "velocity"), "a": ("m/s2", "acceleration")}
_EXOGENOUS_UNITS = {"a1_cmd": "m/s2", "f_roll": "1", "g_dtheta": "m/s2"}


def _measurement(name: str) -> Measurement:
    if name[0] in _KIND and name[1:].isdigit():
        unit, noise = _KIND[name[0]]
        return Measurement(name, unit, noise=noise, remote=name in V2V_SIGNALS)  # type: ignore[arg-type]
    return Measurement(name, "N" if name.startswith("F") else "m")


def paper_scenario_path() -> Path:
    """The built-in paper scenario file (``verification/ccc/scenarios/paper.toml``)."""
    return verification_dir() / "ccc" / "scenarios" / "paper.toml"


def paper_scenario() -> CccScenario:
    scenario: CccScenario = binding().load_scenario()
    return scenario


def _start_values(scenario: CccScenario) -> dict[str, float]:
    return scenario.plant.start_values()


def _headway_bounds(scenario: CccScenario) -> dict[str, float]:
    return {"min": scenario.safety.headway_min, "max": scenario.safety.headway_max}


def binding() -> ProblemBinding[CccScenario]:
    root = verification_dir() / "ccc"
    parameters = tuple(Variable(f.name) for f in dataclasses.fields(PlantParameters))
    return ProblemBinding(
        name="ccc",
        title="Connected cruise control, five-car platoon (the paper's benchmark)",
        description=__doc__ or "",
        fmu=BuiltinFmu("CCCPlant"),
        measurements=tuple(_measurement(n) for n in OUTPUTS),
        inputs=(ControlInput("u4", "N", description="Wheel force u4 of car 4"),),
        exogenous=tuple(Variable(n, _EXOGENOUS_UNITS[n]) for n in EXOGENOUS_INPUTS),
        parameters=parameters,
        scenario_type=CccScenario,
        control_problem=CccProblem,
        start_values=_start_values,
        exogenous_inputs=exogenous_inputs,
        tracked=Trace(
            "v4", "Velocity of car 4", "m/s", lambda s: {"v_d": s.design.desired_velocity}
        ),
        reference=lambda s: s.design.desired_velocity,
        safety_traces=(Trace("headway", "Headway p3 \u2212 p4", "m", _headway_bounds),),
        default_scenario=root / "scenarios" / "paper.toml",
        catalogue=root / "requirements.toml",
        campaign=root / "campaigns" / "default.toml",
        generator=CccGenerator(),
        checks=CCC_CHECKS,
        scenario_problems=physical_problems,
        context_traces=(
            Trace("v1", "Velocity of the lead car", "m/s"),
            Trace("f_roll", "Rolling-resistance coefficient", "\u2013"),
            Trace("g_dtheta", "Grade disturbance g\u00b7d\u03b8", "m/s\u00b2"),
        ),
        figure_titles={
            "v1": "Fig. 2 (a) Velocity of the lead car",
            "f_roll": "Fig. 2 (b) Rolling-resistance coefficient",
            "g_dtheta": "Fig. 2 (b, cont.) Grade disturbance g\u00b7d\u03b8",
            "u4": "Fig. 4 (a) Wheel force u4 of car 4",
            "v4": "Fig. 4 (b) Velocity v4 of car 4",
            "headway": "Fig. 4 (c) Headway p3 \u2212 p4",
            "mae": "Fig. 4 (d) MAE of v4 \u2212 v_d per phase",
        },
        channel_labels={"car4": "car 4", "car3": "car 3"},
        channel_units={"car4": "m/s2", "car3": "m/s2"},  # the model errors of v4', v3'
        claims=paper_claims,
        analysis=linear_analysis,
        report_title="LBSC paper reproduction: connected cruise control (paper Sec. V)",
    )
