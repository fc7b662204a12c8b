"""The published CBF-CLF-Helper ACC demo (verification/acc/scenarios/cbf-clf-helper.toml)
against an independent closed-loop model of that demo: SciPy's DOP853 at tight tolerances for
the plant, each step's QP solved in closed form from the demo's own statement

    minimize (u - F_r(v))^2 / m^2 + 0.01 delta^2
    s.t.     LfV + LgV u + 5 V <= delta,   Lfh + Lgh u + 5 h >= 0,   -c_d m g <= u <= c_a m g

(a convex scalar problem: the minimizer of the smooth branch, clipped to the interval the
barrier and the bounds leave). None of lbsc-fmi's code is used by the model."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lbsc_fmi.binding import load_problem
from lbsc_fmi.cli import main
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.settings import RunSettings

SCENARIO = Path(__file__).resolve().parent.parent / "verification/acc/scenarios/cbf-clf-helper.toml"
# the demo's parameters (CBF-CLF-Helper, demos/run_cbf_clf_simulation_acc.m)
M, G, F0, F1, F2, CA, CD, T_H, V0, VD = 1650.0, 9.81, 0.1, 5.0, 0.25, 0.3, 0.3, 1.8, 14.0, 24.0
DT, STEPS, X0 = 0.02, 1000, (0.0, 20.0, 100.0)


def resistance(v: float) -> float:
    return F0 + F1 * v + F2 * v * v


def demo_input(v: float, z: float, u_ref_of: str = "F_r") -> float:
    """The demo's QP at (v, z), in closed form."""
    fr = resistance(v)
    u_ref = fr if u_ref_of == "F_r" else 0.0
    # CLF V = (v - vd)^2: row a u + b <= delta
    a = 2.0 * (v - VD) / M
    b = 2.0 * (v - VD) * (-fr / M) + 5.0 * (v - VD) ** 2
    # CBF h = z - T v - (v0 - v)^2 / (2 c_d g): Lfh + Lgh u + 5 h >= 0
    dh_dv = -T_H + (V0 - v) / (CD * G)
    h = z - T_H * v - 0.5 * (V0 - v) ** 2 / (CD * G)
    lfh = dh_dv * (-fr / M) + (V0 - v)
    lgh = dh_dv / M
    lo, hi = -CD * M * G, CA * M * G
    bound = (-lfh - 5.0 * h) / lgh
    if lgh > 0.0:
        lo = max(lo, bound)
    else:
        hi = min(hi, bound)
    assert lo <= hi, "the demo's QP is infeasible here"
    w_u, w_s = 1.0 / M**2, 0.01
    # where the CLF row holds at u_ref, u_ref; else the smooth branch's minimizer (it lies
    # where the row is violated)
    smooth = (w_u * u_ref - w_s * a * b) / (w_u + w_s * a * a)
    u = u_ref if a * u_ref + b <= 0.0 else smooth
    return min(max(u, lo), hi)


def demo_run(u_ref_of: str = "F_r") -> tuple[np.ndarray, np.ndarray]:
    """States (p, v, z) at t_k and the input held over [t_k, t_k+1), k < STEPS."""
    x = np.array(X0)
    states, inputs = [], []
    for _ in range(STEPS):
        u = demo_input(float(x[1]), float(x[2]), u_ref_of)
        states.append(x.copy())
        inputs.append(u)

        def rhs(_t: float, s: np.ndarray, u: float = u) -> list[float]:
            return [s[1], (u - resistance(s[1])) / M, V0 - s[1]]

        sol = solve_ivp(rhs, (0.0, DT), x, method="DOP853", rtol=1e-13, atol=1e-13)
        x = sol.y[:, -1]
    return np.array(states), np.array(inputs)


@pytest.fixture(scope="module")
def demo() -> tuple[np.ndarray, np.ndarray]:
    return demo_run()


@pytest.mark.parametrize("core", ["compiled", "reference"])
def test_shipped_demo_matches_the_independent_model(demo, core: str) -> None:
    binding = load_problem("acc")
    scenario = binding.load_scenario(SCENARIO)
    run = run_episode(
        scenario,
        make_controller("cbf-clf-qp", scenario, core=core),
        settings=RunSettings(problem="acc", core=core),
    )
    assert run.completed and run.trajectory.n == STEPS
    traj = run.trajectory
    states, inputs = demo
    for j, name in enumerate(("p", "v", "z")):
        error = np.max(np.abs(traj[name] - states[:, j]))
        assert error <= 1e-9, (name, error)
    assert np.max(np.abs(traj["F_w"] - inputs)) <= 1e-9 * CA * M * G
    np.testing.assert_array_equal(traj["u_ref_F_w"], [resistance(v) for v in traj["v"]])
    # the demo's behaviour: the car slows to the lead's 14 m/s and the barrier holds
    assert abs(traj["v"][-1] - V0) < 0.5
    assert np.min(traj["h"]) > -1e-6


def test_the_comparison_can_fail(demo) -> None:
    """Without the reference input (lbsc-fmi's former cost) the demo moves by far more."""
    states, inputs = demo
    plain, plain_inputs = demo_run(u_ref_of="zero")
    assert np.max(np.abs(plain[:, 1] - states[:, 1])) > 1e-2
    assert np.max(np.abs(plain_inputs - inputs)) > 100.0


def test_simulate_runs_the_demo_for_20_s(tmp_path: Path, capsys) -> None:
    code = main(
        [
            "simulate",
            "--problem",
            "acc",
            "--controller",
            "cbf-clf-qp",
            "--scenario",
            str(SCENARIO),
            "--out",
            str(tmp_path / "run"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert math.isclose(float(_last_time(tmp_path / "run")), 20.0 - DT)


def _last_time(out: Path) -> str:
    csv = next(out.rglob("*.csv"))
    return csv.read_text().strip().splitlines()[-1].split(",")[0]


def test_stb_clf_does_not_fail_the_correct_peer_by_construction() -> None:
    """With the demo's finite slack weight the stability slack is positive on every free
    step (the QP trades it against the input cost, recorded in stability_traded); STB-CLF
    judges only the decay up to the slack there. The same record with the trade hidden (as a
    strictly prioritizing controller would have to explain it) fails."""
    from lbsc_fmi.verification.requirements.catalogue import load_catalogue
    from lbsc_fmi.verification.requirements.monitors import MonitorContext
    from lbsc_fmi.verification.requirements.monitors.stability import KINDS

    binding = load_problem("acc")
    scenario = binding.load_scenario(SCENARIO)
    run = run_episode(scenario, make_controller("cbf-clf-qp", scenario), problem=binding)
    traj = run.trajectory
    assert np.all(traj["stability_traded"] == 1.0)
    free = (traj["slack_stability"] > 1e-6) & (traj["safety_residual"] < -1e-6)
    assert free.sum() > 50  # a positive slack on free steps, by construction
    catalogue = load_catalogue(None, binding)
    (req,) = [r for r in catalogue.requirement if r.id == "STB-CLF"]
    clf_decay = next(k for k in KINDS if k.name == "clf_decay")
    params = req.params
    margin = clf_decay.monitor(params, MonitorContext(binding, scenario, traj, "STB-CLF"))
    assert margin is not None and margin >= 0.0
    traj.data[:, traj.index["stability_traded"]] = 0.0
    hidden = clf_decay.monitor(params, MonitorContext(binding, scenario, traj, "STB-CLF"))
    assert hidden is not None and hidden < 0.0
