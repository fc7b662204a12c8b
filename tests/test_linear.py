"""python-control on the plant FMUs: the NonlinearIOSystem of a binding, its linearization
from the FMU's directional derivatives, operating points.

References, none of them the code under test: python-control's own finite-difference
``control.linearize`` of the NonlinearIOSystem, analytic A, B, C, D written here from the
model equations (fmus/README.md), the co-simulation FMU (RK4 in C) for simulations,
python-control's ``find_operating_point`` and closed-form equilibria.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from typing import Any

import control
import numpy as np
import pytest

from lbsc_fmi.binding import load_problem, plant_fmu
from lbsc_fmi.binding.linear import (
    linearize,
    nonlinear_system,
    operating_point,
)
from lbsc_fmi.errors import ConfigError, FmuError, FmuStepError
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.plant.linear import as_vector, fmu_linearize

VERSIONS = (2, 3)
FD_EPS = 1e-6  # control.linearize's default step
CCC_STATES = [*(f"p{i}" for i in range(1, 6)), *(f"v{i}" for i in range(1, 6))]
CCC_INPUTS = ["u4", "a1_cmd", "f_roll", "g_dtheta"]

# Operating points inside one branch of every saturation and kink (finite differences of
# python-control's eps = 1e-6 stay in it): (x, u) in the systems' orders.
CCC_POINTS = {
    "ramp": ([300.0, 240.0, 190.0, 150.0, 80.0, 21.0, 20.5, 20.0, 19.8, 19.6],
             [400.0, 0.3, 0.02, 0.2]),
    "free-flow": ([500.0, 380.0, 260.0, 140.0, 20.0, 25.0, 24.5, 24.8, 25.2, 24.9],
                  [-1500.0, -0.5, 0.015, -0.4]),
    "saturated": ([300.0, 290.0, 280.0, 100.0, 0.0, 35.0, 5.0, 30.0, 18.0, 2.0],
                  [1e5, 10.0, 0.02, 0.2]),
}  # fmt: skip
ACC_POINTS = {
    "cruise": ([0.0, 20.0, 100.0], [1000.0, 13.89]),
    "braking": ([50.0, 25.0, 40.0], [-2000.0, 22.0]),
    "saturated": ([10.0, 15.0, 60.0], [1e4, 20.0]),
}


@pytest.fixture(scope="module")
def ccc() -> Any:
    return load_problem("ccc")


@pytest.fixture(scope="module")
def acc() -> Any:
    return load_problem("acc")


@pytest.fixture(scope="module")
def systems(ccc: Any, acc: Any) -> Iterator[dict[tuple[str, int], Any]]:
    out = {}
    for binding in (ccc, acc):
        scenario = binding.load_scenario()
        for version in VERSIONS:
            out[binding.name, version] = nonlinear_system(binding, scenario, version)
    yield out
    for system in out.values():
        system.updfcn.__self__.close()


def relative_error(got: np.ndarray, expected: np.ndarray) -> float:
    """max |got - expected| / max(1, |expected|) over the entries."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    return float(np.max(np.abs(got - expected) / np.maximum(1.0, np.abs(expected))))


# ------------------------------------------------------------------------------------------
# Analytic A, B, C, D from the model equations (fmus/README.md)
# ------------------------------------------------------------------------------------------


