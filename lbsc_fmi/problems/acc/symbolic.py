"""The ACC problem written symbolically (:mod:`lbsc_fmi.symbolic`): the same model, barrier,
CLF and learned channel as :class:`~lbsc_fmi.problems.acc.problem.AccProblem`, with every
derivative derived and its C generated. tests/test_symbolic.py holds the two to the same
decisions; ``lbsc-fmi bench symbolic`` compares their cost per step."""

from __future__ import annotations

import sympy

from lbsc_fmi.problems.acc.plant import ACC_OUTPUTS
from lbsc_fmi.scenario.generic import GenericScenario
from lbsc_fmi.symbolic import (
    SymbolicBarrier,
    SymbolicChannel,
    SymbolicClf,
    SymbolicModel,
    SymbolicProblem,
)

__all__ = ["acc_model", "symbolic_acc_problem"]


def acc_model(scenario: GenericScenario) -> SymbolicModel:
    s, design = scenario.settings, scenario.design
    t = sympy.Symbol("t", real=True)
    # the outputs as measured (y_p, y_v, ...), apart from the states they give
    names = " ".join(f"y_{name}" for name in ACC_OUTPUTS)
    y = dict(zip(ACC_OUTPUTS, sympy.symbols(names, real=True), strict=True))
    p, v, z, v0 = sympy.symbols("p v z v0", real=True)
    m, f0, f1, f2 = sympy.symbols("m f0 f1 f2", positive=True)
    t_h, brake, v_d = sympy.symbols("t_h brake v_d", positive=True)
    g, c_a, c_d = s["g"], s["c_a"], s["c_d"]
    mass = s["nominal_m"]
    closing = v0 - v
    return SymbolicModel(
        outputs=list(y.values()),
        states=[(p, y["p"]), (v, y["v"]), (z, y["z"]), (v0, y["v"] + y["z_dot"])],
        time=t,
        f=[v, -(f0 + f1 * v + f2 * v * v) / m, v0 - v, 0],
        g=[0, 1 / m, 0, 0],
        derivative=[y["v"], y["a"], y["z_dot"], 0],
        channels=[SymbolicChannel("ego", [0.0, 1.0, 0.0, 0.0], [t, v])],
        barriers=[
            SymbolicBarrier(
                "h", z - t_h * v - closing * closing / (2 * brake), 1, design.cbf_alpha1
            )
        ],
        clf=SymbolicClf("V", (v - v_d) ** 2, design.clf_rate),
        input_name="F_w",
        u_min=-c_d * mass * g,
        u_max=c_a * mass * g,
        H=mass**-2,
        parameters={
            m: mass,
            f0: s["nominal_f0"],
            f1: s["nominal_f1"],
            f2: s["nominal_f2"],
            t_h: s["time_headway"],
            brake: c_d * g,
            v_d: s["desired_speed"],
        },
        disturbance_basis=[[0.0], [0.0], [0.0], [1.0]],
        disturbance_bound=[s["lead_accel_max"]],
    )


def symbolic_acc_problem(scenario: GenericScenario) -> SymbolicProblem:
    return SymbolicProblem(acc_model(scenario))
