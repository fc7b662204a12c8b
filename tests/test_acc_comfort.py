"""lbsc's acceleration level on ACC (design ``accel_max`` / ``decel_max``, issue 22): it holds
COMF-ACCEL's 2-s mean acceleration within ISO 15622's bound where the rate level alone does
not, the compiled and the Python rows decide alike, and a barrier still overrides it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.control.accel import acceleration_rows
from lbsc_fmi.control.lbsc import LbscController
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.master.summary import summarize
from lbsc_fmi.verification.requirements import monitors
from lbsc_fmi.verification.requirements.catalogue import load_catalogue

ACC = load_problem("acc")
SCENARIO = ACC.load_scenario()
REQ = {r.id: r for r in load_catalogue(None, ACC).requirement}
ACTIVE = -1e-6  # a barrier row within this of binding is active (COMF-ACCEL's tolerance)


def _with(scenario, **design):
    return dataclasses.replace(scenario, design=dataclasses.replace(scenario.design, **design))


def _run(scenario, core="compiled"):
    run = run_episode(scenario, make_controller("lbsc", scenario, core=core), problem=ACC)
    assert run.completed
    return run


def _predicted_acceleration(run, scenario) -> np.ndarray:
    """What the level bounds: the believed car's acceleration plus the GP's mean error."""
    s, t = scenario.settings, run.trajectory
    v = t["v"]
    resistance = s["nominal_f0"] + s["nominal_f1"] * v + s["nominal_f2"] * v * v
    return (t["F_w"] - resistance) / s["nominal_m"] + t["mu_ego"]


def _comf_accel(run, scenario) -> float:
    margin = monitors.margin(REQ["COMF-ACCEL"], run.trajectory, scenario, ACC)
    assert margin is not None
    return margin


def test_the_default_scenario_opts_in_and_lbsc_paper_ignores_it():
    design = SCENARIO.design
    assert (design.accel_max, design.decel_max) == (1.8, 3.5)
    assert make_controller("lbsc", SCENARIO).accel_max == 1.8
    assert make_controller("lbsc-paper", SCENARIO).accel_max is None


def test_the_level_holds_the_2s_mean_acceleration_where_the_rate_level_alone_does_not():
    # a lighter car than believed (1500 kg): the full force accelerates it at about 3 m/s2
    light = dataclasses.replace(SCENARIO, parameters={**SCENARIO.parameters, "m": 1500.0})
    without = _run(_with(light, accel_max=None, decel_max=None))
    assert _comf_accel(without, light) < -0.1  # measured: -0.16 m/s2 (-0.07 at 1650 kg)
    run = _run(light)
    assert _comf_accel(run, light) >= 0.0
    assert summarize(run, ACC).safety_violation_steps == 0
    # STB-CLF: the steps where the bound holds the car back are not free (the stability
    # slack is then positive by design, as where the rate level binds)
    stb = monitors.margin(REQ["STB-CLF"], run.trajectory, light, ACC)
    assert stb is not None and stb >= 0.0
    a = _predicted_acceleration(run, light)
    assert a.max() <= 1.8 * (1 + 1e-9)  # the rows hold (the barrier never asks for more)
    # the true acceleration follows within what the learned error lags
    assert run.trajectory["a"].max() < 2.0


def test_compiled_and_python_rows_decide_alike():
    scenario = _with(SCENARIO, decel_max=1.0)  # both bounds bind somewhere
    fast, ref = _run(scenario, "compiled"), _run(scenario, "reference")
    np.testing.assert_allclose(fast.trajectory["F_w"], ref.trajectory["F_w"], rtol=1e-9, atol=1e-6)
    assert np.array_equal(fast.trajectory["qp_status"], ref.trajectory["qp_status"])


def test_a_barrier_still_overrides_the_level():
    # a braking bound the barrier cannot live with: it must brake harder in the approach
    scenario = _with(SCENARIO, decel_max=0.3)
    run = _run(scenario)
    assert summarize(run, ACC).safety_violation_steps == 0
    a = _predicted_acceleration(run, scenario)
    beyond = a < -0.3 * (1 + 1e-6)
    assert beyond.sum() > 10  # the barrier took over ...
    assert np.all(run.trajectory["safety_residual"][beyond] >= ACTIVE)  # ... and only it


@pytest.mark.parametrize(("key", "value"), [("accel_max", -1.0), ("decel_max", float("nan"))])
def test_a_bad_bound_is_named(key, value):
    with pytest.raises(ConfigError, match=key):
        LbscController(**{key: value}).start(ACC.control_problem(SCENARIO))


def test_acceleration_rows_in_closed_form():
    # channel 0 is moved by the input (gain 1/2000 per N), channel 1 is not: rows for 0 only
    emap = [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    f, g, mu = [3.0, -0.25, 1.0, 0.5], [[0.0], [5e-4], [0.0], [0.0]], [0.1, -0.2]
    rows, offsets = acceleration_rows(emap, [(1.0, 1.8), (-1.0, 3.5)], f, g, mu)
    assert rows == [[1.0], [-1.0]]
    a0 = -0.25 + 0.1
    assert offsets == pytest.approx([(a0 - 1.8) / 5e-4, (-a0 - 3.5) / 5e-4], rel=1e-15)
    # the ACC model: F_w <= F_r(v) + m (accel_max - mu), and the braking side
    problem = ACC.control_problem(SCENARIO)
    y = np.array([0.0, 20.0, 80.0, 0.3, -1.0, 0.0])[: len(ACC.measurement_names)]
    model = problem.model(y)
    controller = LbscController(accel_max=1.8, decel_max=3.5).start(problem)
    rows, offsets = acceleration_rows(
        controller.error_rows_, controller.accel_bounds_, model.f.tolist(), model.g.tolist(), [0.2]
    )
    s = SCENARIO.settings
    mass, resistance = (
        s["nominal_m"],
        s["nominal_f0"] + s["nominal_f1"] * 20 + s["nominal_f2"] * 400,
    )
    assert rows == [[1.0], [-1.0]]
    assert -offsets[0] == pytest.approx(resistance + mass * (1.8 - 0.2), rel=1e-12)  # F_w <= ..
    assert offsets[1] == pytest.approx(resistance - mass * (0.2 + 3.5), rel=1e-12)  # F_w >= ..
