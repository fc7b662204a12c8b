"""The adaptive-cruise-control problem on its binding: the barrier, CLF and model against
closed forms, the robust rows against hand-computed bounds, and the published case run on the
ACCPlant FMU (LBSC keeps h >= 0; the nominal CBF-CLF-QP, misled by the stated mismatch, does not)."""

from __future__ import annotations

import numpy as np
import pytest

from lbsc_fmi.binding import load_problem, plant_fmu
from lbsc_fmi.control.affine import ControlAffineProblem
from lbsc_fmi.control.constraints import ErrorBound
from lbsc_fmi.control.problem import model_error
from lbsc_fmi.experiments import simulate
from lbsc_fmi.master.truth import barrier_values
from lbsc_fmi.problems.acc.plant import ACC_OUTPUTS

ACC = load_problem("acc")
SCENARIO = ACC.load_scenario()
S = SCENARIO.settings


def _outputs(p=0.0, v=20.0, z=60.0, a=0.0, v_lead=13.89, force=0.0) -> np.ndarray:
    values = {"p": p, "v": v, "z": z, "a": a, "z_dot": v_lead - v, "F": force}
    return np.array([values[name] for name in ACC_OUTPUTS])


def test_binding_fits_its_fmu_and_loads_the_published_case():
    for version in (2, 3):
        assert plant_fmu(ACC, version).is_file()
    assert SCENARIO.duration == 30.0 and SCENARIO.exogenous["v_lead"].value == 13.89
    start = ACC.start_values(SCENARIO)
    assert (start["m"], start["v_init"], start["z_init"]) == (1650.0, 20.0, 100.0)
    assert S["desired_speed"] == 24.0 and S["time_headway"] == 1.8


def test_barrier_clf_and_model_match_closed_forms():
    problem = ACC.control_problem(SCENARIO)
    y = _outputs(v=22.0, z=50.0, v_lead=15.0)
    x = problem.state(y)
    assert x.tolist() == [0.0, 22.0, 50.0, 15.0]
    brake = S["c_d"] * S["g"]
    h = 50.0 - S["time_headway"] * 22.0 - (15.0 - 22.0) ** 2 / (2 * brake)
    assert problem.barriers[0].h(x) == pytest.approx(h, rel=1e-15)
    assert problem.clf.V(x) == pytest.approx((22.0 - 24.0) ** 2)
    model = problem.model(y)
    m, (f0, f1, f2) = S["nominal_m"], (S["nominal_f0"], S["nominal_f1"], S["nominal_f2"])
    np.testing.assert_allclose(model.f, [22.0, -(f0 + f1 * 22 + f2 * 22**2) / m, -7.0, 0.0])
    np.testing.assert_allclose(model.g[:, 0], [0.0, 1.0 / m, 0.0, 0.0])
    # the closed-form Jacobian against the base class's central differences
    np.testing.assert_allclose(
        model.f_jacobian, ControlAffineProblem.f_jacobian(problem, x), rtol=1e-7, atol=1e-9
    )


def test_barrier_row_is_robust_to_the_lead_and_the_learned_error():
    """Row: -(L_f h + L_g h u + mu dh/dv - c sigma |dh/dv| - a_max |dh/dv0| + alpha h) <= slack."""
    problem = ACC.control_problem(SCENARIO)
    y = _outputs(v=22.0, z=50.0, v_lead=15.0)
    x, model = problem.state(y), problem.model(y)
    brake = S["c_d"] * S["g"]
    dh_dv, dh_dv0 = -S["time_headway"] + (15.0 - 22.0) / brake, -(15.0 - 22.0) / brake
    lf_h = dh_dv * model.f[1] + model.f[2]
    h = float(problem.barriers[0].h(x))
    mu, sigma, c = 0.3, 0.05, 3.0
    row = problem.barriers[0].row(x, model, ErrorBound([mu], [sigma], c))
    expected_b = -(
        lf_h + mu * dh_dv - c * sigma * abs(dh_dv) - S["lead_accel_max"] * abs(dh_dv0)
        + SCENARIO.design.cbf_alpha1 * h
    )  # fmt: skip
    assert pytest.approx([-dh_dv / S["nominal_m"]], rel=1e-12) == row.A
    assert row.b == pytest.approx(expected_b, rel=1e-12)


def test_model_error_of_the_true_plant_is_the_stated_mismatch():
    """With the nominal model believing 3x the published resistance, the measured error of
    v' is (F_r,believed(v) - F_r,true(v)) / m, whatever the force."""
    problem = ACC.control_problem(SCENARIO)
    v, u, m = 20.0, 1200.0, 1650.0
    true_a = (u - (0.1 + 5.0 * v + 0.25 * v * v)) / m
    y = _outputs(v=v, a=true_a, force=u)
    error = model_error(problem, problem.model(y), y, np.array([u]))
    believed = S["nominal_f0"] + S["nominal_f1"] * v + S["nominal_f2"] * v * v
    assert error[0] == pytest.approx((believed - (0.1 + 5.0 * v + 0.25 * v * v)) / m, rel=1e-12)


@pytest.fixture(scope="module")
def published_runs():
    return {name: simulate(SCENARIO, name, problem=ACC) for name in ("lbsc", "cbf-clf-qp")}


def test_lbsc_keeps_the_barrier_on_the_published_case(published_runs):
    result, summary = published_runs["lbsc"]
    problem = ACC.control_problem(SCENARIO)
    h = barrier_values(ACC, problem, result.trajectory)["h"]
    assert result.completed and h.min() >= 0.0 and summary.safety_violation_steps == 0
    # it follows the lead at the barrier's distance: T_h v0 + 0 (no closing speed)
    assert result.trajectory["z"][-1] == pytest.approx(S["time_headway"] * 13.89, abs=0.2)
    assert summary.gp_coverage["ego"] >= 0.95


def test_nominal_cbf_clf_qp_is_misled_by_the_mismatch(published_runs):
    result, summary = published_runs["cbf-clf-qp"]
    h = barrier_values(ACC, ACC.control_problem(SCENARIO), result.trajectory)["h"]
    assert result.completed and h.min() < -0.05 and summary.safety_violation_steps > 100


def test_the_safety_quantity_is_the_barrier_on_the_true_state(published_runs):
    """ACC plots and summarizes ``true_h``: h of the true state, not the controller's h."""
    result, summary = published_runs["cbf-clf-qp"]
    h = barrier_values(ACC, ACC.control_problem(SCENARIO), result.trajectory)["h"]
    assert summary.ranges["true_h"].min == pytest.approx(float(h.min()), rel=0, abs=0)
    assert summary.ranges["true_h"].min < 0.0 < summary.ranges["true_h"].max