def ccc_abcd(p: dict[str, float], x: list[float], u: list[float]) -> tuple[np.ndarray, ...]:
    pos, vel = np.array(x[:5]), np.array(x[5:])
    u4, a1_cmd, f_roll, g_dtheta = u
    M, g = p["M"], p["g"]
    lo, hi = -p["c_d"] * M * g, p["c_a"] * M * g
    n = 10
    # d(force_i)/d[x, u], d(drag_i)/dv_i
    dF = np.zeros((5, n + 4))
    dFr = p["f1"] + 2.0 * p["f2"] * vel
    raw = np.zeros(5)
    raw[0] = M * (a1_cmd - g_dtheta) + p["f0"] + p["f1"] * vel[0] + p["f2"] * vel[0] ** 2
    raw[0] += f_roll * M * g
    dF[0, 5], dF[0, n + 1], dF[0, n + 2], dF[0, n + 3] = dFr[0], M, M * g, -M
    raw[3], dF[3, n] = u4, 1.0
    for i in (1, 2, 4):  # cars 2, 3, 5 follow car i (index i - 1)
        gap = pos[i - 1] - pos[i] - p["car_length"]
        if gap <= p["B_st"]:
            v_opt, slope = 0.0, 0.0
        elif gap >= p["B_go"]:
            v_opt, slope = p["v_max"], 0.0
        else:
            v_opt, slope = p["ov_slope"] * (gap - p["B_st"]), p["ov_slope"]
        raw[i] = p["k_b"] * (v_opt - vel[i]) + p["k_p"] * (vel[i - 1] - vel[i])
        dF[i, i - 1], dF[i, i] = p["k_b"] * slope, -p["k_b"] * slope
        dF[i, 5 + i] = -p["k_b"] - p["k_p"]
        dF[i, 5 + i - 1] = p["k_p"]
    for i in range(5):
        if not lo <= raw[i] <= hi:
            dF[i] = 0.0
    # accelerations a_i = (F_i - F_r(v_i) - f_roll M g)/M + g_dtheta
    da = dF / M
    for i in range(5):
        da[i, 5 + i] -= dFr[i] / M
        da[i, n + 2] -= g
        da[i, n + 3] += 1.0
    if lo <= raw[0] <= hi:  # the lead realizes its command exactly
        da[0] = 0.0
        da[0, n + 1] = 1.0
    jx = np.zeros((n, n + 4))
    for i in range(5):
        jx[i, 5 + i] = 1.0  # der(p_i) = v_i
    jx[5:] = da
    rows = {name: np.eye(n + 4)[k] for k, name in enumerate(CCC_STATES)}
    rows |= {f"a{i + 1}": da[i] for i in range(5)} | {f"F{i + 1}": dF[i] for i in range(5)}
    rows["headway"] = rows["p3"] - rows["p4"]
    outputs = [*CCC_STATES, *(f"a{i}" for i in range(1, 6)), *(f"F{i}" for i in range(1, 6)),
               "headway"]  # fmt: skip
    jy = np.array([rows[o] for o in outputs])
    return jx[:, :n], jx[:, n:], jy[:, :n], jy[:, n:]


def acc_abcd(p: dict[str, float], x: list[float], u: list[float]) -> tuple[np.ndarray, ...]:
    v = x[1]
    f_w = u[0]
    lo, hi = -p["c_d"] * p["m"] * p["g"], p["c_a"] * p["m"] * p["g"]
    dF = np.array([0.0, 0.0, 0.0, 1.0 if lo <= f_w <= hi else 0.0, 0.0])  # d F/d[p v z F_w vl]
    da = dF / p["m"]
    da[1] -= (p["f1"] + 2.0 * p["f2"] * v) / p["m"]
    dz = np.array([0.0, -1.0, 0.0, 0.0, 1.0])
    e = np.eye(5)
    jx = np.array([e[1], da, dz])
    jy = np.array([e[0], e[1], e[2], da, dz, dF])
    return jx[:, :3], jx[:, 3:], jy[:, :3], jy[:, 3:]


def cases() -> list[tuple[str, str, list[float], list[float]]]:
    out = [("ccc", name, x, u) for name, (x, u) in CCC_POINTS.items()]
    return out + [("acc", name, x, u) for name, (x, u) in ACC_POINTS.items()]


each_case = pytest.mark.parametrize(("problem", "name", "x", "u"), cases(),
                                    ids=[f"{c[0]}-{c[1]}" for c in cases()])  # fmt: skip
each_version = pytest.mark.parametrize("version", VERSIONS)


# ------------------------------------------------------------------------------------------
# The NonlinearIOSystem
# ------------------------------------------------------------------------------------------


