"""Scenario files: the paper scenario, exact round trips, and clear errors naming the key."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
import tomli_w

from lbsc_fmi import ConfigError
from lbsc_fmi.problems.ccc import binding, paper_scenario, paper_scenario_path
from lbsc_fmi.problems.ccc.inputs import ccc_inputs as exogenous_inputs
from lbsc_fmi.problems.ccc.inputs import lead_force
from lbsc_fmi.scenario import save_scenario, scenario_to_dict

CCC = binding()
scenario_from_dict = CCC.scenario_from_dict
load_scenario = CCC.load_scenario


def _paper_dict() -> dict:
    return tomllib.loads(paper_scenario_path().read_text())


def _with(path: str, value, data: dict | None = None) -> dict:
    """The paper scenario's data with one key (dotted path, [i] for list items) changed."""
    data = data or _paper_dict()
    node = data
    parts = path.replace("]", "").replace("[", ".").split(".")
    for part in parts[:-1]:
        node = node[int(part)] if part.isdigit() else node[part]
    last = parts[-1]
    if last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value
    return data


def test_paper_scenario_reads_as_the_spec_says():
    sc = paper_scenario()
    assert sc.n_steps == 5000 and sc.control_period == 0.02
    assert (sc.plant.p0_1, sc.plant.p0_4, sc.plant.p0_5) == (240.0, 60.0, 0.0)
    assert sc.plant.ov_slope == pytest.approx(
        sc.plant.v_max / (sc.plant.B_go - sc.plant.B_st), rel=1e-15
    )
    exo = exogenous_inputs(sc)
    v1 = exo.lead_velocity
    t = exo.time
    assert v1[t == 10.0][0] == 20.0 and v1[t == 30.0][0] == 30.0 and v1[t == 60.0][0] == 20.0
    # phase 3 varies slightly; grade 2.5 sin(0.5 t) from 70 s, nothing before
    assert np.ptp(v1[t >= 70.0]) <= 2.0 + 1e-12
    assert np.all(exo.g_dtheta[t[:-1] < 70.0] == 0.0)
    k = int(np.argmax(t >= 80.0))
    assert exo.g_dtheta[k] == pytest.approx(2.5 * math.sin(0.5 * 80.0))
    assert exo.f_roll[round(9.98 / 0.02)] == 0.015 and exo.f_roll[round(10.0 / 0.02)] == 0.025
    # the lead car's motion stays within its force bounds
    f_start, f_end = lead_force(sc.plant, exo)
    assert max(f_start.max(), f_end.max()) <= sc.plant.u_max
    assert min(f_start.min(), f_end.min()) >= sc.plant.u_min


def test_round_trip_is_exact(tmp_path):
    sc = paper_scenario()
    assert scenario_from_dict(tomllib.loads(tomli_w.dumps(scenario_to_dict(sc)))) == sc
    path = save_scenario(sc.replace(name="copy <b>"), tmp_path / "copy.toml")
    assert load_scenario(path) == sc.replace(name="copy <b>")
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (
            "lead[1].acceleraton",
            2.0,
            r"lead\[1\]\.acceleraton: unknown key \(did you mean 'acceleration'\?\)",
        ),
        ("durationn", 10.0, r"durationn: unknown key \(did you mean 'duration'\?\)"),
        ("design.gp.window", 2.5, r"design\.gp\.window: expected an integer, got 2\.5"),
        ("duration", "long", r"duration: expected a number or '<number> <unit>', got 'long'"),
        (
            "design.desired_velocity",
            "20 m",
            r"design\.desired_velocity: unit 'm' does not fit; expected 'm/s'",
        ),
        (
            "sensors.velocity_noise",
            -0.1,
            r"sensors\.velocity_noise: -0\.1 m/s is below the minimum 0",
        ),
        (
            "lead[0].kind",
            "accelerat",
            r"lead\[0\]\.kind: 'accelerat' is not one of .* \(did you mean 'accelerate'\?\)",
        ),
        ("plant.M", True, r"plant\.M: expected a number, got True"),
        (
            "road.rolling_resistance",
            [[0.0, 0.015], [5.0, 1.5]],
            r"road: rolling_resistance\[1\] = \(5\.0, 1\.5\)",
        ),
        (
            "safety.headway_max",
            20.0,
            r"safety: headway_max \(20\.0\) must exceed headway_min \(25\.0\)",
        ),
    ],
)
def test_bad_values_name_their_key(path, value, message):
    with pytest.raises(ConfigError, match=message):
        scenario_from_dict(_with(path, value))


def test_missing_required_field_is_named():
    data = _paper_dict()
    del data["lead"][1]["target_velocity"]
    with pytest.raises(
        ConfigError, match=r"lead\[1\]: target_velocity is required for kind 'accelerate'"
    ):
        scenario_from_dict(data)


def test_units_are_converted():
    sc = scenario_from_dict(_with("design.desired_velocity", "72 km/h"))
    assert sc.design.desired_velocity == pytest.approx(20.0)
    assert scenario_from_dict(_with("control_period", "20 ms")).control_period == pytest.approx(
        0.02
    )


def test_lead_car_beyond_its_bounds_is_refused():
    """Braking at 5 m/s2 needs more than c_d M g = 4856 N: the message names the segment."""
    with pytest.raises(
        ConfigError, match=r"lead\[2\] \(brake from 40\.0 s\): at t=40\.00 s .* beyond its bounds"
    ):
        scenario_from_dict(_with("lead[2].acceleration", 5.0))


def test_lead_car_cannot_climb_against_the_grade_out_of_phase():
    """The same sine shifted by pi puts lead acceleration against the grade: impossible."""
    with pytest.raises(ConfigError, match=r"lead\[3\] \(sine from 70\.0 s\)"):
        scenario_from_dict(_with("lead[3].phase", math.pi / 2))


def test_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read the scenario file"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(bad)
    other = tmp_path / "other.toml"
    other.write_text('schema = "something/else"\nname = "x"\n')
    with pytest.raises(ConfigError, match="schema 'something/else' is not supported"):
        load_scenario(other)
