"""Berthing a boat: the "bring your own FMU" walkthrough of lbsc-fmi's README.

The plant is ``Vessel.fmu`` (built from ``vessel.py`` by pythonfmu), next to this file. The
boat should run at ``speed_ref`` but must never pass the pier at ``pier_m``: a barrier of
relative degree 2 on its position. The controller believes still water, no wind and a hull
drag of ``nominal_drag`` (half the true one): the model error of the boat's acceleration is
what LBSC learns (one channel, ``hull``, features t and v).
"""

from pathlib import Path

import numpy as np

from lbsc_fmi.binding import (
    ControlInput,
    FmuFiles,
    Measurement,
    ProblemBinding,
    Setting,
    Trace,
    Variable,
)
from lbsc_fmi.control.affine import ControlAffineProblem
from lbsc_fmi.control.constraints import Barrier, ControlLyapunovFunction
from lbsc_fmi.scenario import GenericScenario
from lbsc_fmi.scenario.generic import GenericGenerator, generic_exogenous, generic_start_values

HERE = Path(__file__).resolve().parent
POS, SPD, ACC = range(3)  # the measurements' order, below: y[..., POS] is Vessel.pos_m


class Berthing(ControlAffineProblem):
    """x = (position, speed); believed x' = (v, (T - k_nom v |v|) / m_nom)."""

    input_names = ("cmd.thrust_N",)
    channel_names = ("hull",)

    def __init__(self, scenario: GenericScenario) -> None:
        s, design = scenario.settings, scenario.design
        self.mass, self.drag = s["nominal_mass"], s["nominal_drag"]
        self.u_min, self.u_max = np.array([-s["thrust_max"]]), np.array([s["thrust_max"]])
        self.H = np.array([[s["thrust_max"] ** -2]])
        self.error_basis = np.array([[0.0], [1.0]])  # the error enters v' only
        pier, v_ref = s["pier_m"], s["speed_ref"]
        self.barriers = (
            Barrier(
                "h_pier",
                lambda x: pier - x[..., 0],
                lambda x: np.array([-1.0, 0.0]),
                relative_degree=2,
                alpha1=design.cbf_alpha1,
                alpha2=design.cbf_alpha2,
            ),
        )
        self.clf = ControlLyapunovFunction(
            "V",
            lambda x: (x[..., 1] - v_ref) ** 2,
            lambda x: np.array([0.0, 2.0 * (x[1] - v_ref)]),
            rate=design.clf_rate,
        )

    def state(self, y):  # y: the measurements, in the binding's order
        return y[..., [POS, SPD]]

    def f(self, x):
        v = x[..., 1]
        return np.stack([v, -self.drag * v * np.abs(v) / self.mass], axis=-1)

    def g(self, x):
        return np.broadcast_to(np.array([[0.0], [1.0 / self.mass]]), (*np.shape(x)[:-1], 2, 1))

    def f_jacobian(self, x):
        return np.array([[0.0, 1.0], [0.0, -2.0 * self.drag * abs(float(x[1])) / self.mass]])

    def state_features(self, t, x):
        return [np.stack([t, x[..., 1]], axis=-1)]

    def measured_derivative(self, y):
        return np.array([y[SPD], y[ACC]])


EXOGENOUS = (  # FMU inputs the scenario drives (the controller does not measure them)
    Variable("env.current_mps", "m/s", "water current along the channel"),
    Variable("env.wind_N", "N", "wind force on the boat"),
)
SETTINGS = (
    Setting("pier_m", None, "m", "where the pier is: the boat's position must stay below it"),
    Setting("speed_ref", 2.0, "m/s", "the speed the skipper asks for"),
    Setting("thrust_max", 600.0, "N", "thrust bound, both ways"),
    Setting("nominal_mass", 400.0, "kg", "the mass the controller believes"),
    Setting("nominal_drag", 30.0, "N.s2/m2", "the hull drag the controller believes"),
)


def binding() -> ProblemBinding:
    return ProblemBinding(
        name="berthing",
        title="Berthing a boat (pythonfmu plant)",
        description=__doc__ or "",
        fmu=FmuFiles({2: HERE / "Vessel.fmu"}),  # FMI version -> file, next to this one
        measurements=(
            Measurement("Vessel.pos_m", "m", noise="position"),
            Measurement("Vessel.spd_mps", "m/s", noise="velocity"),
            Measurement("Vessel.acc_mps2", "m/s2", noise="acceleration"),
        ),
        inputs=(ControlInput("cmd.thrust_N", "N", description="Thrust"),),
        exogenous=EXOGENOUS,
        parameters=(  # the FMU parameters a scenario may set
            Variable("hull.mass_kg", "kg"),
            Variable("hull.drag_Nspm2", "N.s2/m2"),
            Variable("Vessel.pos0_m", "m"),
            Variable("Vessel.spd0_mps", "m/s"),
        ),
        settings=SETTINGS,
        scenario_type=GenericScenario,
        control_problem=Berthing,
        start_values=generic_start_values,
        exogenous_inputs=generic_exogenous(EXOGENOUS),  # the scenario's signals, per step
        tracked=Trace(  # what the reports plot: the tracked signal, the barrier's, context
            "Vessel.spd_mps", "Speed", "m/s", lambda s: {"speed_ref": s.settings["speed_ref"]}
        ),
        reference=lambda s: s.settings["speed_ref"],
        safety_traces=(
            Trace("Vessel.pos_m", "Position", "m", lambda s: {"pier": s.settings["pier_m"]}),
        ),
        context_traces=(
            Trace("env.current_mps", "Water current", "m/s"),
            Trace("env.wind_N", "Wind force", "N"),
        ),
        default_scenario=HERE / "scenarios" / "harbour.toml",
        catalogue=HERE / "requirements.toml",
        campaign=HERE / "campaign.toml",
        generator=GenericGenerator(),
        channel_labels={"hull": "the boat's acceleration"},
    )
