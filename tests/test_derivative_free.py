"""Learning from what an FMU outputs: the cart of tests/data/cart/ outputs only its position
and speed (no acceleration), and its problem learns the channel ``cart`` from consecutive
samples (``channel_targets = {"cart": "difference"}``, :mod:`lbsc_fmi.control.targets`).
Pushed toward the wall by a tailwind the controller does not know, the nominal CBF-CLF-QP
hits the wall; lbsc learns the push and stops short of it, its GP band covering the true
error (GP-COV) on the run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cart_fmu import build_cart

from lbsc_fmi.binding import load_problem
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.control.targets import differenced_channels, midpoint_target
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.master.truth import band_coverage, barrier_values
from lbsc_fmi.scenario.files import read_scenario_data
from lbsc_fmi.settings import RunSettings

TRUE_DRAG, MASS, NOMINAL_DRAG = 2.0, 10.0, 1.0


@pytest.fixture(scope="module")
def cart(tmp_path_factory) -> Path:
    return build_cart(tmp_path_factory.mktemp("cart") / "cart")


@pytest.fixture(scope="module")
def tailwind(cart):
    """push.toml with a tailwind ramping to 15 N from t = 1 s, for 20 s."""
    binding = load_problem(str(cart / "problem.py"))
    data = read_scenario_data(cart / "scenarios" / "push.toml")
    data["duration"] = 20.0
    data["exogenous"]["wind"] = {
        "kind": "segments",
        "value": 0.0,
        "segments": [{"kind": "ramp", "start": 1.0, "target": 15.0, "rate": 5.0}],
    }
    return binding, binding.scenario_from_dict(data)


def true_error(v: np.ndarray, wind: np.ndarray) -> np.ndarray:
    """The cart's acceleration error against the believed model (the FMU's equations)."""
    return (-(TRUE_DRAG - NOMINAL_DRAG) * v * np.abs(v) + wind) / MASS


@pytest.fixture(scope="module")
def runs(tailwind):
    binding, scenario = tailwind
    out = {}
    for name in ("cbf-clf-qp", "lbsc"):
        out[name] = run_episode(
            scenario, make_controller(name, scenario), problem=binding,
            settings=RunSettings(problem=binding),
        )  # fmt: skip
    return out


def test_lbsc_learns_without_a_derivative_output_and_keeps_the_wall(tailwind, runs) -> None:
    binding, scenario = tailwind
    problem = binding.control_problem(scenario)
    assert "a" not in binding.measurement_names and len(binding.measurement_names) == 2
    assert differenced_channels(problem) == (0,)
    h = {
        name: barrier_values(binding, problem, run.trajectory)["h_wall"]
        for name, run in runs.items()
    }
    assert all(run.completed for run in runs.values())
    assert h["cbf-clf-qp"].min() < -0.5  # the nominal model does not know the tailwind
    assert h["lbsc"].min() >= 0.0
    traj = runs["lbsc"].trajectory
    # what it learned: the push, up to the band (GP-COV's rule at the catalogue's delta 0.05)
    assert band_coverage(traj, scenario.design.gp.c_delta)["cart"] >= 0.95
    late = traj["time"] > 8.0
    np.testing.assert_allclose(traj["mu_cart"][late], traj["error_cart"][late], atol=0.05)
    assert np.max(np.abs(traj["error_cart"][late])) > 1.0  # a real error was learned


def test_the_recorded_true_error_is_the_fmus(tailwind, runs) -> None:
    """The record's error column (central differences of the true speed) against the FMU's
    own equations at t_k, second order: the wind is held over each step like the force, so
    the two steps' mean is the error under the mean of the two winds."""
    traj = runs["lbsc"].trajectory
    wind = traj["wind"]
    held = np.concatenate([[wind[0]], 0.5 * (wind[:-1] + wind[1:])])
    inner = slice(2, -2)  # one-sided at the ends
    off = np.abs(traj["error_cart"] - true_error(traj["v"], held))[inner]
    # where the force jumps at t_k the speed has a kink there, and the central difference of
    # a kink is first order in the jump: the steps on both sides of such a jump are left out
    jump = np.abs(np.diff(traj["F"], prepend=traj["F"][0]))
    smooth = (np.maximum(jump, np.roll(jump, -1)) < 0.5)[inner]
    assert smooth.sum() > 0.8 * smooth.size
    assert np.max(off[smooth]) < 1e-4 and np.max(off) < 3e-3
    # against the error under this step's wind alone it is off by half the wind's step
    # change on the ramp (5 N/s * 0.02 s / 2 / 10 kg)
    now = np.abs(traj["error_cart"] - true_error(traj["v"], wind))[inner]
    assert 4e-3 < now[smooth].max() < 6e-3


def test_the_midpoint_pairing_is_the_better_estimator(tailwind, runs) -> None:
    """Measured on the run: the difference quotient over [t_{k-1}, t_k) paired with the
    midpoint (what lbsc learns) is an order of magnitude closer to the true error there than
    the same quotient paired with (t_k, y_k)."""
    binding, scenario = tailwind
    problem = binding.control_problem(scenario)
    traj = runs["lbsc"].trajectory
    y = np.column_stack([traj["x"], traj["v"]])
    t, u, wind = traj["time"], traj["F"], traj["wind"]
    mid_err, end_err = [], []
    for k in range(1, traj.n):
        target, _ = midpoint_target(problem, t[k - 1], y[k - 1], t[k], y[k], u[k - 1 : k])
        v_mid = 0.5 * (y[k - 1, 1] + y[k, 1])
        mid_err.append(target[0] - true_error(np.array(v_mid), wind[k - 1]))
        end_err.append(target[0] - true_error(np.array(y[k, 1]), wind[k - 1]))
    mid, end = np.abs(mid_err).max(), np.abs(end_err).max()
    assert mid < 1e-3 and end > 5.0 * mid, (mid, end)


def test_a_bad_channel_target_is_named(tailwind) -> None:
    binding, scenario = tailwind
    problem = binding.control_problem(scenario)
    problem.channel_targets = {"cart": "spline"}
    with pytest.raises(ConfigError, match=r"channel_targets.cart: 'spline' is not one of"):
        differenced_channels(problem)
    problem.channel_targets = {"wheel": "difference"}
    with pytest.raises(ConfigError, match=r"channel_targets: 'wheel' is not a learned channel"):
        differenced_channels(problem)
