"""A cart pushed toward a wall: a problem whose FMU takes its initial state as start values.

The plant is ``Cart.fmu`` (FMI 2.0, built from ``cart.py`` by pythonfmu) or ``Cart3.fmu``
(FMI 3.0, from ``cart3.py`` by pythonfmu3), next to this file. Its initial state is no
parameter: a scenario states it in ``[initial_state]``, as start values of the FMU's outputs
``x`` and ``v`` (initial="exact"), which the master sets before initialization. The cart
should run at ``speed_ref`` but never reach the wall at ``wall_m`` (a barrier of relative
degree 2); the controller believes ``nominal_drag`` and no wind.

The FMU outputs no acceleration, so nothing here measures x' directly: the learned channel
``cart`` takes its target from consecutive samples of the speed (``channel_targets``, see
:mod:`lbsc_fmi.control.targets`), and the problem needs no ``measured_derivative``.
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
POS, SPD = range(2)  # the measurements' order, below


class Pushing(ControlAffineProblem):
    """x = (position, speed); believed x' = (v, (F - k_nom v |v|) / m_nom)."""

    input_names = ("F",)
    channel_names = ("cart",)

    def __init__(self, scenario: GenericScenario) -> None:
        self.channel_targets = {"cart": "difference"}  # no acceleration output: from samples
        s, design = scenario.settings, scenario.design
        self.mass, self.drag = s["nominal_mass"], s["nominal_drag"]
        self.u_min, self.u_max = np.array([-s["force_max"]]), np.array([s["force_max"]])
        self.H = np.array([[s["force_max"] ** -2]])
        self.error_basis = np.array([[0.0], [1.0]])
        wall, v_ref = s["wall_m"], s["speed_ref"]
        self.barriers = (
            Barrier(
                "h_wall",
                lambda x: wall - x[..., 0],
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

    def state(self, y):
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


EXOGENOUS = (Variable("wind", "N", "an exogenous force on the cart"),)
SETTINGS = (
    Setting("wall_m", None, "m", "where the wall is: the cart's position must stay below it"),
    Setting("speed_ref", 1.0, "m/s", "the speed asked for"),
    Setting("force_max", 50.0, "N", "force bound, both ways"),
    Setting("nominal_mass", 10.0, "kg", "the mass the controller believes"),
    Setting("nominal_drag", 1.0, "N.s2/m2", "the drag the controller believes"),
)


def binding() -> ProblemBinding:
    return ProblemBinding(
        name="cart",
        title="Pushing a cart (an FMU that takes its initial state as start values)",
        description=__doc__ or "",
        fmu=FmuFiles({2: HERE / "Cart.fmu", 3: HERE / "Cart3.fmu"}),
        measurements=(
            Measurement("x", "m", noise="position"),
            Measurement("v", "m/s", noise="velocity"),
        ),
        inputs=(ControlInput("F", "N", description="Force"),),
        exogenous=EXOGENOUS,
        parameters=(Variable("mass", "kg"), Variable("drag", "N.s2/m2")),
        initial_state=(Variable("x", "m"), Variable("v", "m/s")),  # also measured
        settings=SETTINGS,
        scenario_type=GenericScenario,
        control_problem=Pushing,
        start_values=generic_start_values,
        exogenous_inputs=generic_exogenous(EXOGENOUS),
        tracked=Trace("v", "Speed", "m/s", lambda s: {"speed_ref": s.settings["speed_ref"]}),
        reference=lambda s: s.settings["speed_ref"],
        safety_traces=(Trace("x", "Position", "m", lambda s: {"wall": s.settings["wall_m"]}),),
        context_traces=(Trace("wind", "Wind force", "N"),),
        default_scenario=HERE / "scenarios" / "push.toml",
        catalogue=HERE / "requirements.toml",
        campaign=HERE / "campaign.toml",
        generator=GenericGenerator(),
        channel_labels={"cart": "the cart's acceleration"},
    )
