"""Generic scenarios: exogenous signals by FMU variable name against closed forms, CSV input,
and the binding's rules for a scenario (each message names the key)."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from lbsc_fmi import ConfigError
from lbsc_fmi.binding import load_problem
from lbsc_fmi.scenario import Segment, Signal
from lbsc_fmi.scenario.draw import sample_scenario
from lbsc_fmi.scenario.files import read_scenario_data
from lbsc_fmi.scenario.generic import GenericSpace, SignalSpace

ACC = load_problem("acc")
T = np.linspace(0.0, 20.0, 2001)


def test_constant_sine_and_table_signals():
    assert np.all(Signal(kind="constant", value=3.5).sample(T) == 3.5)
    sine = Signal(kind="sine", value=1.0, amplitude=2.0, omega=0.5, phase=0.25).sample(T)
    np.testing.assert_allclose(sine, 1.0 + 2.0 * np.sin(0.5 * T + 0.25), rtol=0, atol=1e-15)
    table = Signal(kind="table", times=(0.0, 10.0, 20.0), values=(0.0, 5.0, 1.0))
    assert table.sample(np.array([5.0, 15.0, 25.0])).tolist() == [2.5, 3.0, 1.0]
    hold = Signal(kind="table", times=(0.0, 10.0), values=(1.0, 2.0), interpolation="hold")
    assert hold.sample(np.array([0.0, 9.99, 10.0, 12.0])).tolist() == [1.0, 1.0, 2.0, 2.0]


def test_segments_ramp_hold_and_sine_are_continuous():
    signal = Signal(
        kind="segments",
        value=10.0,
        segments=(
            Segment("ramp", 2.0, target=16.0, rate=2.0),  # 10 -> 16 over [2, 5]
            Segment("hold", 8.0),
            Segment("sine", 12.0, amplitude=1.5, omega=0.8, phase=0.3),
        ),
    )
    v = signal.sample(T)
    expected = np.where(T < 2.0, 10.0, np.minimum(10.0 + 2.0 * (T - 2.0), 16.0))
    sine = 16.0 + 1.5 * (np.sin(0.8 * T + 0.3) - math.sin(0.8 * 12.0 + 0.3))
    expected = np.where(T >= 12.0, sine, expected)
    np.testing.assert_allclose(v, expected, rtol=0, atol=1e-12)
    assert np.max(np.abs(np.diff(v))) < 0.05  # no jumps where segments hand over


def test_signal_rules_name_the_problem():
    with pytest.raises(ConfigError, match=r"segments\[0\]: rate is required for kind 'ramp'"):
        ACC.scenario_from_dict(_acc_data(segments=[{"kind": "ramp", "start": 1.0, "target": 5.0}]))
    data = _acc_data()
    data["exogenous"]["v_lead"] = {"kind": "table", "times": [0.0, 1.0], "values": [1.0]}
    with pytest.raises(ConfigError, match="times and values must be non-empty and of equal length"):
        ACC.scenario_from_dict(data)


def _acc_data(**signal) -> dict:
    data = tomllib.loads(ACC.default_scenario.read_text())
    if signal:
        data["exogenous"]["v_lead"] = {"kind": "segments", "value": 13.0, **signal}
    return data


def test_csv_signal_is_read_relative_to_the_scenario(tmp_path):
    (tmp_path / "lead.csv").write_text("time,speed\n0,12\n10,20\n30,20\n")
    text = ACC.default_scenario.read_text().replace(
        'kind = "constant"\nvalue = 13.89', 'kind = "csv"\nfile = "lead.csv"\ncolumn = "speed"'
    )
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    scenario = ACC.load_scenario(path)
    lead = scenario.exogenous["v_lead"]
    assert lead.kind == "table" and lead.times == (0.0, 10.0, 30.0)
    exo = ACC.exogenous_inputs(scenario)
    assert exo.column("v_lead")[250] == pytest.approx(16.0)  # t = 5 s, halfway up 12 -> 20
    (tmp_path / "lead.csv").write_text("t,speed\n0,12\n")
    with pytest.raises(ConfigError, match=r"exogenous\.v_lead: .*needs columns 'time' and 'speed'"):
        read_scenario_data(path)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["exogenous"].pop("v_lead"), r"exogenous\.v_lead: required"),
        (lambda d: d["exogenous"].update(v_lad=d["exogenous"]["v_lead"]), r"exogenous\.v_lad: not an exogenous input"),
        (lambda d: d["parameters"].update(mass=1.0), r"parameters\.mass: not a parameter of this problem"),
        (lambda d: d["settings"].update(desired_sped=3.0), r"settings\.desired_sped: unknown setting"),
        (lambda d: d.update(problem="ccc"), r"problem: the scenario is for 'ccc', not 'acc'"),
        (lambda d: d["parameters"].update(m=-5.0), r"parameters: m must be > 0"),
        (lambda d: d["sensors"].update(faults=[{"kind": "stuck", "start": 1.0, "duration": 1.0, "signal": "v4"}]),
         r"sensors\.faults\[0\]\.signal: 'v4' is not a measured output"),
    ],
)  # fmt: skip
def test_binding_rules_for_a_scenario_name_the_key(edit, message):
    data = _acc_data()
    data.setdefault("parameters", {})
    data.setdefault("sensors", {})
    edit(data)
    with pytest.raises(ConfigError, match=message):
        ACC.scenario_from_dict(data)


def test_a_lead_car_driving_backwards_is_refused():
    data = _acc_data(segments=[{"kind": "ramp", "start": 1.0, "target": -4.0, "rate": 2.0}])
    with pytest.raises(ConfigError, match=r"exogenous\.v_lead: the lead car's speed is -.* at t="):
        ACC.scenario_from_dict(data)


def test_missing_settings_take_the_binding_defaults():
    data = _acc_data()
    del data["settings"]["g"]
    assert ACC.scenario_from_dict(data).settings["g"] == 9.81


def test_generic_space_draws_reproducible_scenarios_inside_its_ranges():
    space = GenericSpace(
        duration=12.0,
        parameters={"m": (1500.0, 1800.0), "z_init": (40.0, 90.0)},
        exogenous={
            "v_lead": SignalSpace(initial=(10.0, 20.0), values=(5.0, 25.0), rate=(0.5, 1.5))
        },
    )
    base = ACC.load_scenario()
    drawn = [sample_scenario(ACC.generator, space, base, 3, i) for i in range(20)]
    assert drawn[4] == sample_scenario(ACC.generator, space, base, 3, 4)
    assert len({s.parameters["m"] for s in drawn}) == 20
    for s in drawn:
        assert 1500.0 <= s.parameters["m"] <= 1800.0 and s.duration == 12.0
        lead = ACC.exogenous_inputs(s).column("v_lead")
        assert lead.min() >= 5.0 - 1e-9 and lead.max() <= 25.0 + 1e-9
        assert np.max(np.abs(np.diff(lead))) / s.control_period <= 1.5 + 1e-9
        assert s.settings == base.settings and s.design == base.design
