"""``lbsc``: the paper's LBSC with a comfort level (input rate) between safety and stability.

Strict priorities safety > input rate > stability > input cost: the input moves by at most
``input_rate_max * h`` per step unless a barrier row needs more; ``lbsc-paper`` (the paper's
formulation) is pinned bit for bit in tests/test_paper_pinned.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.control.lbsc import LbscController
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.master.summary import summarize

CCC = load_problem("ccc")
ACC = load_problem("acc")
ACTIVE = -1e-6  # a safety row within this of binding is active (as STB-CLF's tolerance)


def _phase_tv(run, scenario, column: str) -> list[float]:
    t, u = run.trajectory["time"], run.trajectory[column]
    out = []
    for phase in scenario.episode_phases():
        inside = (t >= phase.start) & (t < phase.end)
        out.append(float(np.sum(np.abs(np.diff(u[inside])))))
    return out


@pytest.fixture(scope="module")
def paper_runs():
    scenario = CCC.load_scenario()
    return scenario, {
        name: run_episode(scenario, make_controller(name, scenario), problem=CCC)
        for name in ("lbsc", "lbsc-paper", "gpas")
    }


def test_the_input_moves_at_the_rate_unless_safety_needs_more(paper_runs) -> None:
    scenario, runs = paper_runs
    run = runs["lbsc"]
    assert run.completed
    step = scenario.design.input_rate_max * scenario.control_period
    du = np.abs(np.diff(run.trajectory["u4"]))
    faster = np.nonzero(du > step * (1 + 1e-9) + 1e-9)[0] + 1  # the step that moved faster
    residual = run.trajectory["safety_residual"]
    assert len(faster) > 0  # the paper scenario makes a barrier take over at times ...
    assert np.all(residual[faster] >= ACTIVE)  # ... and only then does u move faster
    assert du.max() < 0.2 * np.abs(np.diff(runs["lbsc-paper"].trajectory["u4"])).max()


def test_smooth_lbsc_keeps_safety_and_tracking_and_beats_gpas_smoothness(paper_runs) -> None:
    scenario, runs = paper_runs
    smooth, paper = summarize(runs["lbsc"], CCC), summarize(runs["lbsc-paper"], CCC)
    assert smooth.safety_violation_steps == 0 == paper.safety_violation_steps
    for mine, theirs in zip(smooth.phases, paper.phases, strict=True):
        # the tracking of each phase: within 0.15 m/s of the paper's (measured: +0.02, +0.14,
        # +0.08 m/s; the rate level converges more slowly, h2's V2V margin narrows the window)
        assert mine.mae <= theirs.mae + 0.15
    tv = {name: _phase_tv(run, scenario, "u4") for name, run in runs.items()}
    assert tv["lbsc"][2] < tv["gpas"][2] < tv["lbsc-paper"][2]  # phase 3 (70-100 s)
    assert tv["lbsc"][2] < 0.1 * tv["lbsc-paper"][2]


def test_the_rate_level_applies_to_the_acc_benchmark_too() -> None:
    scenario = ACC.load_scenario()
    run = run_episode(scenario, make_controller("lbsc", scenario), problem=ACC)
    assert summarize(run, ACC).safety_violation_steps == 0
    step = scenario.design.input_rate_max * scenario.control_period
    du = np.abs(np.diff(run.trajectory["F_w"]))
    faster = np.nonzero(du > step * (1 + 1e-9) + 1e-9)[0] + 1
    assert np.all(run.trajectory["safety_residual"][faster] >= ACTIVE)


def test_without_its_additions_lbsc_is_the_papers_formulation() -> None:
    import dataclasses

    scenario = CCC.load_scenario().replace(duration=4.0, phases=())
    design = dataclasses.replace(
        scenario.design,
        input_rate_max=None,
        clf_smoothing=None,
        barrier_margins={},
        gp=dataclasses.replace(scenario.design.gp, sensor_noise_aware=False),
    )
    plain = scenario.replace(design=design)
    a = run_episode(plain, make_controller("lbsc", plain), problem=CCC).trajectory["u4"]
    b = run_episode(plain, make_controller("lbsc-paper", plain), problem=CCC).trajectory["u4"]
    np.testing.assert_array_equal(a, b)


def test_the_smoothed_clf_row_stops_the_zig_zag(paper_runs) -> None:
    """The rate level alone still lets u4 reverse direction at every step as v4 crosses v_d
    (the CLF row's |L_sigma V| kink); the smoothed row does not (measured: 647 -> 111)."""
    import dataclasses

    scenario, runs = paper_runs
    kinked = scenario.replace(design=dataclasses.replace(scenario.design, clf_smoothing=None))
    sharp = run_episode(kinked, make_controller("lbsc", kinked), problem=CCC)

    def reversals(run) -> int:
        du = np.diff(run.trajectory["u4"])
        return int(np.sum(np.sign(du[1:]) * np.sign(du[:-1]) < 0))

    assert reversals(runs["lbsc"]) < 0.25 * reversals(sharp)
    assert _phase_tv(runs["lbsc"], scenario, "u4")[0] < 0.2 * _phase_tv(sharp, scenario, "u4")[0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"input_rate_max": -1.0, "period": 0.02}, "input_rate_max"),
        ({"input_rate_max": float("nan"), "period": 0.02}, "input_rate_max"),
        ({"input_rate_max": 4000.0}, "period"),
        ({"clf_smoothing": 0.0}, "clf_smoothing"),
        ({"barrier_margins": {"h9": 1.0}}, "barrier_margins"),
        ({"barrier_margins": {"h2": -1.0}}, "barrier_margins"),
        ({"input_delay": 2}, "input_delay"),
    ],
)
def test_a_bad_rate_is_named(kwargs, match) -> None:
    problem = CCC.control_problem(CCC.load_scenario())
    with pytest.raises(ConfigError, match=match):
        LbscController(**kwargs).start(problem)


