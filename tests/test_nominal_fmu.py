"""The user's own controller as an FMU in the loop, filtered by lbsc: a cruise control that
knows nothing of the car ahead (tests/data/nominal/speed_controller.py, built by pythonfmu)
is u_ref; lbsc as a pure safety filter (``clf_row = false``) keeps it where no barrier binds
and keeps the car behind the lead where the cruise control alone does not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from nominal_fmu import build_nominal

from lbsc_fmi.binding import load_problem
from lbsc_fmi.control.base import Decision, QpStatus
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.master.truth import barrier_values
from lbsc_fmi.scenario.files import read_scenario_data
from lbsc_fmi.settings import RunSettings

ROOT = Path(__file__).resolve().parent.parent
AMES = ROOT / "verification/acc/scenarios/ames2014.toml"


@pytest.fixture(scope="module")
def nominal_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_nominal(tmp_path_factory.mktemp("nominal"))


def filtered_scenario(fmu: Path, **design: object):
    """ames2014 (a lead at 13.89 m/s, the car at 20 m/s 100 m behind, a stated model
    mismatch) with the cruise control as u_ref and lbsc as a pure safety filter."""
    binding = load_problem("acc")
    data = read_scenario_data(AMES)
    data["duration"] = 40.0
    data["phases"] = []
    data["reference_input"] = {
        "kind": "fmu",
        "path": str(fmu),
        "inputs": {"speed": "v"},
        "outputs": {"F_w": "force"},
        "parameters": {"kp": 0.8, "v_set": 24.0},
    }
    for comfort in ("input_rate_max", "accel_max", "decel_max"):  # lbsc's comfort level
        data["design"].pop(comfort)
    data["design"].update({"clf_row": False, **design})
    return binding, binding.scenario_from_dict(data)


class PassThrough:
    """The cruise control alone: applies u_ref."""

    name = "nominal"

    def start(self, problem):
        self.problem = problem
        return self

    def step(self, t, y, u_ref=None):
        u = np.clip(u_ref, self.problem.u_min, self.problem.u_max)
        x = self.problem.state(y)
        return Decision(
            u=u, barrier_values=[float(b.h(x)) for b in self.problem.barriers], clf_value=0.0,
            slack_safety=np.nan, slack_stability=np.nan, safety_residual=np.nan, mu=[np.nan],
            sigma=[np.nan], qp_status=QpStatus.NO_QP, qp_time=0.0, u_ref=u_ref,
            stability_traded=False,
        )  # fmt: skip


def _min_true_h(binding, scenario, run) -> float:
    values = barrier_values(binding, binding.control_problem(scenario), run.trajectory)
    return float(np.min(values["h"]))


def test_the_cruise_control_alone_hits_the_lead(nominal_fmu) -> None:
    binding, scenario = filtered_scenario(nominal_fmu)
    run = run_episode(scenario, PassThrough(), problem=binding)
    assert run.completed
    traj = run.trajectory
    assert _min_true_h(binding, scenario, run) < -10.0  # far inside the unsafe set
    np.testing.assert_array_equal(traj["F_w"], np.clip(traj["u_ref_F_w"], -4855.95, 4855.95))
    # the FMU's law, from the measured speed (direct feedthrough: this step's v)
    v = traj["v"]
    law = 0.1 + 5.0 * v + 0.25 * v * v + 1650.0 * 0.8 * (24.0 - v)
    np.testing.assert_allclose(traj["u_ref_F_w"], np.clip(law, -4855.95, 4855.95), rtol=1e-12)


@pytest.mark.parametrize("core", ["compiled", "reference"])
def test_lbsc_filters_the_cruise_control(nominal_fmu, core: str) -> None:
    binding, scenario = filtered_scenario(nominal_fmu)
    run = run_episode(
        scenario,
        make_controller("lbsc", scenario, core=core),
        problem=binding,
        settings=RunSettings(problem="acc", core=core),
    )
    assert run.completed
    traj = run.trajectory
    assert _min_true_h(binding, scenario, run) >= -1e-6
    change = np.abs(traj["intervention_F_w"])
    span = 2 * 4855.95
    free = traj["safety_residual"] < -1e-6 * span  # no barrier binds
    assert free.sum() > 100 and (~free).sum() > 100  # both happen in this run
    assert np.max(change[free]) <= 1e-9 * span  # u = u_ref where no barrier binds
    assert np.max(change[~free]) > 100.0  # and the filter acts where one does
    np.testing.assert_array_equal(traj["intervention_F_w"], traj["F_w"] - traj["u_ref_F_w"])
    assert np.all(np.isnan(traj["slack_stability"]))  # no CLF row


def test_jacobi_coupling_reads_the_nominal_output_a_step_late(nominal_fmu) -> None:
    binding, scenario = filtered_scenario(nominal_fmu)
    jacobi = scenario.replace(coupling="jacobi", duration=4.0, phases=())
    run = run_episode(jacobi, PassThrough(), problem=binding)
    v = run.trajectory["v"]
    law = np.clip(0.1 + 5.0 * v + 0.25 * v * v + 1650.0 * 0.8 * (24.0 - v), -4855.95, 4855.95)
    u_ref = run.trajectory["u_ref_F_w"]
    np.testing.assert_allclose(u_ref[1:], law[:-1], rtol=1e-12)
    assert u_ref[0] == law[0]


def test_a_nominal_fmu_that_does_not_fit_is_named(nominal_fmu) -> None:
    binding = load_problem("acc")
    data = read_scenario_data(AMES)
    data["reference_input"] = {"kind": "fmu", "path": str(nominal_fmu), "outputs": {"F": "x"}}
    with pytest.raises(ConfigError, match=r"reference_input.outputs.F: not a controlled input"):
        binding.scenario_from_dict(data)
    data["reference_input"] = {
        "kind": "fmu",
        "path": str(nominal_fmu),
        "inputs": {"speed": "speed"},
        "outputs": {"F_w": "force"},
    }
    with pytest.raises(
        ConfigError, match=r"reference_input.inputs.speed: 'speed' is not a measure"
    ):
        binding.scenario_from_dict(data)
    data["reference_input"] = {"kind": "problem", "name": "cruise"}
    with pytest.raises(ConfigError, match=r"'cruise' is not a reference input of this problem"):
        binding.scenario_from_dict(data)
