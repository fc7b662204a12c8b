"""Berthing a boat, the symbolic way: the walkthrough's problem (problem.py) written once as
expressions. lbsc-fmi derives the barrier's and the CLF's derivatives and the Jacobian of f,
and generates the C of the rows: the compiled core runs it at built-in speed, and
``lbsc-fmi export controller --runtime native`` makes a controller FMU of it that needs no
Python. The binding (the FMU, its variables, the scenarios) is problem.py's.
"""

import dataclasses
from pathlib import Path

import sympy

from lbsc_fmi.binding import load_problem
from lbsc_fmi.symbolic import (
    SymbolicBarrier,
    SymbolicChannel,
    SymbolicClf,
    SymbolicModel,
    SymbolicProblem,
)

HERE = Path(__file__).resolve().parent


def berthing_model(scenario) -> SymbolicModel:
    s, design = scenario.settings, scenario.design
    t = sympy.Symbol("t", real=True)
    pos_m, spd_mps, acc_mps2 = sympy.symbols("pos_m spd_mps acc_mps2", real=True)  # measured
    x, v = sympy.symbols("x v", real=True)  # the state
    mass, drag, pier, v_ref = sympy.symbols("mass drag pier v_ref", positive=True)
    return SymbolicModel(
        outputs=[pos_m, spd_mps, acc_mps2],  # the binding's measurements, in order
        states=[(x, pos_m), (v, spd_mps)],
        time=t,
        f=[v, -drag * v * sympy.Abs(v) / mass],
        g=[0, 1 / mass],
        derivative=[spd_mps, acc_mps2],
        channels=[SymbolicChannel("hull", [0.0, 1.0], [t, v])],  # the error enters v' only
        barriers=[SymbolicBarrier("h_pier", pier - x, 2, design.cbf_alpha1, design.cbf_alpha2)],
        clf=SymbolicClf("V", (v - v_ref) ** 2, design.clf_rate),
        input_name="cmd.thrust_N",
        u_min=-s["thrust_max"],
        u_max=s["thrust_max"],
        H=s["thrust_max"] ** -2,
        parameters={
            mass: s["nominal_mass"],
            drag: s["nominal_drag"],
            pier: s["pier_m"],
            v_ref: s["speed_ref"],
        },
    )


def binding():
    numpy_way = load_problem(str(HERE / "problem.py"))
    return dataclasses.replace(
        numpy_way,
        title="Berthing a boat (pythonfmu plant), written symbolically",
        control_problem=lambda scenario: SymbolicProblem(berthing_model(scenario)),
    )
