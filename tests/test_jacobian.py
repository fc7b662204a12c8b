"""Directional derivatives of the plant FMUs (fmi2/fmi3GetDirectionalDerivative).

The FMU's analytic Jacobian d(outputs, derivatives)/d(states, inputs) is checked against
central finite differences of the FMU itself and against an analytic Jacobian written here
independently of the C code, within 1e-8 relative, for both models, FMI 2.0 and 3.0, model
exchange (raw fmpy calls) and co-simulation (FmuSlave.jacobian), at operating points in every
branch of the saturations and of the optimal-velocity law. At a kink the FMU returns the
derivative of the branch its value is computed on: that one-sided difference is checked too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from plant_cases import (
    ACC,
    CASES,
    CCC,
    VERSIONS,
    OperatingPoint,
    Plant,
    PlantCase,
    relative_error,
    remove_unzipped,
)

from lbsc_fmi.plant.build import build_fmus
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.problems.acc.plant import AccPlantParameters
from lbsc_fmi.problems.ccc.plant import PlantParameters

TOLERANCE = 1e-8
each_version = pytest.mark.parametrize("version", VERSIONS)
each_point = pytest.mark.parametrize(
    ("case", "point"),
    [(case, point) for case in CASES for point in case.points],
    ids=lambda value: value.name if isinstance(value, OperatingPoint) else str(value),
)


@pytest.fixture(scope="module")
def built() -> Iterator[dict[tuple[str, int], Path]]:
    yield build_fmus()
    remove_unzipped()


def unknowns_of(case: PlantCase) -> list[str]:
    return [*case.outputs, *case.derivatives]


def knowns_of(case: PlantCase) -> list[str]:
    return [*case.states, *case.inputs]


# ------------------------------------------------------------------------------------------
# Independent analytic Jacobians: rows unknowns_of(case), columns knowns_of(case)
# ------------------------------------------------------------------------------------------


def ccc_jacobian(p: PlantParameters, x: np.ndarray, u: dict[str, float]) -> np.ndarray:
    knowns = knowns_of(CCC)
    e = {name: np.eye(len(knowns))[j] for j, name in enumerate(knowns)}
    pos, vel = x[:5], x[5:]
    lo, hi = -p.c_d * p.M * p.g, p.c_a * p.M * p.g
    drag = p.f0 + p.f1 * vel + p.f2 * vel**2
    d_drag = p.f1 + 2.0 * p.f2 * vel  # dF_r/dv
    raw = [p.M * (u["a1_cmd"] - u["g_dtheta"]) + drag[0] + u["f_roll"] * p.M * p.g]
    d_raw = [
        d_drag[0] * e["v1"] + p.M * e["a1_cmd"] - p.M * e["g_dtheta"] + p.M * p.g * e["f_roll"]
    ]
    for i in range(1, 5):  # cars 2..5
        if i == 3:
            raw.append(u["u4"])
            d_raw.append(e["u4"])
            continue
        gap = pos[i - 1] - pos[i] - p.car_length
        if gap <= p.B_st:
            v_opt, slope = 0.0, 0.0
        elif gap >= p.B_go:
            v_opt, slope = p.v_max, 0.0
        else:
            v_opt, slope = p.ov_slope * (gap - p.B_st), p.ov_slope
        ahead, own = f"{i}", f"{i + 1}"
        raw.append(p.k_b * (v_opt - vel[i]) + p.k_p * (vel[i - 1] - vel[i]))
        d_raw.append(
            p.k_b * slope * (e["p" + ahead] - e["p" + own])
            - p.k_b * e["v" + own]
            + p.k_p * (e["v" + ahead] - e["v" + own])
        )
    d_force = [g if lo <= r <= hi else 0.0 * g for r, g in zip(raw, d_raw, strict=True)]
    d_accel = [
        d_force[i] / p.M - d_drag[i] / p.M * e[f"v{i + 1}"] - p.g * e["f_roll"] + e["g_dtheta"]
        for i in range(5)
    ]
    if lo <= raw[0] <= hi:
        d_accel[0] = e["a1_cmd"]  # the lead realizes its command exactly
    rows = {f"p{i}": e[f"p{i}"] for i in range(1, 6)} | {f"v{i}": e[f"v{i}"] for i in range(1, 6)}
    rows |= {f"a{i + 1}": d_accel[i] for i in range(5)}
    rows |= {f"F{i + 1}": d_force[i] for i in range(5)}
    rows["headway"] = e["p3"] - e["p4"]
    rows |= {f"der(p{i})": e[f"v{i}"] for i in range(1, 6)}
    rows |= {f"der(v{i + 1})": d_accel[i] for i in range(5)}
    return np.array([rows[name] for name in unknowns_of(CCC)])


def acc_jacobian(p: AccPlantParameters, x: np.ndarray, u: dict[str, float]) -> np.ndarray:
    knowns = knowns_of(ACC)
    e = {name: np.eye(len(knowns))[j] for j, name in enumerate(knowns)}
    unsaturated = p.u_min <= u["F_w"] <= p.u_max
    d_force = e["F_w"] if unsaturated else 0.0 * e["F_w"]
    d_accel = (d_force - (p.f1 + 2.0 * p.f2 * x[1]) * e["v"]) / p.m
    d_gap = e["v_lead"] - e["v"]
    rows = {"p": e["p"], "v": e["v"], "z": e["z"], "a": d_accel, "z_dot": d_gap, "F": d_force}
    rows |= {"der(p)": e["v"], "der(v)": d_accel, "der(z)": d_gap}
    return np.array([rows[name] for name in unknowns_of(ACC)])


def analytic(case: PlantCase, x: np.ndarray, u: dict[str, float]) -> np.ndarray:
    statement = ccc_jacobian if case is CCC else acc_jacobian
    return statement(case.parameters, x, u)  # type: ignore[operator]


# ------------------------------------------------------------------------------------------
# Finite differences of the FMU itself
# ------------------------------------------------------------------------------------------


Evaluate = Callable[[np.ndarray, dict[str, float]], np.ndarray]


def central_differences(
    evaluate: Evaluate,
    case: PlantCase,
    point: OperatingPoint,
    sides: tuple[float, float] = (1.0, 1.0),
) -> np.ndarray:
    """(f(known + h) - f(known - h)) / 2h per known, h = 1e-3 max(1, |known|); ``sides``
    (0 or 1 each) turns it into a one-sided difference."""
    columns = []
    for known in knowns_of(case):
        x, u = np.array(point.x), dict(point.u)
        value = u[known] if known in u else x[case.states.index(known)]
        h = 1e-3 * max(1.0, abs(value))
        values = []
        for sign, used in ((1.0, sides[1]), (-1.0, sides[0])):
            xs, us = x.copy(), dict(u)
            if known in us:
                us[known] = value + sign * used * h
            else:
                xs[case.states.index(known)] = value + sign * used * h
            values.append(evaluate(xs, us))
        columns.append((values[0] - values[1]) / ((sides[0] + sides[1]) * h))
    return np.array(columns).T


def model_exchange(
    path: Path, case: PlantCase, point: OperatingPoint, version: int
) -> tuple[Plant, Evaluate, np.ndarray]:
    """A model-exchange instance at the point, its unknowns as a function of (x, u), and
    its Jacobian at the point (getDirectionalDerivative, one column per known)."""
    plant = Plant(path, version, kind="me")
    plant.initialize()

    def evaluate(x: np.ndarray, u: dict[str, float]) -> np.ndarray:
        plant.set_states(list(x))
        plant.set(**u)
        return np.array(plant.get(*unknowns_of(case)))

    evaluate(np.array(point.x), point.u)
    return plant, evaluate, plant.jacobian(unknowns_of(case), knowns_of(case))


@each_point
@each_version
def test_model_exchange_jacobian(
    built: dict[tuple[str, int], Path], case: PlantCase, point: OperatingPoint, version: int
) -> None:
    plant, evaluate, jac = model_exchange(built[case.model, version], case, point, version)
    expected = analytic(case, np.array(point.x), point.u)
    assert relative_error(jac, expected) <= TOLERANCE
    assert relative_error(central_differences(evaluate, case, point), jac) <= TOLERANCE
    # The point is in the intended branch: saturated points have force rows without inputs.
    assert np.count_nonzero(jac) > len(unknowns_of(case))
    plant.free()


@each_point
@each_version
def test_cosimulation_jacobian_through_the_fmu_layer(
    built: dict[tuple[str, int], Path], case: PlantCase, point: OperatingPoint, version: int
) -> None:
    """FmuSlave.jacobian on a co-simulation instance whose initial state is the point (set
    through the start-value parameters); differences over the states re-initialize."""
    with FmuSlave(built[case.model, version]) as slave:
        inputs = slave.inputs(case.inputs)
        values = slave.outputs(unknowns_of(case))

        def evaluate(x: np.ndarray, u: dict[str, float]) -> np.ndarray:
            slave.reset()
            slave.initialize(dict(zip(case.state_parameters, x, strict=True)))
            inputs.values[:] = [u[name] for name in case.inputs]
            inputs.write()
            return values.read().copy()

        evaluate(np.array(point.x), point.u)
        jac = slave.jacobian(unknowns_of(case), knowns_of(case))
        assert relative_error(jac, analytic(case, np.array(point.x), point.u)) <= TOLERANCE
        differences = central_differences(evaluate, case, point)
        evaluate(np.array(point.x), point.u)
        assert relative_error(differences, jac) <= TOLERANCE
        # One directional derivative is J @ seed.
        seed = np.random.default_rng(7).normal(size=len(knowns_of(case)))
        got = slave.directional_derivative(unknowns_of(case), knowns_of(case), seed)
        assert relative_error(got, jac @ seed) <= 1e-12


# ------------------------------------------------------------------------------------------
# Kinks: the derivative of the branch the value is computed on
# ------------------------------------------------------------------------------------------

P = PlantParameters()
_RAMP_U = {"u4": 400.0, "a1_cmd": 0.3, "f_roll": 0.02, "g_dtheta": 0.2}
KINKS = [
    # car 2 exactly at B_st: V = 0 there (the stop branch): the left derivative in B = p1 - p2
    (CCC, OperatingPoint("at-B_st", (200.0, 175.0, 120.0, 80.0, 10.0, *[20.0] * 5), _RAMP_U),
     "F2", "p1", (1.0, 0.0)),
    # car 3 exactly at B_go: V = v_max there (the go branch): the right derivative in B
    (CCC, OperatingPoint("at-B_go", (300.0, 250.0, 150.0, 100.0, 40.0, *[20.0] * 5), _RAMP_U),
     "F3", "p2", (0.0, 1.0)),
    # car 4's force exactly at the upper bound: the unsaturated branch, the left derivative
    (CCC, OperatingPoint("at-u_max", CCC.points[0].x, _RAMP_U | {"u4": P.c_a * P.M * P.g}),
     "F4", "u4", (1.0, 0.0)),
    (ACC, OperatingPoint("at-u_max", ACC.points[0].x, {"F_w": ACC.parameters.u_max,
     "v_lead": 13.89}), "F", "F_w", (1.0, 0.0)),
    (ACC, OperatingPoint("at-u_min", ACC.points[0].x, {"F_w": ACC.parameters.u_min,
     "v_lead": 13.89}), "F", "F_w", (0.0, 1.0)),
]  # fmt: skip


@pytest.mark.parametrize(
    ("case", "point", "unknown", "known", "sides"),
    KINKS,
    ids=[f"{case}-{point.name}" for case, point, *_ in KINKS],
)
@each_version
def test_kinks_give_the_one_sided_derivative_of_their_branch(
    built: dict[tuple[str, int], Path],
    case: PlantCase,
    point: OperatingPoint,
    unknown: str,
    known: str,
    sides: tuple[float, float],
    version: int,
) -> None:
    plant, evaluate, jac = model_exchange(built[case.model, version], case, point, version)
    i, j = unknowns_of(case).index(unknown), knowns_of(case).index(known)
    one_sided = central_differences(evaluate, case, point, sides)
    other_side = central_differences(evaluate, case, point, (1.0 - sides[0], 1.0 - sides[1]))
    assert relative_error(jac[i, j], one_sided[i, j]) <= TOLERANCE
    assert abs(jac[i, j] - other_side[i, j]) > 0.5 * abs(other_side[i, j])  # a real kink
    assert relative_error(jac, analytic(case, np.array(point.x), point.u)) <= TOLERANCE
    plant.free()


@pytest.mark.parametrize("case", CASES, ids=str)
@each_version
def test_jacobian_pattern_is_the_declared_model_structure(
    built: dict[tuple[str, int], Path], case: PlantCase, version: int
) -> None:
    """Every nonzero derivative is a declared dependency, and over the operating points every
    declared dependency of an output or derivative shows up as a nonzero derivative."""
    md = read_model_description(str(built[case.model, version]))
    declared = {
        u.variable.name: {d.name for d in u.dependencies} for u in [*md.outputs, *md.derivatives]
    }
    unknowns, knowns = unknowns_of(case), knowns_of(case)
    assert set(declared) == set(unknowns)
    found: dict[str, set[str]] = {name: set() for name in unknowns}
    for point in case.points:
        plant, _, jac = model_exchange(built[case.model, version], case, point, version)
        for i, j in zip(*np.nonzero(jac), strict=True):
            found[unknowns[i]].add(knowns[j])
        plant.free()
    for name in unknowns:
        assert found[name] <= declared[name], (name, found[name] - declared[name])
    assert found == declared