def test_signals_are_the_bindings_names(systems: dict[tuple[str, int], Any], ccc: Any) -> None:
    system = systems["ccc", 2]
    assert list(system.state_labels) == CCC_STATES
    assert list(system.input_labels) == CCC_INPUTS  # controlled, then exogenous
    assert list(system.output_labels) == list(ccc.measurement_names)
    assert system.params == ccc.start_values(ccc.load_scenario())
    acc_system = systems["acc", 3]
    assert list(acc_system.state_labels) == ["p", "v", "z"]
    assert list(acc_system.input_labels) == ["F_w", "v_lead"]


@each_case
@each_version
def test_updfcn_and_outfcn_are_the_model_equations(
    systems: dict[tuple[str, int], Any], problem: str, name: str, x: list[float],
    u: list[float], version: int,
) -> None:  # fmt: skip
    """dx/dt and y against the equations written out here (values, not derivatives)."""
    system = systems[problem, version]
    p = system.params
    dx = system.dynamics(0.0, x, u)
    y = system.output(0.0, x, u)
    if problem == "acc":
        force = min(max(u[0], -p["c_d"] * p["m"] * p["g"]), p["c_a"] * p["m"] * p["g"])
        accel = (force - p["f0"] - p["f1"] * x[1] - p["f2"] * x[1] ** 2) / p["m"]
        assert relative_error(dx, [x[1], accel, u[1] - x[1]]) <= 1e-13
        assert relative_error(y, [*x, accel, u[1] - x[1], force]) <= 1e-13
    else:
        assert relative_error(dx[:5], x[5:]) == 0.0
        assert relative_error(y[:10], x) == 0.0
        assert relative_error(dx[5:], y[10:15]) == 0.0  # der(v_i) = a_i
        assert y[20] == pytest.approx(x[2] - x[3] - p["car_length"], abs=1e-12)


@each_case
@each_version
def test_linearization_against_finite_differences_and_analytic(
    systems: dict[tuple[str, int], Any], problem: str, name: str, x: list[float],
    u: list[float], version: int,
) -> None:  # fmt: skip
    system = systems[problem, version]
    lin = fmu_linearize(system, x, u)
    fd = control.linearize(system, x, u, eps=FD_EPS)  # python-control's forward differences
    analytic = (ccc_abcd if problem == "ccc" else acc_abcd)(system.params, x, u)
    # A forward difference's rounding error: about eps_machine |f| / eps per row of f.
    rows = {"A": system.dynamics(0.0, x, u), "C": system.output(0.0, x, u)}
    rows["B"], rows["D"] = rows["A"], rows["C"]
    for k, matrix in enumerate("ABCD"):
        got = getattr(lin, matrix)
        rounding = 10.0 * np.finfo(float).eps * np.abs(rows[matrix])[:, None] / FD_EPS
        bound = 1e-7 * np.maximum(1.0, np.abs(got)) + rounding
        assert np.all(np.abs(got - getattr(fd, matrix)) <= bound), matrix
        assert relative_error(got, analytic[k]) <= 1e-12, matrix
    assert list(lin.state_labels) == list(system.state_labels)
    assert list(lin.input_labels) == list(system.input_labels)
    assert list(lin.output_labels) == list(system.output_labels)


def test_linearize_by_binding_and_by_name(ccc: Any) -> None:
    scenario = ccc.load_scenario()
    x, u = CCC_POINTS["ramp"]
    by_name = linearize(
        ccc, scenario, dict(zip(CCC_STATES, x, strict=True)), dict(zip(CCC_INPUTS, u, strict=True))
    )
    by_order = linearize(ccc, scenario, x, u, fmi_version=3)
    for matrix in "ABCD":
        assert np.array_equal(getattr(by_name, matrix), getattr(by_order, matrix))
    expected = ccc_abcd(ccc.start_values(scenario), x, u)
    assert relative_error(by_name.A, expected[0]) <= 1e-12


