"""Bring your own FMU: the README's walkthrough, end to end, on a plant this project did not
build (a pythonfmu FMU made here from ``tests/data/byo/vessel.py``) whose variable names
follow none of lbsc-fmi's conventions; and bindings that do not fit their FMU."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy.util import read_csv

from lbsc_fmi.binding import binding_problems, load_problem, plant_fmu
from lbsc_fmi.cli import main
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.settings import RunSettings

DATA = Path(__file__).parent / "data" / "byo"
CONTROLLERS = ("lbsc", "lbsc-paper", "lbsc-n", "cbf-clf-qp", "gpas")


def _copy_walkthrough(dest: Path) -> Path:
    shutil.copytree(DATA, dest, ignore=shutil.ignore_patterns("*.fmu", "__pycache__"))
    return dest


@pytest.fixture(scope="module")
def byo(tmp_path_factory) -> Path:
    """A copy of the walkthrough's directory with ``Vessel.fmu`` built in it by pythonfmu."""
    root = _copy_walkthrough(tmp_path_factory.mktemp("byo").resolve() / "harbour")
    built = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", "vessel.py", "-d", "."],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stdout + built.stderr
    assert (root / "Vessel.fmu").is_file()
    return root


@pytest.fixture(scope="module")
def problem(byo) -> str:
    return str(byo / "problem.py")


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_problems_lists_the_builtins(capsys):
    code, out, _ = _run(capsys, "problems")
    assert code == 0
    names = {line.split()[0] for line in out.splitlines() if line[:1].isalpha()}
    assert {"ccc", "acc"} <= names
    assert "--problem path/to/problem.py" in out


def test_fmu_info_of_the_users_fmu(byo, problem, capsys):
    code, out, _ = _run(capsys, "fmu", "info", "--problem", problem)
    assert code == 0
    assert out.splitlines()[0] == str(byo / "Vessel.fmu")
    assert "FMI 2.0, model Vessel" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[4:] if line.strip()}
    assert rows["cmd.thrust_N"][1:4] == ["input", "continuous", "N"]
    assert rows["hull.mass_kg"][1:5] == ["parameter", "fixed", "kg", "400.0"]
    assert rows["Vessel.acc_mps2"][1:4] == ["output", "continuous", "m/s2"]
    # not built by this project's C pipeline
    with zipfile.ZipFile(byo / "Vessel.fmu") as fmu:
        md = ET.fromstring(fmu.read("modelDescription.xml"))
    assert md.get("generationTool", "").startswith("PythonFMU")


def test_simulate_lbsc_keeps_the_boat_off_the_pier(tmp_path, problem, capsys):
    out = tmp_path / "sim"
    code, printed, _ = _run(
        capsys, "simulate", "--problem", problem, "--controller", "lbsc", "--out", str(out)
    )
    assert code == 0, printed
    table = read_csv(out / "trajectory.csv")
    names = table.dtype.names
    assert names[0] == "time"
    for column in ("Vessel.pos_m", "Vessel.spd_mps", "Vessel.acc_mps2", "env.current_mps",
                   "env.wind_N", "cmd.thrust_N", "h_pier", "mu_hull"):  # fmt: skip
        assert column in names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["problem"] == "berthing" and summary["status"] == "completed"
    assert summary["steps"] == 1500 and summary["safety_violation_steps"] == 0
    assert (table["h_pier"] >= 0).all() and table["Vessel.pos_m"].max() < 40.0
    assert table["Vessel.pos_m"].max() > 39.0  # it did go all the way to the pier
    assert abs(table["cmd.thrust_N"]).max() <= 600.0 + 1e-9
    # the tide came from the CSV file next to the scenario (0.15 m/s at 10 s, linear)
    k = round(10.0 / 0.02)
    assert table["env.current_mps"][k] == pytest.approx(0.15)
    # LBSC learned the model error (the fouled hull, the tide and the wind)
    assert abs(table["mu_hull"][-200:]).max() > 0.01
    assert summary["gp_coverage"]["hull"] > 0.9


