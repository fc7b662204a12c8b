"""The user's nominal controller FMU in the exported loop (``lbsc-fmi export ssp``): a cruise
control that knows nothing of the car ahead (tests/data/nominal/speed_controller.py, built by
pythonfmu) is the reference input u_ref, lbsc a pure safety filter (``clf_row = false``) on
the ACC plant; the SSP holds the three FMUs (and the scenario source), wired plant ->
nominal -> controller -> plant, and runs in libcosim as the native master runs the same
scenario when it emulates libcosim (Jacobi coupling, libcosim's nanosecond clock).

FMPy's SSP runner runs the same archive; it exchanges no value before its first step, so
its first two references differ (the controller's reference input starts at 0, the nominal
controller's first command is for a speed of 0), which the native master does not emulate:
its run is checked against the cruise control's law, not against the native master.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from lxml import etree
from nominal_fmu import build_nominal

from lbsc_fmi.binding.registry import plant_fmu
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.engines import run_in_engine
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.controller import export_controller
from lbsc_fmi.export.loop import export_loop
from lbsc_fmi.export.ssp import SSD_FILE, ssp_problems
from lbsc_fmi.master.cosim import RunResult, run_episode
from lbsc_fmi.master.truth import barrier_values
from lbsc_fmi.record.schema import TIMING_COLUMNS, RecordSchema
from lbsc_fmi.settings import FMPY_SSP, LIBCOSIM, RunSettings

pytest.importorskip("pythonfmu")
pytest.importorskip("libcosimpy")

from test_nominal_fmu import filtered_scenario

SPAN = 2 * 4855.95  # u_max - u_min of the ACC wheel force
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}


@pytest.fixture(scope="module")
def nominal_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_nominal(tmp_path_factory.mktemp("nominal"))


def _law(v: Any, kp: float = 0.8, v_set: float = 24.0) -> Any:
    """The cruise control's command for the speed v (the FMU's law)."""
    v = np.asarray(v, dtype=float)
    force = 0.1 + 5.0 * v + 0.25 * v * v + 1650.0 * kp * (v_set - v)
    return np.clip(force, -4855.95, 4855.95)


def _true_h(binding: Any, scenario: Any, run: RunResult) -> np.ndarray:
    values = barrier_values(binding, binding.control_problem(scenario), run.trajectory)
    return np.asarray(values["h"])


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def _signals(binding: Any, run: RunResult) -> np.ndarray:
    """Positions, velocities, the applied input and u_ref: what the agreement is judged on."""
    traj = run.trajectory
    names = [m.name for m in binding.measurements if m.noise in ("position", "velocity")]
    return np.column_stack([traj[n] for n in (*names, *binding.input_names, "u_ref_F_w")])


def _assert_filters(binding: Any, scenario: Any, run: RunResult, safe_from: int = 0) -> None:
    """Safe (from step ``safe_from`` on), u = u_ref where no barrier binds, and the filter
    acts where one does."""
    traj = run.trajectory
    assert np.min(_true_h(binding, scenario, run)[safe_from:]) >= -1e-6
    change = np.abs(traj["intervention_F_w"])
    free = traj["safety_residual"] < -1e-6 * SPAN  # no barrier binds
    assert free.sum() > 100 and (~free).sum() > 100  # both happen in this run
    assert np.max(change[free]) <= 1e-9 * SPAN
    assert np.max(change[~free]) > 100.0
    assert np.all(np.isnan(traj["slack_stability"]))  # no CLF row
    assert not np.any(traj["stability_traded"])


@pytest.fixture(scope="module")
def filtered(nominal_fmu: Path) -> tuple[Any, Any]:
    return filtered_scenario(nominal_fmu)


@pytest.fixture(scope="module")
def libcosim_run(filtered: tuple[Any, Any]) -> RunResult:
    binding, scenario = filtered
    return run_in_engine(scenario, "lbsc", engine="libcosim", problem=binding)


def test_the_archive_holds_the_nominal_fmu_wired_between_plant_and_controller(
    filtered: tuple[Any, Any], nominal_fmu: Path, tmp_path: Path
) -> None:
    binding, scenario = filtered
    loop = export_loop(binding, "lbsc", tmp_path / "loop.ssp", scenario=scenario)
    assert loop.components == ("source", "plant", "nominal", "controller")
    assert ssp_problems(loop.path) == []
    with zipfile.ZipFile(loop.path) as archive:
        root = etree.fromstring(archive.read(SSD_FILE))
        assert archive.read("resources/nominal.fmu") == nominal_fmu.read_bytes()  # as it is
        archive.extract("resources/controller.fmu", tmp_path)
    wires = {
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iterfind(".//ssd:Connection", NS)
    }
    assert {
        ("plant", "v", "nominal", "speed"),
        ("nominal", "force", "controller", "reference_F_w"),
        ("controller", "F_w", "plant", "F_w"),
        ("plant", "v", "controller", "v"),
        ("source", "v_lead", "plant", "v_lead"),
    } <= wires
    assert len(wires) == 1 + 1 + 1 + 1 + len(binding.measurement_names)
    nominal = root.find(".//ssd:Component[@name='nominal']", NS)
    assert nominal is not None
    parameters = {
        p.get("name"): float(p[0].get("value"))
        for p in nominal.iterfind(".//ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS)
    }
    assert parameters == {"kp": 0.8, "v_set": 24.0}
    # the controller: the reference input after the measurements, exactly the record's
    # diagnostics after the controlled input
    assert validate_fmu(str(tmp_path / "resources" / "controller.fmu")) == []
    md = read_model_description(str(tmp_path / "resources" / "controller.fmu"))
    by_name = {v.name: v for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == [*binding.measurement_names, "reference_F_w"]
    assert float(by_name["reference_F_w"].start) == 0.0 and by_name["reference_F_w"].unit == "N"
    schema = RecordSchema.of(binding, binding.control_problem(scenario))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == ["F_w", *schema.diagnostics.names]
    assert {"u_ref_F_w", "intervention_F_w", "stability_traded"} <= set(outputs)
    assert by_name["stability_traded"].type == "Integer"


def test_libcosim_runs_the_filtered_loop_like_the_native_master(
    filtered: tuple[Any, Any], libcosim_run: RunResult
) -> None:
    binding, scenario = filtered
    run = libcosim_run
    assert run.completed and run.trajectory.n == scenario.n_steps == 2000
    assert run.engine == "libcosim" and run.coupling == "jacobi"
    _assert_filters(binding, scenario, run)
    # libcosim's initialization passes bring the nominal's command for y_0 before the first
    # decision; then each step's reference is its command for the step before's speed
    traj = run.trajectory
    v, u_ref = traj["v"], traj["u_ref_F_w"]
    assert u_ref[0] == _law(v[0])
    np.testing.assert_array_equal(u_ref[1:], _law(v[:-1]))
    # the native master, emulating libcosim, with the nominal FMU stepped Jacobi-style
    jacobi = scenario.replace(coupling="jacobi")
    native = run_episode(
        jacobi,
        make_controller("lbsc", jacobi),
        problem=binding,
        settings=RunSettings(emulation=LIBCOSIM),
    )
    assert native.completed
    assert _relative(_signals(binding, run), _signals(binding, native)) < 1e-9
    diagnostics = RecordSchema.of(binding, binding.control_problem(scenario)).diagnostics
    for name in diagnostics.names:
        if name not in TIMING_COLUMNS:
            got, want = run.trajectory[name], native.trajectory[name]
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9, err_msg=name)


def test_fmpy_runs_the_filtered_loop_with_its_own_start(filtered: tuple[Any, Any]) -> None:
    """FMPy's SSP runner with four components: its connectors all start at 0 and carry
    nothing before the first step, so the first reference is the controller's start value
    and the second the nominal's command for a speed of 0; FMPy ignores ParameterBindings,
    so the nominal's parameters are passed as FMPy's parameter_set (kp here is not the
    FMU's default). Its first step also runs the plant with the lead's speed 0 (the scenario
    source's connector too starts at 0): at t_1 the lead seems to stand 0.4 m closer, h < 0
    for that one sample, in any loop FMPy runs (the native master's FMPy emulation records
    the same), and so does the native master emulating FMPy's runner."""
    binding, scenario = filtered
    reference = dataclasses.replace(scenario.reference_input, parameters={"kp": 0.6})
    scenario = scenario.replace(reference_input=reference)
    run = run_in_engine(scenario, "lbsc", engine="fmpy-ssp", problem=binding)
    assert run.completed and run.trajectory.n == scenario.n_steps
    traj = run.trajectory
    v, u_ref = traj["v"], traj["u_ref_F_w"]
    assert u_ref[0] == 0.0 and traj["F_w"][0] == 0.0
    assert u_ref[1] == _law(0.0, kp=0.6)
    np.testing.assert_array_equal(u_ref[2:], _law(v[1:-1], kp=0.6))
    assert traj["z_dot"][1] == -v[1]  # the plant's step 0 ran with v_lead = 0
    assert _true_h(binding, scenario, run)[1] < 0.0
    _assert_filters(binding, scenario, run, safe_from=2)
    # the native master emulating FMPy's runner (the nominal's first step too) agrees
    jacobi = scenario.replace(coupling="jacobi")
    native = run_episode(
        jacobi,
        make_controller("lbsc", jacobi),
        problem=binding,
        settings=RunSettings(emulation=FMPY_SSP),
    )
    assert native.completed
    np.testing.assert_array_equal(native.trajectory["u_ref_F_w"][:2], u_ref[:2])
    assert _relative(_signals(binding, run), _signals(binding, native)) < 1e-9


def _instantiate(path: Path) -> tuple[FMU2Slave, dict[str, int]]:
    md = read_model_description(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="controller",
    )
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def test_the_first_decision_follows_the_reference_input_in_initialization(
    filtered: tuple[Any, Any], tmp_path: Path
) -> None:
    """An engine's initialization passes bring the nominal's command after the plant's
    state: a change of the reference input takes the first decision again (from scratch);
    do_step at t_0 keeps it, and each later decision takes the reference then in effect."""
    binding, scenario = filtered
    path = export_controller(binding, "lbsc", tmp_path / "c.fmu", scenario=scenario)
    fmu, vr = _instantiate(path)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    u, ref, intervention = vr["F_w"], vr["reference_F_w"], vr["intervention_F_w"]
    tolerance = 1e-9 * SPAN
    got = fmu.getReal([vr["u_ref_F_w"], u, intervention])  # from the start value 0
    assert got[0] == 0.0 and abs(got[1]) <= tolerance  # far from the lead: u = u_ref
    fmu.setReal([ref], [1234.5])
    got = fmu.getReal([vr["u_ref_F_w"], u, intervention])
    assert got[0] == 1234.5 and got[1] == pytest.approx(1234.5, abs=tolerance)
    assert got[2] == got[1] - got[0]
    first = got[1]
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.02)
    assert fmu.getReal([u]) == [first]
    fmu.setReal([ref], [-321.0])
    fmu.doStep(0.02, 0.02)
    got = fmu.getReal([vr["u_ref_F_w"], u])
    assert got[0] == -321.0 and got[1] == pytest.approx(-321.0, abs=tolerance)
    fmu.terminate()
    fmu.freeInstance()


def test_an_fmi3_nominal_fmu_is_refused_for_the_loop(
    filtered: tuple[Any, Any], tmp_path: Path
) -> None:
    """libcosim and FMPy's SSP runner read FMI 2.0 only; the native master runs FMI 3.0."""
    binding, scenario = filtered
    fmi3 = plant_fmu(binding, 3)  # any FMI 3.0 FMU with a Real output: the plant's
    reference = dataclasses.replace(
        scenario.reference_input, path=str(fmi3), inputs={}, outputs={"F_w": "v"}, parameters={}
    )
    scenario = scenario.replace(reference_input=reference)
    assert binding.validate_scenario(scenario) == []
    with pytest.raises(ConfigError, match=r"reference_input.path: .* FMI 3.0 FMU"):
        export_loop(binding, "lbsc", tmp_path / "loop.ssp", scenario=scenario)
    assert not (tmp_path / "loop.ssp").exists()


def test_the_cli_exports_the_loop_with_the_nominal_fmu_and_runs_it(
    filtered: tuple[Any, Any], nominal_fmu: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """``lbsc-fmi export ssp`` from a scenario file whose reference input is the nominal FMU
    (a path relative to the file), and ``simulate --engine libcosim`` on it."""
    from lbsc_fmi.cli import main
    from lbsc_fmi.scenario.files import save_scenario
    from lbsc_fmi.schema import read_toml

    _, scenario = filtered
    shutil.copy(nominal_fmu, tmp_path / "cruise.fmu")
    file = save_scenario(scenario.replace(duration=4.0), tmp_path / "filtered.toml")
    data = read_toml(file, "scenario file")
    data["reference_input"]["path"] = "cruise.fmu"
    file.write_text(tomli_w.dumps(data), encoding="utf-8")
    out = tmp_path / "loop.ssp"
    args = ["--problem", "acc", "--scenario", str(file), "--controller", "lbsc"]
    assert main(["export", "ssp", *args, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "source, plant, nominal, controller" in printed
    assert "nominal.force -> controller.reference_F_w" in printed and "parameter_set" in printed
    with zipfile.ZipFile(out) as archive:
        assert archive.read("resources/nominal.fmu") == nominal_fmu.read_bytes()
    assert main(["simulate", *args, "--engine", "libcosim", "--out", str(tmp_path / "run")]) == 0
    shown = json.loads(capsys.readouterr().out.splitlines()[0])
    assert shown["engine"] == "libcosim" and shown["status"] == "completed"