def test_params_reinitialize_the_fmu(systems: dict[tuple[str, int], Any]) -> None:
    system = systems["acc", 2]
    x, u = ACC_POINTS["cruise"]
    heavy = system.params | {"m": 3300.0}
    slow = system.dynamics(0.0, x, u, params=heavy)
    base = system.dynamics(0.0, x, u)
    assert slow[1] == pytest.approx(base[1] / 2.0, rel=1e-13)
    lin = fmu_linearize(system, x, u, params={"m": 3300.0})
    assert lin.B[1, 0] == pytest.approx(1.0 / 3300.0, rel=1e-13)
    assert fmu_linearize(system, x, u).B[1, 0] == pytest.approx(1.0 / 1650.0, rel=1e-13)


def test_bad_points_are_refused(systems: dict[tuple[str, int], Any]) -> None:
    system = systems["acc", 2]
    with pytest.raises(ConfigError, match="missing z"):
        fmu_linearize(system, {"p": 0.0, "v": 1.0}, [0.0, 1.0])
    with pytest.raises(ConfigError, match="3 values expected"):
        fmu_linearize(system, [0.0, 1.0], [0.0, 1.0])
    with pytest.raises(ConfigError, match="finite"):
        as_vector([math.nan], ["x"], "x0")
    plain = control.nlsys(lambda t, x, u, params: -x, None, states=1, inputs=0)
    with pytest.raises(ConfigError, match="not made by fmu_system"):
        fmu_linearize(plain, [0.0], [])


# ------------------------------------------------------------------------------------------
# Simulation: input_output_response against the co-simulation FMU
# ------------------------------------------------------------------------------------------

SEGMENTS = {  # (duration [s], constant inputs) applied in turn from the initial state
    "ccc": [(1.0, [800.0, 0.5, 0.015, 0.0]), (1.0, [-1200.0, -0.8, 0.03, 0.4]),
            (1.0, [300.0, 0.2, 0.02, -0.3]), (1.0, [0.0, 0.0, 0.015, 0.0])],
    "acc": [(1.0, [1500.0, 14.0]), (1.0, [-2500.0, 18.0]), (1.0, [500.0, 10.0]),
            (1.0, [0.0, 13.89])],
}  # fmt: skip
STATE_PARAMETERS = {
    "ccc": [*(f"p0_{i}" for i in range(1, 6)), *(f"v0_{i}" for i in range(1, 6))],
    "acc": ["p_init", "v_init", "z_init"],
}
H = 0.02


def cosimulate(binding: Any, version: int, x0: list[float]) -> np.ndarray:
    """States after every step of H over the segments, inputs held (zero-order hold)."""
    scenario = binding.load_scenario()
    problem = binding.name
    values = binding.start_values(scenario) | dict(zip(STATE_PARAMETERS[problem], x0, strict=True))
    states = [*CCC_STATES] if problem == "ccc" else ["p", "v", "z"]
    rows = [x0]
    with FmuSlave(plant_fmu(binding, version)) as slave:
        slave.initialize(values)
        inputs = slave.inputs([*binding.input_names, *binding.exogenous_names])
        out = slave.outputs(states)
        for duration, u in SEGMENTS[problem]:
            inputs.values[:] = u
            inputs.write()
            for _ in range(round(duration / H)):
                slave.step(H)
                rows.append(out.read().tolist())
    return np.array(rows)