def test_compare_runs_all_four_controllers(tmp_path, problem, capsys):
    out = tmp_path / "compare"
    code, printed, _ = _run(capsys, "compare", "--problem", problem, "--out", str(out))
    assert code == 0, printed
    summary = json.loads((out / "summary.json").read_text())
    runs = summary["controllers"]
    assert set(runs) == set(CONTROLLERS)
    assert all(runs[c]["status"] == "completed" for c in CONTROLLERS)
    assert runs["lbsc"]["safety_violation_steps"] == 0
    # LBSC tracks the speed better than the nominal-model controller where it is free to
    assert runs["lbsc"]["phases"][0]["mae"] < runs["cbf-clf-qp"]["phases"][0]["mae"]
    for c in CONTROLLERS:
        assert c in printed


def test_verify_and_replay(tmp_path, problem, capsys):
    out = tmp_path / "verify"
    code, printed, _ = _run(
        capsys, "verify", "--problem", problem, "--controller", "lbsc", "--examples", "4",
        "--duration", "10", "--workers", "2", "--no-progress", "--accept-inconclusive",
        "--out", str(out),
    )  # fmt: skip
    assert code == 0, printed  # 4 scenarios show no target: INCONCLUSIVE, accepted
    for name in ("report.html", "summary.json", "junit.xml"):
        assert (out / name).is_file()
    summary = json.loads((out / "summary.json").read_text())
    verdicts = {r["id"]: r["verdict"] for r in summary["requirements"]}
    assert set(verdicts) == {"SAF-PIER", "STL-PIER", "STB-CLF", "INP-BOUNDS", "RT-SOLVED", "GP-COV"}
    assert set(verdicts.values()) <= {"PASS", "INCONCLUSIVE", "N/A"}
    assert summary["scenarios"]["total"] == 4 and summary["scenarios"]["errors"] == 0
    assert summary["verdict"] in ("PASS", "INCONCLUSIVE")
    assert ET.parse(out / "junit.xml").getroot().iter("testcase")
    assert "Vessel.pos_m" in (out / "report.html").read_text(encoding="utf-8")

    # LBSC-N (equal slack weights: safety is not first) is unsafe here, and the search finds
    # it; its counterexamples are replay files
    bad = tmp_path / "verify-lbsc-n"
    code, printed, _ = _run(
        capsys, "verify", "--problem", problem, "--controller", "lbsc-n", "--mode", "search",
        "--examples", "4", "--duration", "10", "--workers", "1", "--no-progress",
        "--no-compare", "--database", str(tmp_path / "db"), "--out", str(bad),
    )  # fmt: skip
    assert code == 1, printed
    replays = sorted((bad / "counterexamples").glob("*.toml"))
    assert replays
    code, printed, _ = _run(capsys, "replay", str(replays[0]))
    assert code == 1  # a failing scenario
    # the barrier monitor and its STL twin fail together, by the same margin
    assert "\nreproduced: SAF-PIER, STL-PIER violated again; no margin moved" in printed
    margins = dict(re.findall(r"^  (\S+) +fail +margin (\S+) m", printed, re.M))
    assert margins["SAF-PIER"] == margins["STL-PIER"]
    assert "NOT reproduced" not in printed


def test_report(tmp_path, problem, capsys):
    out = tmp_path / "report"
    code, printed, _ = _run(capsys, "report", "--problem", problem, "--out", str(out))
    assert code == 0, printed
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Berthing a boat" in html and "Water current" in html and "<svg" in html


# -- bindings that do not fit their FMU ------------------------------------------------------

BROKEN = {
    "missing": (
        'Measurement("Vessel.acc_mps2", "m/s2"',
        'Measurement("Vessel.accel_mps2", "m/s2"',
        ["measurement 'Vessel.accel_mps2' is not in the FMU", "Vessel.acc_mps2"],
    ),
    "causality": (  # an output declared as an (exogenous) input
        'Variable("env.wind_N", "N", "wind force on the boat")',
        'Variable("Vessel.drag_N", "N", "wind force on the boat")',
        ["exogenous input 'Vessel.drag_N' has causality 'output' in the FMU (needs input)"],
    ),
    "type": (
        'Variable("Vessel.spd0_mps", "m/s"),',
        'Variable("Vessel.spd0_mps", "m/s"),\n            Variable("Vessel.substeps"),',
        ["parameter 'Vessel.substeps' is of type Integer in the FMU (needs a real)"],
    ),
    "unit": (
        'Measurement("Vessel.pos_m", "m"',
        'Measurement("Vessel.pos_m", "ft"',
        ["measurement 'Vessel.pos_m' has unit 'm' in the FMU, the binding says 'ft'"],
    ),
}


