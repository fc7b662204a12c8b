"""An FMU whose initial state is the start values of its outputs (``initial="exact"``), as
many tools write one: the cart of ``tests/data/cart/`` (FMI 2.0 by pythonfmu, FMI 3.0 by
pythonfmu3). A scenario states it in ``[initial_state]``, the binding names the variables in
``initial_state``, the check at load holds them against the modelDescription, and the master
sets them before initialization."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from cart_fmu import build_cart
from fmpy.util import read_csv

from lbsc_fmi.binding import Variable, binding_problems, load_problem, plant_fmu
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.cli import main
from lbsc_fmi.errors import ConfigError, FmuVariableError
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.plant.fmu_file import read_fmu
from lbsc_fmi.scenario.files import read_scenario_data, scenario_to_dict
from lbsc_fmi.scenario.generic import generic_start_values

BYO = Path(__file__).parent / "data" / "byo"


@pytest.fixture(scope="module")
def cart(tmp_path_factory) -> Path:
    return build_cart(tmp_path_factory.mktemp("cart").resolve() / "cart")


@pytest.fixture(scope="module")
def binding(cart):
    return load_problem(str(cart / "problem.py"))  # checked against Cart.fmu at load


def _scenario_file(cart: Path, tmp_path: Path, **initial_state: object) -> Path:
    data = tomllib.loads((cart / "scenarios" / "push.toml").read_text())
    data["initial_state"] = initial_state
    path = tmp_path / "scenario.toml"
    path.write_text(tomli_w.dumps(data))
    return path


# -- the start values reach the FMU ------------------------------------------------------------


@pytest.mark.parametrize("version", [2, 3])
def test_the_first_recorded_outputs_are_the_stated_initial_state(cart, tmp_path, capsys, version):
    scenario = _scenario_file(cart, tmp_path, x=3.25, v=-0.375)
    out = tmp_path / "sim"
    code = main(
        ["simulate", "--problem", str(cart / "problem.py"), "--controller", "cbf-clf-qp",
         "--scenario", str(scenario), "--fmi-version", str(version), "--out", str(out)]
    )  # fmt: skip
    assert code == 0, capsys.readouterr()
    table = read_csv(out / "trajectory.csv")
    assert (table["x"][0], table["v"][0]) == (3.25, -0.375)  # exactly: set, not computed
    assert table["x"][1] != 3.25  # and the cart moves on from there
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"


@pytest.mark.parametrize("version", [2, 3])
def test_start_values_apply_to_every_run_and_only_to_it(binding, version):
    """The initial state is set before initialization from a clean instance: a second run
    without it starts from the FMU's own start values again, not where the first one ended."""
    scenario = binding.load_scenario()
    assert binding.start_values(scenario) == {"drag": 2.0, "x": 2.0, "v": 0.5}
    with FmuSlave(plant_fmu(binding, version)) as slave:
        np.testing.assert_array_equal(initial_outputs(binding, scenario, slave), [2.0, 0.5])
        slave.step(0.5)
        moved = scenario.replace(initial_state={"x": 1.0})
        np.testing.assert_array_equal(initial_outputs(binding, moved, slave), [1.0, 0.0])


def test_the_fmu_takes_outputs_with_initial_exact_and_refuses_calculated_ones(cart):
    acc = load_problem("acc")
    with FmuSlave(cart / "Cart.fmu") as slave:
        slave.initialize({"mass": 12.0, "x": 4.0})
        assert slave.outputs(["x", "v"]).read().tolist() == [4.0, 0.0]
    refused = r"cannot set 'p' \(causality output.*initial calculated\) before initialization"
    with FmuSlave(plant_fmu(acc, 2)) as slave, pytest.raises(FmuVariableError, match=refused):
        slave.initialize({"p": 1.0})  # a C FMU: its outputs are calculated


def test_an_fmi3_fmus_states_are_known(cart):
    assert read_fmu(cart / "Cart3.fmu").continuous_states == {"x", "v"}
    assert read_fmu(cart / "Cart.fmu").continuous_states == frozenset()  # no derivatives


# -- the binding against its FMU ---------------------------------------------------------------