def test_the_scenario_file_validates_the_rate(tmp_path) -> None:
    text = CCC.default_scenario.read_text().replace(
        "input_rate_max = 4000.0", "input_rate_max = -5.0"
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="input_rate_max"):
        CCC.load_scenario(path)


def test_the_v2v_margin_keeps_the_true_headway_inside_by_it(paper_runs) -> None:
    scenario, runs = paper_runs
    margin = scenario.design.barrier_margins["h2"]
    problem = CCC.control_problem(scenario)
    from lbsc_fmi.master.truth import true_barrier_columns

    smooth = true_barrier_columns(CCC, problem, runs["lbsc"].trajectory)["true_h2"]
    paper = true_barrier_columns(CCC, problem, runs["lbsc-paper"].trajectory)["true_h2"]
    assert paper.min() < margin  # the paper's LBSC uses the whole window ...
    assert smooth.min() >= margin - 0.05  # ... lbsc keeps the margin (sampling: 5 cm)


def test_the_noise_floor_is_the_closed_form_for_car_4() -> None:
    """Car 4's target is a4 - f4(v4) - u4 / M: position noise does not enter, acceleration
    noise enters one to one, velocity noise through the drag slope c1 + 2 c2 v4."""
    from lbsc_fmi.control.learning import propagated_noise
    from lbsc_fmi.scenario.sensors import Sensors

    scenario = CCC.load_scenario()
    noisy = scenario.replace(
        sensors=Sensors(position_noise=0.3, velocity_noise=0.05, acceleration_noise=0.1, seed=1)
    )
    problem = CCC.control_problem(noisy)
    y0 = initial_outputs(CCC, noisy)
    floor = propagated_noise(problem, y0, problem.measurement_noise)
    nominal = noisy.nominal
    v4 = y0[CCC.measurement_names.index("v4")]
    slope = (nominal.f1 + 2.0 * nominal.f2 * v4) / noisy.plant.M
    expected_car4 = 0.1**2 + (slope * 0.05) ** 2
    assert floor[0] == pytest.approx(expected_car4, rel=1e-5)
    assert floor[1] > 0.1**2  # car 3's also carries the headway's position noise
    exact = CCC.control_problem(scenario)
    assert np.all(propagated_noise(exact, y0, exact.measurement_noise) == 0.0)


@pytest.mark.parametrize("c", [-3.0, -0.1, 0.0, 0.05, 2.0])
def test_the_smoothed_worst_case_is_within_the_width_of_the_exact_one(c) -> None:
    from lbsc_fmi.control.constraints import ErrorBound

    bound = ErrorBound([0.4], [0.25], 3.0)
    exact = bound.worst([c], 1.0)
    assert exact == pytest.approx(c * 0.4 + 3.0 * abs(c) * 0.25)
    for s in (0.01, 0.2, 1.0):
        smooth = bound.worst([c], 1.0, s)
        size = abs(c) if abs(c) >= s else c * c / s
        assert smooth == pytest.approx(c * 0.4 + 3.0 * size * 0.25)
        assert exact - 3.0 * 0.25 * s / 4 <= smooth <= exact  # never above |c|, within s / 4
        if abs(c) >= s:
            assert smooth == exact  # outside the band: the exact worst case
