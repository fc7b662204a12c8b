"""Bad input is a one-line error that names the problem, exit 2, never a traceback: numbers no
physical quantity can be, files that are not text, FMU archives that would unpack outside
their directory."""

from __future__ import annotations

import os
import re
import zipfile
from pathlib import Path

import pytest

from lbsc_fmi.cli import main
from lbsc_fmi.errors import FmuFileError
from lbsc_fmi.plant.fmu_file import open_fmu
from lbsc_fmi.problems.ccc import binding

PAPER = binding().default_scenario


def _scenario(tmp_path: Path, replace: dict[str, str], append: str = "") -> Path:
    """The paper scenario with some lines replaced (``key = value`` by key prefix) and some
    appended."""
    lines = PAPER.read_text().splitlines()
    out = []
    for line in lines:
        key = line.split("=")[0].strip()
        out.append(f"{key} = {replace[key]}" if key in replace and "=" in line else line)
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(out) + "\n" + append)
    return path


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("lbsc-fmi: error: ") and "\n" not in err and "Traceback" not in err
    return err


def _simulate(path: Path, tmp_path: Path) -> list[str]:
    out = str(tmp_path / "o")
    return ["simulate", "--controller", "cbf-clf-qp", "--scenario", str(path), "--out", out]


SINE = '\n[[lead]]\nkind = "sine"\nstart = {start}\namplitude = 1.0\nomega = {omega}\nphase = {phase}\n'


@pytest.mark.parametrize(
    ("start", "omega", "phase", "named", "says"),
    [
        ("80.0", "1e308", "0.0", "lead[4].omega", "larger than any quantity"),
        ("80.0", "inf", "0.0", "lead[4].omega", "finite"),
        ("80.0", "0.5", "inf", "lead[4].phase", "finite"),
        ("inf", "0.5", "0.0", "lead[4].start", "finite"),
        ("80.0", "2e6", "0.0", "lead[4].omega", "above the maximum"),
    ],
)
def test_a_sine_no_signal_can_be(tmp_path, capsys, start, omega, phase, named, says):
    path = _scenario(tmp_path, {}, SINE.format(start=start, omega=omega, phase=phase))
    err = _one_line_error(capsys, _simulate(path, tmp_path))
    assert named in err and says in err and str(path) in err


@pytest.mark.parametrize(
    ("key", "value", "says"),
    [
        ("duration", "inf", "duration: must be a finite number"),
        ("duration", "1e308", "duration: 1e+308 s is larger than any quantity"),
        ("duration", "1e9", "steps; an episode has at most 10,000,000"),
        ("control_period", "1e-300", "steps; an episode has at most 10,000,000"),
    ],
)
def test_an_episode_no_machine_can_record(tmp_path, capsys, key, value, says):
    err = _one_line_error(capsys, _simulate(_scenario(tmp_path, {key: value}), tmp_path))
    assert says in err


def test_a_rolling_resistance_time_of_inf_is_blamed_on_the_time(tmp_path, capsys):
    path = _scenario(tmp_path, {"rolling_resistance": "[[0.0, 0.015], [inf, 0.025]]"})
    err = _one_line_error(capsys, _simulate(path, tmp_path))
    assert "road.rolling_resistance[1][0]: must be a finite number" in err
    assert "coefficient" not in err


@pytest.mark.parametrize("kind", ["scenario", "campaign", "replay"])
def test_binary_files_are_named_not_decoded(tmp_path, capsys, kind):
    path = tmp_path / f"random.{kind}.toml"
    path.write_bytes(b"\x00\xff\xfe" + os.urandom(1997))
    v = str(tmp_path / "v")
    argv = {
        "scenario": _simulate(path, tmp_path),
        "campaign": ["verify", "--controller", "lbsc", "--campaign", str(path), "--out", v],
        "replay": ["replay", str(path)],
    }[kind]
    err = _one_line_error(capsys, argv)
    assert str(path) in err and "not UTF-8 text" in err


def test_an_fmu_with_an_absolute_member_path_is_refused(tmp_path, capsys):
    path = tmp_path / "evil.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription fmiVersion='2.0'/>")
        archive.writestr("/tmp/lbsc-evil.txt", "outside")
    with pytest.raises(
        FmuFileError, match=re.escape("outside its directory: '/tmp/lbsc-evil.txt'")
    ):
        open_fmu(path)
    err = _one_line_error(capsys, ["fmu", "info", str(path)])
    assert "refused" in err and not Path("/tmp/lbsc-evil.txt").exists()
