"""The learner under stale V2V data (lbsc_fmi.control.staleness): the ages the sensor model
reports, which channels depend on link data, the band's widening against closed forms, and a
robustness-campaign scenario whose GP band missed under a V2V delay until the learner took the
data's age into account."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lbsc_fmi.binding import load_problem
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.control.staleness import channel_ages, channel_dependence, staleness_widening
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.master.sensors import SensorModel
from lbsc_fmi.master.truth import barrier_values
from lbsc_fmi.scenario.sensors import Fault, Sensors
from lbsc_fmi.settings import RunSettings

DELAY_SCENARIO = Path(__file__).parent / "data" / "stale" / "delay.toml"
H = 0.02


@pytest.fixture(scope="module")
def ccc():  # type: ignore[no-untyped-def]
    return load_problem("ccc")


def _model(ccc, *faults: Fault) -> SensorModel:  # type: ignore[no-untyped-def]
    return SensorModel(Sensors(faults=faults), ccc.measurements, 1000, H)


def _remote(ccc) -> np.ndarray:  # type: ignore[no-untyped-def]
    return np.array([m.remote for m in ccc.measurements])


def test_a_delay_is_known_as_its_lag_on_link_measurements_only(ccc) -> None:  # type: ignore[no-untyped-def]
    sensors = _model(ccc, Fault("delay", start=2.0, duration=1.0, delay=0.1))
    remote = _remote(ccc)
    assert sensors.data_age(99) is None and sensors.data_age(150) is None
    age = sensors.data_age(120)
    assert age is not None
    assert np.allclose(age[remote], 5 * H) and np.all(age[~remote] == 0.0)


def test_a_dropout_ages_by_one_step_per_step(ccc) -> None:  # type: ignore[no-untyped-def]
    sensors = _model(ccc, Fault("dropout", start=2.0, duration=0.5))
    remote = _remote(ccc)
    ages = [sensors.data_age(k) for k in (100, 101, 110)]
    assert all(a is not None for a in ages)
    assert [float(a[remote].max()) for a in ages if a is not None] == pytest.approx(
        [1 * H, 2 * H, 11 * H]
    )


def test_a_stuck_sensor_is_not_known_to_the_controller(ccc) -> None:  # type: ignore[no-untyped-def]
    stuck = Fault("stuck", start=2.0, duration=1.0, signal="v3")
    assert _model(ccc, stuck).data_age(120) is None
    # with a delay as well, only the delay's age is known (v3 stuck reads one sample, its age
    # as the controller sees it is the link's)
    both = _model(ccc, stuck, Fault("delay", start=2.0, duration=1.0, delay=0.1))
    age = both.data_age(140)
    assert age is not None and np.allclose(age[_remote(ccc)], 5 * H)


def test_only_the_human_driven_car_learns_from_link_data(ccc) -> None:  # type: ignore[no-untyped-def]
    scenario = ccc.load_scenario()
    problem = ccc.control_problem(scenario)
    y0 = scenario.plant.start_values()
    names = ccc.measurement_names
    y = np.array([y0.get(n, 0.0) for n in names], dtype=float)
    dependence = channel_dependence(problem, y)
    remote = _remote(ccc)
    car4, car3 = problem.channel_names.index("car4"), problem.channel_names.index("car3")
    assert not np.any(dependence[car4] & remote)
    assert dependence[car3, names.index("a3")] and dependence[car3, names.index("v3")]
    age = np.where(remote, 0.1, 0.0)
    ages = channel_ages(dependence, age)
    assert ages[car4] == 0.0 and ages[car3] == pytest.approx(0.1)


def test_widening_of_a_ramp_is_its_slope_times_the_age() -> None:
    times = np.arange(30) * H + 10.0
    means = 0.7 * times - 3.0
    order = np.random.default_rng(1).permutation(30)  # slot order, not time order
    for age in (H, 0.1, 0.3, 2.0):  # 2 s: longer than the window's 0.58 s
        widening = staleness_widening(times[order].tolist(), means[order].tolist(), age)
        assert widening == pytest.approx(0.7 * age, rel=1e-9)


def test_widening_takes_the_fastest_change_over_spans_of_the_age() -> None:
    times = np.arange(30) * H
    means = np.where(times < 0.3, 0.0, 1.0)  # a step of 1 between two samples
    # over spans of one step the rate is 1/h; over spans of 5 steps, 1/(5h)
    assert staleness_widening(times, means, H) == pytest.approx(1.0)
    assert staleness_widening(times, means, 5 * H) == pytest.approx(1.0)
    assert staleness_widening(times, np.full(30, 2.5), 0.1) == 0.0
    assert staleness_widening([1.0], [3.0], 0.1) == 0.0
    assert staleness_widening(times, means, 0.0) == 0.0


class _Blind:
    """The controller without the data's age: what the learner did before."""

    def __init__(self, inner) -> None:  # type: ignore[no-untyped-def]
        self.inner, self.name = inner, inner.name

    def start(self, problem):  # type: ignore[no-untyped-def]
        self.inner.start(problem)
        return self

    def step(self, t, y, u_ref=None, data_age=None):  # type: ignore[no-untyped-def]
        return self.inner.step(t, y, u_ref)


@pytest.mark.parametrize("core", ["compiled", "reference"])
def test_the_band_covers_under_a_v2v_delay_when_the_age_is_known(ccc, core: str) -> None:  # type: ignore[no-untyped-def]
    scenario = ccc.load_scenario(DELAY_SCENARIO)
    (fault,) = scenario.sensors.faults
    coverage = {}
    for label, wrap in (("aware", lambda c: c), ("blind", _Blind)):
        controller = make_controller("lbsc", scenario, core=core)
        run = run_episode(scenario, wrap(controller), problem=ccc, settings=RunSettings(core=core))
        assert run.completed
        traj = run.trajectory
        t = traj["time"]
        during = (t >= fault.start) & (t < fault.start + fault.duration)
        e, mu, sigma = traj["error_car3"], traj["mu_car3"], traj["sigma_car3"]
        inside = np.abs(e - mu) <= 3.0 * sigma
        coverage[label] = (float(inside.mean()), float(inside[during].mean()))
        if label == "aware":  # safe on the true state (the recorded h is the measured one)
            true_h = barrier_values(ccc, ccc.control_problem(scenario), traj)
            assert min(float(np.min(h)) for h in true_h.values()) > 0.0
    # GP-COV: at least 95 % of the steps; blind, the band missed on most steps of the delay
    assert coverage["blind"][0] < 0.95 and coverage["blind"][1] < 0.5
    assert coverage["aware"][0] >= 0.99 and coverage["aware"][1] >= 0.95