def _broken_problem(byo: Path, kind: str) -> Path:
    old, new, _ = BROKEN[kind]
    text = (byo / "problem.py").read_text(encoding="utf-8")
    assert text.count(old) == 1, f"the walkthrough's problem.py no longer has {old!r}"
    path = byo / f"problem_{kind}.py"  # next to the FMU: the binding finds it from its file
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path.resolve()


@pytest.mark.parametrize("kind", sorted(BROKEN))
def test_a_binding_that_does_not_fit_its_fmu_is_refused(byo, kind, capsys):
    path = _broken_problem(byo, kind)
    expected = BROKEN[kind][2]
    with pytest.raises(ConfigError) as caught:
        load_problem(str(path))  # checked against the modelDescription at load
    message = str(caught.value)
    assert str(path) in message and str(byo / "Vessel.fmu") in message
    for part in expected:
        assert part in message
    # the command line says the same, without a traceback
    code, out, err = _run(capsys, "fmu", "info", "--problem", str(path))
    assert code == 2 and out == ""
    assert err.startswith("lbsc-fmi: error: problem 'berthing'") and "Traceback" not in err
    assert str(path) in err and all(part in err for part in expected)


@pytest.mark.parametrize("kind", ["missing", "causality"])
def test_a_run_checks_the_binding_before_anything_else(tmp_path, byo, kind, capsys):
    """Before the scenario file is read against the binding (so an output declared as an
    exogenous input is reported as that, not as a signal the scenario lacks)."""
    path = _broken_problem(byo, kind)
    code, _, err = _run(
        capsys, "simulate", "--problem", str(path), "--controller", "lbsc",
        "--out", str(tmp_path / "sim"),
    )  # fmt: skip
    assert code == 2 and "Traceback" not in err
    assert err.startswith(f"lbsc-fmi: error: problem 'berthing' ({path}) does not fit its FMU")
    assert all(part in err for part in BROKEN[kind][2])
    assert not (tmp_path / "sim" / "trajectory.csv").exists()


def test_binding_problems_lists_each_mismatch(byo):
    """The library's own report of the mismatches (what the error lists), and a binding that
    fits: no problems."""
    path = _broken_problem(byo, "unit")
    binding = _load_unchecked(path)
    assert binding_problems(binding, byo / "Vessel.fmu") == [BROKEN["unit"][2][0]]
    assert binding_problems(load_problem(str(byo / "problem.py")), byo / "Vessel.fmu") == []
    assert plant_fmu(load_problem(str(byo / "problem.py"))) == byo.resolve() / "Vessel.fmu"


