"""The command line: thin commands over the library, clear errors, files others can read."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fmpy.util import read_csv

from lbsc_fmi.cli import main
from lbsc_fmi.problems.ccc import paper_scenario
from lbsc_fmi.scenario import save_scenario

SUMMARY_KEYS = {
    "phases", "min_headway", "max_headway", "safety_violation_steps", "gp_coverage",
    "step_time_us", "qp_time_us", "status",
}  # fmt: skip


@pytest.fixture
def short_scenario(tmp_path) -> Path:
    sc = paper_scenario().replace(duration=6.0, phases=())
    return save_scenario(sc, tmp_path / "short.toml")


def test_fmu_path_prints_only_the_path(capsys):
    for version in (2, 3):
        assert main(["fmu", "path", "--fmi-version", str(version)]) == 0
        out = capsys.readouterr().out.strip()
        assert "\n" not in out and out.endswith(".fmu") and Path(out).is_file()


def test_fmu_info_lists_variables(capsys):
    assert main(["fmu", "info", "--fmi-version", "3"]) == 0
    out = capsys.readouterr().out
    assert "FMI 3.0" in out and "SHA-256" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line[:1].isalpha()}
    assert rows["u4"][1:4] == ["input", "continuous", "N"]
    assert rows["M"][1] == "parameter" and "1650.0" in rows["M"]
    assert rows["headway"][1] == "output"


def test_simulate_writes_readable_trajectory_and_summary(tmp_path, short_scenario, capsys):
    out = tmp_path / "sim"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "lbsc",
                "--scenario",
                str(short_scenario),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    table = read_csv(out / "trajectory.csv")
    assert table.dtype.names[0] == "time" and len(table) == 300
    assert {"headway", "u4", "mu_car4", "sigma_car3", "slack_safety"} <= set(table.dtype.names)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= SUMMARY_KEYS and summary["status"] == "completed"
    assert set(summary["phases"][0]) >= {
        "name",
        "t_start",
        "t_end",
        "mae",
        "min_headway",
        "max_headway",
    }


def test_compare_writes_all_four(tmp_path, short_scenario, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", str(short_scenario), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["controllers"]) == {"lbsc", "lbsc-n", "cbf-clf-qp", "gpas"}
    for name, s in summary["controllers"].items():
        assert set(s) >= SUMMARY_KEYS and name in printed


def test_bad_scenario_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('schema = "lbsc-fmi/scenario/1"\nname = "x"\nduraton = 5\n')
    assert (
        main(
            [
                "simulate",
                "--controller",
                "lbsc",
                "--scenario",
                str(bad),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "lbsc-fmi: error:" in err and "duraton: unknown key (did you mean 'duration'?)" in err
    assert not (tmp_path / "o").exists()


def test_replay_of_a_file_that_is_not_a_replay(tmp_path, short_scenario, capsys):
    assert main(["replay", str(short_scenario)]) == 2
    assert "not a replay file" in capsys.readouterr().err


def test_bench_plant_json_is_one_line(capsys):
    assert main(["bench", "plant", "--json", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    figures = json.loads(lines[0])
    assert set(figures) == {"fmi2_s_median", "fmi3_s_median"} and all(
        v > 0 for v in figures.values()
    )
