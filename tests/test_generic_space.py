"""Campaign spaces over a generic problem's settings and initial state (``[space.settings]``,
``[space.initial_state]``) and angle noise: drawn from their ranges, deterministically, into
scenarios the binding accepts; names the binding lacks refused with the key; spaces that use
none of them dump, and so identify their campaigns, as before they existed."""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings

from lbsc_fmi.binding import Variable
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.draw import sample_scenario, scenarios
from lbsc_fmi.scenario.files import scenario_to_dict
from lbsc_fmi.scenario.generic import GenericSpace
from lbsc_fmi.schema import dump, load
from lbsc_fmi.verification.campaign.options import load_campaign

DATA = Path(__file__).parent / "data"


def _unchecked(path: Path):
    """The binding a problem file defines (no registry, so no FMU to check it against: a
    campaign's space and its draws need none)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"unchecked_space_{path.parent.name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.binding()


CART = _unchecked(DATA / "cart" / "problem.py")
BYO = _unchecked(DATA / "byo" / "problem.py")


def _campaign(tmp_path: Path, problem: str, edit) -> Path:
    """A copy of ``tests/data/<problem>`` whose campaign.toml ``edit`` changed."""
    root = tmp_path / problem
    shutil.copytree(DATA / problem, root, ignore=shutil.ignore_patterns("*.fmu", "__pycache__"))
    data = tomllib.loads((root / "campaign.toml").read_text())
    edit(data["space"])
    (root / "campaign.toml").write_text(tomli_w.dumps(data))
    return root / "campaign.toml"


def test_a_campaign_draws_settings_and_initial_states_the_binding_accepts():
    _, space, base = load_campaign(CART.campaign, CART)
    assert space.settings == {"wall_m": (6.0, 10.0), "speed_ref": (0.5, 1.5)}
    assert space.initial_state == {"x": (0.0, 3.0), "v": (0.0, 1.0)}
    drawn = [sample_scenario(CART.generator, space, base, 3, i) for i in range(20)]
    assert drawn[7] == sample_scenario(CART.generator, space, base, 3, 7)  # reproducible
    for key, ranges in (("settings", space.settings), ("initial_state", space.initial_state)):
        for name, (lo, hi) in ranges.items():
            values = [getattr(s, key)[name] for s in drawn]
            assert len(set(values)) == 20 and all(lo <= v <= hi for v in values)
    for s in drawn:
        assert CART.validate_scenario(s) == []
        assert s.settings["force_max"] == base.settings["force_max"]  # not drawn: the base's
        assert CART.start_values(s) == {**s.parameters, **s.initial_state}
        assert CART.scenario_from_dict(scenario_to_dict(s)) == s  # a drawn scenario file loads


@settings(max_examples=15, derandomize=True, database=None, deadline=None)
@given(scenarios(CART.generator, load_campaign(CART.campaign, CART)[1], CART.load_scenario()))
def test_search_mode_draws_them_from_hypothesis(scenario):
    space = load_campaign(CART.campaign, CART)[1]
    assert CART.validate_scenario(scenario) == []
    for name, (lo, hi) in space.initial_state.items():
        assert lo <= scenario.initial_state[name] <= hi
    for name, (lo, hi) in space.settings.items():
        assert lo <= scenario.settings[name] <= hi


def test_the_walkthrough_campaign_over_its_settings(tmp_path):
    path = _campaign(
        tmp_path,
        "byo",
        lambda s: s.update(settings={"pier_m": [35.0, 45.0], "speed_ref": [1.0, 2.5]}),
    )
    _, space, base = load_campaign(path, BYO)
    drawn = [sample_scenario(BYO.generator, space, base, 7, i) for i in range(10)]
    assert len({s.settings["pier_m"] for s in drawn}) == 10
    assert all(35.0 <= s.settings["pier_m"] <= 45.0 for s in drawn)
    assert all(BYO.validate_scenario(s) == [] for s in drawn)
    # the pier of each drawn scenario is the one its control problem is built with
    s = drawn[0]
    assert BYO.control_problem(s).barriers[0].h(np.array([s.settings["pier_m"], 0.0])) == 0.0


@pytest.mark.parametrize(
    ("problem", "edit", "message"),
    [
        ("byo", lambda s: s.update(settings={"pier": [1.0, 2.0]}),
         r"space\.settings\.pier: not a setting the binding declares \(\['nominal_drag'"),
        ("byo", lambda s: s.update(initial_state={"Vessel.pos_m": [0.0, 1.0]}),
         r"space\.initial_state\.Vessel\.pos_m: not an initial-state variable the binding declares \(\[\]\)"),
        ("cart", lambda s: s["initial_state"].update(a=[0.0, 1.0]),
         r"space\.initial_state\.a: not an initial-state variable the binding declares \(\['v', 'x'\]\)"),
        ("cart", lambda s: s["parameters"].update(x=[0.0, 1.0]),
         r"space\.parameters\.x: not an FMU parameter the binding declares"),
        ("cart", lambda s: s["exogenous"].update(gust=s["exogenous"]["wind"]),
         r"space\.exogenous\.gust: not an exogenous input of the binding"),
        ("cart", lambda s: s["settings"].update(wall_m=[10.0, 6.0]),
         r"space: settings\.wall_m: low 10\.0 exceeds high 6\.0"),
        ("cart", lambda s: s.update(angle_noise=[-0.1, 0.1]),
         r"space\.angle_noise\[0\]: -0\.1 rad is below the minimum 0\.0"),
    ],
)  # fmt: skip
def test_a_space_naming_what_the_binding_lacks_is_refused(tmp_path, problem, edit, message):
    path = _campaign(tmp_path, problem, edit)
    binding = CART if problem == "cart" else BYO
    with pytest.raises(ConfigError, match=message) as caught:
        load_campaign(path, binding)
    assert str(path) in str(caught.value)


def test_a_setting_must_be_declared_even_when_the_base_states_it():
    """The space is held against the binding's declarations, not the base scenario's keys."""
    binding = CART.replace(settings=CART.settings[1:])  # no wall_m
    space = load(GenericSpace, {"settings": {"wall_m": [6.0, 10.0]}})
    assert binding.space_problems(space) == [
        "space.settings.wall_m: not a setting the binding declares "
        "(['force_max', 'nominal_drag', 'nominal_mass', 'speed_ref'])"
    ]
    assert CART.replace(initial_state=(Variable("x"),)).space_problems(
        load(GenericSpace, {"initial_state": {"v": [0.0, 1.0]}})
    ) == ["space.initial_state.v: not an initial-state variable the binding declares (['x'])"]


def test_angle_noise_is_drawn_from_its_range():
    space = load(GenericSpace, {"noise_probability": 1.0, "angle_noise": ["1 deg", "2 deg"]})
    assert space.angle_noise == pytest.approx((0.017453292519943295, 0.03490658503988659))
    base = CART.load_scenario()
    levels = [
        sample_scenario(CART.generator, space, base, 1, i).sensors.angle_noise for i in range(8)
    ]
    assert len(set(levels)) == 8 and all(
        space.angle_noise[0] <= a <= space.angle_noise[1] for a in levels
    )


def test_spaces_without_the_new_fields_dump_and_draw_as_before():
    """The walkthrough's and the ACC's campaigns use no settings, initial state or angle
    noise: their spaces dump without those keys (the campaign id is a hash of the dump) and
    their drawn scenarios without an initial state or an angle noise level."""
    from lbsc_fmi.binding import load_problem

    for binding in (BYO, load_problem("acc")):
        _, space, base = load_campaign(binding.campaign, binding)
        assert not {"settings", "initial_state", "angle_noise"} & set(dump(space))
        assert load(GenericSpace, dump(space)) == space
        data = scenario_to_dict(sample_scenario(binding.generator, space, base, 0, 0))
        assert "initial_state" not in data and "angle_noise" not in data["sensors"]
    assert dump(GenericSpace(angle_noise=(0.0, 0.1)))["angle_noise"] == [0.0, 0.1]
