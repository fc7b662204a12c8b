"""The command line: thin commands over the library, clear errors, files others can read."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import html5lib
import pytest
import tomli_w
from fmpy.util import read_csv

from lbsc_fmi.cli import main
from lbsc_fmi.problems.ccc import paper_scenario
from lbsc_fmi.scenario import save_scenario, scenario_to_dict
from lbsc_fmi.verification.results.replay import REPLAY_SCHEMA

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


def test_compare_writes_every_controller(tmp_path, short_scenario, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", str(short_scenario), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["controllers"]) == {"lbsc", "lbsc-paper", "lbsc-n", "cbf-clf-qp", "gpas"}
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


# -- a user's mistake is a message naming the flag, never a traceback ----------------------------

OUT_COMMANDS = {
    "simulate": ["simulate", "--controller", "lbsc"],
    "compare": ["compare"],
    "report": ["report"],
    "verify": ["verify", "--controller", "lbsc"],
}


def _out_commands(tmp_path: Path, short_scenario: Path) -> dict[str, list[str]]:
    export = ["export", "controller", "--controller", "lbsc"]  # --out: a file in a folder
    return {**OUT_COMMANDS, "replay": ["replay", str(short_scenario)], "export": export}


def test_out_under_a_regular_file_is_refused_before_any_work(tmp_path, short_scenario, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    for name, command in _out_commands(tmp_path, short_scenario).items():
        out = blocker / "sub" / "out"
        assert main([*command, "--out", str(out)]) == 2, name
        err = capsys.readouterr().err
        assert f"--out {out}" in err and "regular file" in err, (name, err)
        assert "Traceback" not in err
    assert main(["simulate", "--controller", "lbsc", "--out", str(blocker)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only directory")
def test_out_in_a_read_only_directory_is_refused(tmp_path, short_scenario, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        for name, command in _out_commands(tmp_path, short_scenario).items():
            out = locked / "out"
            assert main([*command, "--out", str(out)]) == 2, name
            err = capsys.readouterr().err
            assert f"--out {out}" in err and "Permission denied" in err, (name, err)
    finally:
        locked.chmod(0o700)


def test_a_good_out_check_leaves_nothing_behind(tmp_path, capsys):
    out = tmp_path / "new" / "deeper"
    assert (
        main(["simulate", "--controller", "lbsc", "--scenario", "nope.toml", "--out", str(out)])
        == 2
    )
    assert "--scenario: no such file: nope.toml" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--examples", "0"], "--examples: must be >= 1, got 0"),
        (["--workers", "0"], "--workers: must be >= 1, got 0"),
        (["--seed", "-1"], "--seed: must be >= 0, got -1"),
        (["--duration", "0"], "--duration: must be a positive number of seconds, got 0.0"),
        (["--duration", "nan"], "--duration: must be a positive number of seconds, got nan"),
        (["--campaign", "missing.toml"], "--campaign: no such file: missing.toml"),
        (["--catalogue", "missing.toml"], "--catalogue: no such file: missing.toml"),
    ],
)
def test_errors_name_the_flag(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    assert main(["verify", "--controller", "lbsc", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"lbsc-fmi: error: {message}" in err and "Traceback" not in err
    assert not out.exists()


def test_other_flags_are_named_too(tmp_path, capsys):
    assert main(["bench", "plant", "--repeats", "0"]) == 2
    assert "--repeats: must be >= 1, got 0" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "gone.toml")]) == 2
    assert "FILE: no such file" in capsys.readouterr().err
    assert main(["fmu", "info", str(tmp_path / "gone.fmu")]) == 2
    assert "PATH: no such FMU file" in capsys.readouterr().err
    assert main(["simulate", "--out", str(tmp_path / "o")]) == 2
    assert "--controller: required" in capsys.readouterr().err


def test_version_prints_the_package_version(capsys):
    import lbsc_fmi

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out.startswith(f"lbsc-fmi {lbsc_fmi.__version__}") and "\n" not in out


def _parsers(parser: argparse.ArgumentParser, name: str = "lbsc-fmi"):
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {sub_name}")


def test_help_states_defaults_and_describes_every_command():
    from lbsc_fmi.cli import _parser

    for name, parser in _parsers(_parser()):
        text = parser.format_help()
        assert "``" not in text and "`" not in text, name
        if name != "lbsc-fmi":
            assert parser.description and "\n" not in parser.description.strip(), name
        for action in parser._actions:
            if not action.option_strings or action.dest in ("help", "version"):
                continue
            assert action.help, (name, action.dest)
            shown = parser._get_formatter()._get_help_string(action)
            stated = "default" in shown or action.required
            assert stated or isinstance(action.default, bool), (name, action.dest, action.help)


def test_a_closed_pipe_ends_quietly():
    """`lbsc-fmi fmu info | head -1`: the reader goes away before the output is written."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "lbsc_fmi.cli", "fmu", "info"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before the command prints anything (it imports for a while)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err
    helped = subprocess.Popen(
        [sys.executable, "-m", "lbsc_fmi.cli", "verify", "--help"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert helped.stdout is not None and helped.stderr is not None
    helped.stdout.close()
    err = helped.stderr.read().decode()
    assert helped.wait(timeout=120) in (0, 141) and "Traceback" not in err, err
    shell = subprocess.run(
        f"{sys.executable} -m lbsc_fmi.cli fmu info | head -1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert shell.stdout.endswith(".fmu\n") and "Traceback" not in shell.stderr, shell.stderr


# -- counterexamples you can open ----------------------------------------------------------------


@pytest.fixture
def replay_file(tmp_path) -> Path:
    """A replay file as verify writes it: a scenario file and a [replay] table."""
    sc = paper_scenario().replace(duration=6.0, phases=())
    data = {
        "replay": {
            "schema": REPLAY_SCHEMA,
            "problem": "ccc",
            "controller": "cbf-clf-qp",
            "failing": ["SAF-H1"],
            "key": "k",
        },
        **scenario_to_dict(sc),
    }
    path = tmp_path / "counterexamples" / "cbf-clf-qp-k.toml"
    path.parent.mkdir()
    path.write_text(tomli_w.dumps(data))
    return path


def test_replay_out_writes_the_trajectory_and_a_case_page(tmp_path, replay_file, capsys):
    out = tmp_path / "case"
    assert main(["replay", str(replay_file), "--out", str(out)]) in (0, 1)
    printed = capsys.readouterr().out
    # each requirement's worst margin, with its time where the monitor has one
    line = next(ln for ln in printed.splitlines() if ln.strip().startswith("SAF-H1"))
    assert " margin " in line and " at t = " in line and "(failed in the campaign)" in line
    rt = next(ln for ln in printed.splitlines() if ln.strip().startswith("RT-SOLVED"))
    assert " at t = " not in rt
    table = read_csv(out / "trajectory.csv")
    assert table.dtype.names[0] == "time" and len(table) == 300
    html = (out / "case.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<svg" in html
    assert "SAF-H1" in html and "At time" in html and "cbf-clf-qp" in html
    assert "<script" not in html
    html5lib.HTMLParser(strict=True, namespaceHTMLElements=False).parse(html)  # valid HTML5


def test_simulate_runs_a_replay_file_and_says_replay_rechecks(tmp_path, replay_file, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--scenario", str(replay_file), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "is a replay file" in captured.err and "lbsc-fmi replay" in captured.err
    assert json.loads(captured.out.splitlines()[0])["controller"] == "cbf-clf-qp"
    assert len(read_csv(out / "trajectory.csv")) == 300


def test_an_unknown_problem_names_the_flag(tmp_path, capsys):
    assert main(["simulate", "--controller", "lbsc", "--problem", "nope", "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert "lbsc-fmi: error: --problem: 'nope' is neither a known problem" in err
    assert main(["fmu", "path", "--problem", str(tmp_path / "gone.py")]) == 2
    assert f"--problem: {tmp_path / 'gone.py'} does not exist" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("code", "reason"),
    [(13, "Permission denied"), (30, "Read-only file system")],  # EACCES, EROFS
)
def test_out_that_cannot_be_written_says_why_even_as_root(
    tmp_path, monkeypatch, capsys, code, reason
):
    """What the OS says when --out cannot be written (emulated: root writes anywhere)."""

    def refuse(self, data):
        raise OSError(code, reason, str(self))

    monkeypatch.setattr(Path, "write_bytes", refuse)
    out = tmp_path / "o"
    assert main(["simulate", "--controller", "lbsc", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"--out {out}: cannot create or write it: {reason}" in err
    assert not out.exists()  # nothing left behind


def test_export_replaces_an_existing_file_and_refuses_a_directory(tmp_path, capsys):
    """An export's --out is a file: written again over the previous export; a directory
    there is refused before any work, naming it."""
    out = tmp_path / "c.fmu"
    for _ in range(2):
        assert main(["export", "controller", "--controller", "cbf-clf-qp", "--out", str(out)]) == 0
        assert out.is_file()
    capsys.readouterr()
    assert main(["export", "controller", "--controller", "lbsc", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"--out {tmp_path}: is a directory" in err and "Traceback" not in err