@pytest.mark.parametrize("problem", ["ccc", "acc"])
@each_version
def test_input_output_response_agrees_with_cosimulation(
    systems: dict[tuple[str, int], Any], ccc: Any, acc: Any, problem: str, version: int
) -> None:
    binding = ccc if problem == "ccc" else acc
    x0 = CCC_POINTS["ramp"][0] if problem == "ccc" else ACC_POINTS["cruise"][0]
    system = systems[problem, version]
    pieces, x = [np.array(x0)[:, None]], np.array(x0)
    for duration, u in SEGMENTS[problem]:
        t = np.linspace(0.0, duration, round(duration / H) + 1)
        response = control.input_output_response(
            system, t, np.tile(np.array(u)[:, None], len(t)), x,
            solve_ivp_kwargs={"rtol": 1e-11, "atol": 1e-10},
        )  # fmt: skip
        pieces.append(response.states[:, 1:])
        x = response.states[:, -1]
        # The outputs are the measurements, evaluated on the trajectory.
        assert response.outputs.shape == (len(binding.measurement_names), len(t))
    me = np.concatenate(pieces, axis=1).T
    cs = cosimulate(binding, version, list(x0))
    assert me.shape == cs.shape == (201, len(x0))
    assert np.max(np.abs(me - cs)) <= 1e-8  # m and m/s over 4 s (measured: 3.4e-10)
    assert np.max(np.abs(cs[-1] - cs[0])) > 1.0  # something happened


# ------------------------------------------------------------------------------------------
# Operating points
# ------------------------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore:number of constraints")
def test_acc_operating_point_closed_form_and_python_control(
    acc: Any, systems: dict[tuple[str, int], Any]
) -> None:
    scenario = acc.load_scenario()
    p = acc.start_values(scenario)
    x, u = operating_point(acc, scenario, [0.0, 25.0, 80.0], [0.0, 13.89], free=("v", "F_w"),
                           steady=("v", "z"))  # fmt: skip
    v = 13.89
    assert x == {"p": 0.0, "v": pytest.approx(v, abs=1e-12), "z": 80.0}
    assert u["F_w"] == pytest.approx(p["f0"] + p["f1"] * v + p["f2"] * v * v, rel=1e-12)
    assert u["v_lead"] == 13.89
    # python-control's own solver (scipy, finite differences): states p, z and the lead's
    # speed fixed, der(v) = der(z) = 0.
    found = control.find_operating_point(
        systems["acc", 2], [0.0, 25.0, 80.0], [0.0, 13.89], ix=[0, 2], iu=[1], idx=[1, 2]
    )
    assert found.states[1] == pytest.approx(x["v"], abs=1e-8)
    assert found.inputs[0] == pytest.approx(u["F_w"], rel=1e-8)


def test_operating_point_refuses_unknown_names(
    acc: Any, systems: dict[tuple[str, int], Any]
) -> None:
    scenario = acc.load_scenario()
    system = systems["acc", 2]
    with pytest.raises(ConfigError, match="unknown speed"):
        operating_point(acc, scenario, [0, 20, 100], [0, 13.89], free=("speed",), system=system)
    with pytest.raises(ConfigError, match="unknown a"):
        operating_point(acc, scenario, [0, 20, 100], [0, 13.89], free=("v",), steady=("a",),
                        system=system)  # fmt: skip


def test_start_values_are_the_scenario_s(ccc: Any) -> None:
    """A scenario with another plant gives a system with its parameters."""
    scenario = ccc.load_scenario()
    other = dataclasses.replace(scenario, plant=scenario.plant.replace(k_p=1234.0))
    system = nonlinear_system(ccc, other)
    assert system.params["k_p"] == 1234.0
    lin = fmu_linearize(system, *CCC_POINTS["ramp"])
    assert lin.A[6, 5] == pytest.approx(1234.0 / other.plant.M, rel=1e-14)
    system.updfcn.__self__.close()


@each_version
def test_model_exchange_errors_go_through_the_status_check(
    systems: dict[tuple[str, int], Any], version: int
) -> None:
    """A non-finite state is refused by the FMU (Error) and reported with its log; a
    model-exchange instance has no doStep; the instance stays usable."""
    system = systems["acc", version]
    x, u = ACC_POINTS["cruise"]
    with pytest.raises(FmuStepError, match="setContinuousStates"):
        system.dynamics(0.0, [0.0, math.inf, 100.0], u)
    with pytest.raises(FmuError, match="no doStep"):
        system.updfcn.__self__.model.step(0.02)
    assert system.dynamics(0.0, x, u)[0] == x[1]
