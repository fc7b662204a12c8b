"""A reference input from a scenario signal (a CSV file's column, read when the scenario
file is loaded) and the checks of ``[reference_input]`` at load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import tomli_w

from lbsc_fmi.binding import load_problem
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.scenario.files import read_scenario_data

ROOT = Path(__file__).resolve().parent.parent
HELPER = ROOT / "verification/acc/scenarios/cbf-clf-helper.toml"


def _scenario_file(tmp_path: Path, reference: dict) -> Path:
    data = read_scenario_data(HELPER)
    data.update(duration=2.0, reference_input=reference)
    path = tmp_path / "scenario.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_a_csv_signal_is_the_reference_input(tmp_path: Path) -> None:
    (tmp_path / "driver.csv").write_text("time,force\n0.0,0.0\n1.0,800.0\n2.0,800.0\n")
    reference = {
        "kind": "signal",
        "signals": {"F_w": {"kind": "csv", "file": "driver.csv", "column": "force"}},
    }
    binding = load_problem("acc")
    scenario = binding.load_scenario(_scenario_file(tmp_path, reference))
    run = run_episode(scenario, make_controller("cbf-clf-qp", scenario), problem=binding)
    traj = run.trajectory
    assert run.completed and traj.n == 100
    # held over each control period: the table's value at t_k (linear in between)
    np.testing.assert_allclose(traj["u_ref_F_w"], np.interp(traj["time"], [0, 1, 2], [0, 800, 800]))
    np.testing.assert_array_equal(traj["intervention_F_w"], traj["F_w"] - traj["u_ref_F_w"])


@pytest.mark.parametrize(
    ("reference", "message"),
    [
        ({"kind": "signal", "signals": {"F": {"kind": "constant", "value": 1.0}}},
         r"reference_input.signals.F: not a controlled input"),
        ({"kind": "signal", "signals": {}}, r"reference_input: signals is required for kind 'signal'"),
        ({"kind": "problem", "name": "rolling_resistance", "path": "x.fmu"},
         r"reference_input: path does not apply to kind 'problem'"),
        ({"kind": "fmu", "path": "missing.fmu", "outputs": {"F_w": "force"}},
         r"reference_input.path: .*missing.fmu does not exist"),
        ({"kind": "cruise"}, r"reference_input.kind"),
    ],
)  # fmt: skip
def test_a_bad_reference_input_is_named(tmp_path: Path, reference: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_problem("acc").load_scenario(_scenario_file(tmp_path, reference))