@pytest.mark.parametrize("version", [2, 3])
def test_initial_state_variables_are_checked_against_the_model_description(binding, version):
    fmu = plant_fmu(binding, version)
    assert binding_problems(binding, fmu) == []
    unknown = binding.replace(initial_state=(Variable("x0", "m"),))
    assert binding_problems(unknown, fmu) == [
        "initial state 'x0' is not in the FMU (its output/local variables: "
        + ("['v', 'x'])" if version == 2 else "['der(v)', 'der(x)', 'v', 'x'])")
    ]
    parameter = binding.replace(parameters=(), initial_state=(Variable("mass", "kg"),))
    assert binding_problems(parameter, fmu) == [
        "initial state 'mass' has causality 'parameter' in the FMU (needs output or local, "
        "or a continuous state)",
        "initial state 'mass' has variability 'fixed' in the FMU (needs continuous or discrete)",
    ]
    unit = binding.replace(initial_state=(Variable("x", "ft"),))
    assert binding_problems(unit, fmu) == [
        "initial state 'x' has unit 'm' in the FMU, the binding says 'ft'"
    ]


@pytest.mark.parametrize("version", [2, 3])
def test_a_calculated_output_is_no_initial_state(version):
    """The built-in ACC FMU computes its outputs at initialization (from p_init, v_init,
    z_init): a start value for one would be ignored, so the check names it."""
    acc = load_problem("acc")
    wrong = acc.replace(initial_state=(Variable("p", "m"),))
    assert binding_problems(wrong, plant_fmu(acc, version)) == [
        "initial state 'p' has initial 'calculated' in the FMU (needs exact or approx: the "
        "FMU calculates it at initialization, whatever start value it is given)"
    ]


def test_a_problem_file_with_a_bad_initial_state_is_refused_at_load(cart, tmp_path, capsys):
    text = (cart / "problem.py").read_text()
    old = 'initial_state=(Variable("x", "m"), Variable("v", "m/s"))'
    assert text.count(old) == 1
    path = cart / "problem_bad_initial_state.py"  # next to the FMUs
    path.write_text(text.replace(old, 'initial_state=(Variable("x", "m"), Variable("pos", "m"))'))
    with pytest.raises(ConfigError, match=r"initial state 'pos' is not in the FMU"):
        load_problem(str(path))
    code = main(["fmu", "info", "--problem", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and "initial state 'pos' is not in the FMU" in err and "Traceback" not in err


def test_the_binding_itself_keeps_initial_state_apart_from_inputs_and_parameters(binding):
    assert binding.problems() == []  # x and v are measurements too: allowed
    wrong = binding.replace(
        initial_state=(Variable("x"), Variable("F"), Variable("drag"), Variable("x"))
    )
    assert wrong.problems() == [
        "initial_state: 'F' is also in inputs",
        "initial_state: 'drag' is also in parameters",
        "initial_state: 'x' is named twice",
    ]


# -- scenarios ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("initial_state", "message"),
    [
        ({"x": 1.0, "y": 2.0}, r"initial_state\.y: not an initial-state variable of this problem \(\['v', 'x'\]\)"),
        ({"x": "far"}, r"initial_state\.x: expected a number"),
        ({"v": float("nan")}, r"initial_state\.v: "),
        ({"x": "3 m"}, r"initial_state\.x: "),
    ],
)  # fmt: skip
def test_a_bad_initial_state_in_a_scenario_names_the_key(cart, tmp_path, initial_state, message):
    binding = load_problem(str(cart / "problem.py"))
    path = _scenario_file(cart, tmp_path, **initial_state)
    with pytest.raises(ConfigError, match=message) as caught:
        binding.load_scenario(path)
    assert str(path) in str(caught.value)


def test_a_problem_without_initial_state_variables_refuses_a_scenario_stating_one():
    byo = _unchecked(BYO / "problem.py")  # the walkthrough: its initial state is parameters
    data = read_scenario_data(BYO / "scenarios" / "harbour.toml")
    data["initial_state"] = {"Vessel.pos_m": 3.0}
    with pytest.raises(ConfigError, match=r"initial_state\.Vessel\.pos_m: .*it declares none"):
        byo.scenario_from_dict(data)


def _unchecked(path: Path):
    """The binding a problem file defines (no registry, so no FMU to check it against)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"unchecked_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.binding()


def test_the_parameters_path_and_stored_identities_are_unchanged(binding):
    """A scenario without an initial state dumps (and so hashes) as before the section
    existed, and its start values are its parameters, in their order."""
    scenario = binding.load_scenario().replace(initial_state={})
    assert generic_start_values(scenario) == {"drag": 2.0}
    data = scenario_to_dict(scenario)
    assert "initial_state" not in data and "angle_noise" not in data["sensors"]
    stated = binding.load_scenario()
    assert scenario_to_dict(stated)["initial_state"] == {"x": 2.0, "v": 0.5}
    assert binding.scenario_from_dict(scenario_to_dict(stated)) == stated