def _load_unchecked(path: Path):
    """The binding a problem file defines, as the file says (no registry, no FMU check)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"unchecked_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.binding()


# -- the registry ----------------------------------------------------------------------------


def test_two_problem_files_with_the_same_names_are_two_problems(tmp_path):
    """Same file name, same module-level names, different directories: two problems."""
    one = _copy_walkthrough(tmp_path / "one")
    two = _copy_walkthrough(tmp_path / "two")
    text = (two / "problem.py").read_text(encoding="utf-8")
    (two / "problem.py").write_text(
        text.replace('name="berthing"', 'name="berthing-two"'), encoding="utf-8"
    )
    a, b = load_problem(str(one / "problem.py")), load_problem(str(two / "problem.py"))
    assert (a.name, b.name) == ("berthing", "berthing-two")
    assert a.ref != b.ref and a.source != b.source
    assert a.fmu.paths[2] == one.resolve() / "Vessel.fmu"  # each FMU relative to its file
    assert b.fmu.paths[2] == two.resolve() / "Vessel.fmu"
    assert a.control_problem is not b.control_problem  # two modules, two Berthing classes
    assert a.control_problem.__module__ != b.control_problem.__module__
    assert load_problem(str(one / "problem.py")) is a  # loaded once per file


# -- the README shows these files ------------------------------------------------------------


def _readme_blocks(language: str) -> list[list[str]]:
    readme = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")
    section = readme.split("\n## Bring your own FMU\n", 1)[1].split("\n## ", 1)[0]
    blocks = section.split(f"```{language}\n")[1:]
    return [block.split("```", 1)[0].splitlines() for block in blocks]


@pytest.mark.parametrize(
    ("language", "file"),
    [("python", "problem.py"), ("python", "symbolic.py"), ("toml", "scenarios/harbour.toml")],
)
def test_the_readme_excerpts_are_the_walkthroughs_files(language, file):
    lines = set((DATA / file).read_text(encoding="utf-8").splitlines())
    symbolic = file == "symbolic.py"  # its block is the one that defines berthing_model
    blocks = [
        b
        for b in _readme_blocks(language)
        if "entry-points" not in b[0]
        and (language != "python" or ("berthing_model" in b[0]) == symbolic)
    ]
    assert blocks
    for block in blocks:
        for line in block:
            if line.strip() not in ("", "..."):
                assert line in lines, f"README line not in tests/data/byo/{file}: {line!r}"


def test_the_symbolic_way_decides_as_the_numpy_way(byo, problem, tmp_path):
    """The walkthrough's problem written once as expressions (symbolic.py): the same
    decisions as the NumPy way (problem.py) within 1e-9, on both cores; on the compiled core
    its rows come from the generated C kernel, and it exports as a native controller FMU
    (where the NumPy way gets a one-line error naming the symbolic way)."""
    import numpy as np

    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.export.controller import export_controller
    from lbsc_fmi.master.cosim import run_episode

    numpy_way, symbolic = load_problem(problem), load_problem(str(byo / "symbolic.py"))
    scenario = numpy_way.load_scenario()
    for core in ("compiled", "reference"):
        inputs = []
        for binding, compiled_rows in ((numpy_way, False), (symbolic, core == "compiled")):
            controller = make_controller("lbsc", scenario, core=core)
            run = run_episode(
                scenario, controller, problem=binding, settings=RunSettings(binding.name, core=core)
            )
            assert run.completed, run.reason
            assert (controller.kernel_ is not None) == compiled_rows
            inputs.append(np.asarray(run.trajectory["cmd.thrust_N"][: run.trajectory.n]))
        a, b = inputs
        assert len(a) == len(b) > 100 and np.ptp(a) > 10.0
        assert np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a))) < 1e-9, core
    fmu = export_controller(symbolic, "lbsc", tmp_path / "boat.fmu", runtime="native")
    assert fmu.is_file()
    with pytest.raises(ConfigError, match="write it symbolically"):
        export_controller(numpy_way, "lbsc", tmp_path / "no.fmu", runtime="native")


def test_a_users_problem_runs_the_compiled_gp_and_qp_as_the_reference(problem):
    """A user's problem has no compiled constraint assembly (its f, g, h, V are Python): the
    compiled core's controller assembles the rows in Python and runs the compiled GP, QP and
    FMI calls, with the reference's decisions (inputs within 1e-9 relative, GP within 1e-10)."""
    import numpy as np

    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.master.cosim import run_episode

    binding = load_problem(problem)
    scenario = binding.load_scenario()
    runs = {}
    for core in ("compiled", "reference"):
        controller = make_controller("lbsc", scenario, core=core)
        runs[core] = run_episode(
            scenario, controller, problem=binding, settings=RunSettings(binding.name, core=core)
        )
        assert runs[core].completed, runs[core].reason
        assert controller.kernel_ is None  # the rows were assembled in Python on both
    fast, ref = runs["compiled"].trajectory, runs["reference"].trajectory
    assert fast.n == ref.n > 100
    control = binding.control_problem(scenario)
    for name, rtol in [
        *((u, 1e-9) for u in control.input_names),
        *((f"{k}_{ch}", 1e-10) for ch in control.channel_names for k in ("mu", "sigma")),
    ]:
        a, b = fast[name], ref[name]
        scale = float(np.max(np.abs(b)))
        assert np.all(
            np.abs(a - b) <= rtol * np.maximum(np.abs(a), np.abs(b)) + 1e-3 * rtol * scale
        ), name
