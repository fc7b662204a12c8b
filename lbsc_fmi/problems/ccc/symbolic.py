"""The CCC benchmark written symbolically (:mod:`lbsc_fmi.symbolic`): car 4's view of the
platoon as :class:`~lbsc_fmi.problems.ccc.problem.CccProblem` holds it, the believed
human-driver law of car 3 written once, with every derivative derived and its C generated.

The hand-written problem keeps car 2's measured position and speed as known signals; a
symbolic model's drift is a function of its states, so here they are two more states, with
car 2 keeping its speed (``p2' = v2``, ``v2' = 0``: what the hand-written rollout assumes).
No barrier, CLF or learned channel has a component along them, so the QP's rows are the
same. tests/test_symbolic.py holds the two to the same decisions.
"""

from __future__ import annotations

import sympy

from lbsc_fmi.problems.ccc.plant import OUTPUTS
from lbsc_fmi.problems.ccc.scenario import CccScenario
from lbsc_fmi.symbolic import (
    SymbolicBarrier,
    SymbolicChannel,
    SymbolicClf,
    SymbolicModel,
    SymbolicProblem,
)

__all__ = ["ccc_model", "symbolic_ccc_problem"]


def _clipped(value: sympy.Expr, lo: sympy.Expr, hi: sympy.Expr) -> sympy.Expr:
    """``min(max(value, lo), hi)`` with a zero derivative where it clips (CccProblem.model's
    Jacobian), where SymPy's Min/Max would differentiate to Heaviside(0) = 1/2 at a bound."""
    return sympy.Piecewise((lo, value <= lo), (hi, value >= hi), (value, True))


def ccc_model(scenario: CccScenario) -> SymbolicModel:
    plant, nominal, design = scenario.plant, scenario.nominal, scenario.design
    t = sympy.Symbol("t", real=True)
    names = " ".join(f"y_{name}" for name in OUTPUTS)
    y = dict(zip(OUTPUTS, sympy.symbols(names, real=True), strict=True))
    p2, v2, p3, v3, p4, v4 = sympy.symbols("p2 v2 p3 v3 p4 v4", real=True)
    m, r, c0, c1, c2, k_b, k_p = sympy.symbols("m r c0 c1 c2 k_b k_p", real=True)
    a_lo, a_hi, b_st, b_go, v_max = sympy.symbols("a_lo a_hi b_st b_go v_max", real=True)
    slope, length, lo, hi, v_d = sympy.symbols("slope length lo hi v_d", real=True)

    def resistance(v: sympy.Expr) -> sympy.Expr:
        return r + c0 + c1 * v + c2 * v * v

    gap = p2 - p3 - length
    v_opt = sympy.Piecewise((0, gap <= b_st), (v_max, gap >= b_go), (slope * (gap - b_st), True))
    human = _clipped(k_b * (v_opt - v3) + k_p * (v2 - v3), a_lo, a_hi) - resistance(v3)
    spacing = p3 - p4 - length
    a1, a2 = design.cbf_alpha1, design.cbf_alpha2
    return SymbolicModel(
        outputs=list(y.values()),
        states=[(s, y[s.name]) for s in (p2, v2, p3, v3, p4, v4)],
        time=t,
        f=[v2, 0, v3, human, v4, -resistance(v4)],
        g=[0, 0, 0, 0, 0, 1 / m],
        derivative=[y["v2"], y["a2"], y["v3"], y["a3"], y["v4"], y["a4"]],
        channels=[
            SymbolicChannel("car4", [0.0, 0.0, 0.0, 0.0, 0.0, 1.0], [t, v4]),
            SymbolicChannel("car3", [0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [t, v3, v2 - v3]),
        ],
        barriers=[
            SymbolicBarrier("h1", spacing - lo, 2, a1, a2),
            SymbolicBarrier("h2", hi - spacing, 2, a1, a2),
        ],
        clf=SymbolicClf("V", (v4 - v_d) ** 2 / 2, design.clf_rate),
        input_name="u4",
        u_min=plant.u_min,
        u_max=plant.u_max,
        H=plant.M**-2,
        parameters={
            m: plant.M,
            r: nominal.f_roll * plant.g,
            c0: nominal.f0 / plant.M,
            c1: nominal.f1 / plant.M,
            c2: nominal.f2 / plant.M,
            k_b: nominal.k_b / plant.M,
            k_p: nominal.k_p / plant.M,
            a_lo: plant.u_min / plant.M,
            a_hi: plant.u_max / plant.M,
            b_st: plant.B_st,
            b_go: plant.B_go,
            v_max: plant.v_max,
            slope: plant.ov_slope,
            length: plant.car_length,
            lo: scenario.safety.headway_min,
            hi: scenario.safety.headway_max,
            v_d: design.desired_velocity,
        },
    )


def symbolic_ccc_problem(scenario: CccScenario) -> SymbolicProblem:
    """The symbolic CCC problem, with the sensors' noise levels the hand-written one gives
    its noise-aware GP (a property of the sensors, not of the model)."""
    from lbsc_fmi.problems.ccc.problem import CccProblem

    problem = SymbolicProblem(ccc_model(scenario))
    problem.measurement_noise = CccProblem(scenario).measurement_noise
    return problem
