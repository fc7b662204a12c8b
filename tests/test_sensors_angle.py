"""Angle measurements (``Measurement(noise="angle")``): Gaussian noise at the scenario's
``sensors.angle_noise`` (rad), the measured value wrapped to [-pi, pi) as a compass or an
encoder reports a heading; the other measurements as before; ``angle_noise`` at 0 leaves a
scenario's data (and so its content hash) as it was."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbsc_fmi.binding import Measurement
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.sensors import SensorModel, wrap_angle
from lbsc_fmi.scenario.sensors import NOISE_KINDS, Fault, Sensors
from lbsc_fmi.schema import dump, load

PI = math.pi
MEASURED = (
    Measurement("x", "m", noise="position"),
    Measurement("heading", "rad", noise="angle"),
    Measurement("v", "m/s", noise="velocity"),
)


def test_wrap_angle_is_half_open():
    a = np.array([0.0, PI, -PI, 3 * PI, -3 * PI, 2 * PI, 7.0, -7.0, -1e-20, PI - 1e-15])
    w = wrap_angle(a)
    assert np.all((w >= -PI) & (w < PI))
    assert w[:6].tolist() == [0.0, -PI, -PI, -PI, -PI, 0.0]
    np.testing.assert_allclose(w[6:8], [7.0 - 2 * PI, -7.0 + 2 * PI], rtol=0, atol=1e-15)
    assert w[8] == -1e-20 and w[9] == pytest.approx(PI - 1e-15, abs=1e-15)
    # many turns either way, and the edge from below: always inside, always the same angle
    many = np.linspace(-50.0, 50.0, 100_001)
    wrapped = wrap_angle(many)
    assert np.all((wrapped >= -PI) & (wrapped < PI))
    np.testing.assert_allclose(np.cos(wrapped), np.cos(many), atol=1e-12)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(many), atol=1e-12)
    assert np.isnan(wrap_angle(np.array([np.nan]))[0])


def test_an_angle_is_wrapped_even_without_noise():
    history = np.array([[1.0, 3.5, 2.0], [1.5, -4.0, 2.5]])
    model = SensorModel(Sensors(), MEASURED, 2, 0.02)
    y0, y1 = model.measure(0, history), model.measure(1, history)
    assert y0.tolist() == [1.0, 3.5 - 2 * PI, 2.0] and y1.tolist() == [1.5, -4.0 + 2 * PI, 2.5]
    assert history[0, 1] == 3.5  # the true output (what the record keeps) is left as it was


def test_angle_noise_is_gaussian_then_wrapped():
    n, sigma = 20_000, 0.2
    history = np.zeros((n, 3))
    history[:, 1] = PI - 0.05  # near the seam: noise carries half the readings across it
    model = SensorModel(Sensors(angle_noise=sigma, seed=5), MEASURED, n, 0.02)
    y = np.array([model.measure(k, history) for k in range(n)])
    assert np.all((y[:, 1] >= -PI) & (y[:, 1] < PI))
    assert 0.3 < np.mean(y[:, 1] < 0) < 0.5  # across the seam: reported as near -pi
    error = wrap_angle(y[:, 1] - history[:, 1])
    assert abs(np.mean(error)) < 0.01 and np.std(error) == pytest.approx(sigma, rel=0.03)
    assert np.all(y[:, [0, 2]] == 0.0)  # the others: no noise stated, none added


def test_the_other_kinds_draw_the_same_noise_as_before():
    """A binding's angle measurement changes nothing for the others: the noise matrix is
    drawn as ever (one column per measurement, seeded by the scenario)."""
    plain = (MEASURED[0], Measurement("heading", "rad"), MEASURED[2])
    sensors = Sensors(position_noise=0.3, velocity_noise=0.1, seed=11)
    history = np.ones((50, 3))
    with_angle = SensorModel(sensors, MEASURED, 50, 0.02)
    without = SensorModel(sensors, plain, 50, 0.02)
    for k in range(50):
        a, b = with_angle.measure(k, history), without.measure(k, history)
        assert a[[0, 2]].tolist() == b[[0, 2]].tolist()
        assert a[1] == b[1] == 1.0  # no angle noise stated; 1 rad is inside [-pi, pi)


def test_faults_apply_to_an_angle_like_any_signal():
    history = np.arange(10.0)[:, None] * np.array([[0.0, 1.0, 0.0]])
    stuck = Fault(kind="stuck", start=0.04, duration=0.1, signal="heading")
    model = SensorModel(Sensors(faults=(stuck,)), MEASURED, 10, 0.02)
    readings = [model.measure(k, history)[1] for k in range(10)]
    assert readings[2:7] == [2.0] * 5 and readings[8] == pytest.approx(8.0 - 2 * PI)


def test_the_sensors_field_loads_and_dumps():
    assert NOISE_KINDS["angle"] == "angle_noise"
    sensors = load(Sensors, {"angle_noise": "2 deg", "seed": 3})
    assert sensors.angle_noise == pytest.approx(math.radians(2.0)) and not sensors.ideal
    assert dump(sensors)["angle_noise"] == sensors.angle_noise
    assert load(Sensors, dump(sensors)) == sensors
    with pytest.raises(ConfigError, match=r"angle_noise: -0\.1 rad is below the minimum 0\.0"):
        load(Sensors, {"angle_noise": -0.1})
    # at its default the field is left out, so earlier scenarios keep their content hashes
    assert dump(Sensors()) == {
        "position_noise": 0.0,
        "velocity_noise": 0.0,
        "acceleration_noise": 0.0,
        "seed": 0,
        "faults": [],
    }
    assert Sensors().ideal and load(Sensors, dump(Sensors())) == Sensors()
