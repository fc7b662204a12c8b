"""The native controller FMU (``export controller --runtime native``): the PythonFMU export's
interface, nothing but libm at run time, every design parameter applied as the Python
controller applies it (or refused, saying why), and what it cannot take named.

Its decisions against the native master are in tests/test_export_controller.py (fmpy,
in-process, both runtimes) and tests/test_engines_fresh.py (libcosim, FMPy's SSP runner and a
C master, each in a fresh process; sanitizers; many runs).
"""

from __future__ import annotations

import math
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.cli import main
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.config import apply_design, design_parameters
from lbsc_fmi.export.controller import export_controller, prepare_export
from lbsc_fmi.export.native import native_config, roles
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.problems.ccc.problem import CccProblem
from lbsc_fmi.record.schema import TIMING_COLUMNS

HERE = Path(__file__).parent
HEADERS = HERE.parent / "fmus" / "third_party" / "fmi"


@pytest.fixture(scope="module")
def native(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], Path]:
    root = tmp_path_factory.mktemp("native")
    return {
        (p, v): export_controller(p, "lbsc", root / f"{p}-{v}.fmu", fmi_version=v, runtime="native")
        for p in ("ccc", "acc")
        for v in (2, 3)
    }


def _slave(path: Path, name: str = "c") -> tuple[Any, dict[str, int]]:
    md = read_model_description(str(path))
    cls = FMU2Slave if md.fmiVersion == "2.0" else FMU3Slave
    fmu = cls(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def _variables(path: Path) -> list[tuple[Any, ...]]:
    md = read_model_description(str(path))
    return [
        (
            v.name,
            v.valueReference,
            v.causality,
            v.variability,
            v.type,
            v.unit,
            v.start,
            v.min,
            v.max,
            v.description,
        )
        for v in md.modelVariables
    ]


@pytest.mark.parametrize("version", [2, 3])
def test_the_native_fmu_has_the_pythonfmu_exports_interface(
    native: dict[tuple[str, int], Path], version: int, tmp_path: Path
) -> None:
    """The same variables, value references, causalities, variabilities, types, units,
    start values, ranges and descriptions as the PythonFMU export of the same controller."""
    pytest.importorskip("pythonfmu")
    pytest.importorskip("pythonfmu3")
    python = export_controller(
        "ccc", "lbsc", tmp_path / "p.fmu", fmi_version=version, runtime="python"
    )
    ours, theirs = _variables(native[("ccc", version)]), _variables(python)
    assert len(ours) == len(theirs) > 60
    for mine, reference in zip(ours, theirs, strict=True):
        assert mine == reference, mine[0]


def test_it_needs_nothing_but_libm(native: dict[tuple[str, int], Path], tmp_path: Path) -> None:
    """No libpython, no NumPy, no BLAS: the binary links the C library and libm only, and
    says so (documentation/index.html, the model description)."""
    for (problem, version), path in native.items():
        folder = Path(extract(str(path), str(tmp_path / f"{problem}{version}")))
        (binary,) = (folder / "binaries").glob("*/*.so")
        if shutil.which("ldd"):
            linked = subprocess.run(["ldd", str(binary)], capture_output=True, text=True).stdout
            names = {line.split()[0] for line in linked.splitlines() if line.strip()}
            assert names <= {"linux-vdso.so.1", "libm.so.6", "libc.so.6"} | {
                n for n in names if n.startswith(("/lib", "/usr/lib")) and "ld-linux" in n
            }, names
        if shutil.which("nm"):
            symbols = subprocess.run(
                ["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True
            ).stdout.split()
            exported = [s for s in symbols if s.startswith(("fmi2", "fmi3"))]
            assert exported and all(s.startswith(f"fmi{version}") for s in exported)
            assert not any(s.startswith(("lbsc_", "Py")) for s in symbols)
        docs = (folder / "documentation" / "index.html").read_text(encoding="utf-8")
        assert "libm" in docs and binary.parent.name in docs and "cc -std=c99" in docs
        md = (folder / "modelDescription.xml").read_text(encoding="utf-8")
        assert "libm" in md and 'needsExecutionTool="false"' in md
        assert (folder / "sources" / "controller.c").is_file()


def _python_first_decision(problem: str, scenario: Any) -> dict[str, float]:
    binding = load_problem(problem)
    controller = make_controller("lbsc", scenario)
    controller.start(binding.control_problem(scenario))
    decision = controller.step(0.0, initial_outputs(binding, scenario))
    from lbsc_fmi.record.columns import ProblemNames, values_at
    from lbsc_fmi.record.schema import diagnostics_layout

    layout = diagnostics_layout(ProblemNames.of(binding, binding.control_problem(scenario)))
    values = values_at(layout, decision, 0.0, 0.0)
    out = dict(zip(layout.names, values.tolist(), strict=True))
    out[binding.input_names[0]] = float(decision.u[0])
    return out


@pytest.mark.parametrize("problem", ["ccc", "acc"])
def test_every_design_parameter_takes_effect_as_in_python(
    native: dict[tuple[str, int], Path], problem: str
) -> None:
    """Each design parameter set to another value before initialization: the native FMU's
    first decision and diagnostics are the Python controller's for the scenario with that
    value (a parameter this controller does not read changes nothing)."""
    binding = load_problem(problem)
    base = binding.load_scenario()
    prepared = prepare_export(binding, "lbsc", "x.fmu", base)
    constants = tuple(float(v) for v in make_kernel_constants(problem, base))
    found = roles(prepared, constants)
    assert "fixed" not in found.values()
    moved = 0
    for p in design_parameters(base.design):
        value: Any = (
            (not p.value)
            if p.kind == "Boolean"
            else (int(p.value) + 1 if p.kind == "Integer" else float(p.value) * 1.25 + 0.125)
        )
        scenario = base.replace(design=apply_design(base.design, {p.name: value}))
        if binding.validate_scenario(scenario):
            continue
        expected = _python_first_decision(problem, scenario)
        fmu, vr = _slave(native[(problem, 2)])
        setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean}
        setter[p.kind]([vr[p.name]], [value])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for name, want in expected.items():
            if name in TIMING_COLUMNS:
                continue
            reader = fmu.getInteger if name in ("qp_status", "stability_traded") else fmu.getReal
            got = reader([vr[name]])[0]
            assert got == want or (math.isnan(got) and math.isnan(want)), (p.name, name)
        fmu.freeInstance()
        moved += expected != _python_first_decision(problem, base)
    assert moved >= 5  # the parameters do change the decision: a real comparison


def make_kernel_constants(problem: str, scenario: Any) -> tuple[float, ...]:
    binding = load_problem(problem)
    controller = make_controller("lbsc", scenario, core="compiled")
    controller.start(binding.control_problem(scenario))
    return tuple(controller.kernel_.constants())


def test_a_parameter_the_binary_cannot_recompute_is_refused_by_name(
    native: dict[tuple[str, int], Path], tmp_path: Path
) -> None:
    """A parameter whose role is ``fixed`` keeps its exported value: another one fails
    initialization with a message naming it (here design.clf_rate, made fixed by hand)."""
    folder = Path(extract(str(native[("ccc", 2)]), str(tmp_path / "fmu")))
    config = folder / "resources" / "lbsc_native.txt"
    lines = config.read_text(encoding="utf-8").splitlines()
    edited = [
        " ".join([*line.split()[:-1], "fixed"])
        if line.startswith("param design.clf_rate ")
        else line
        for line in lines
    ]
    assert edited != lines
    config.write_text("\n".join(edited) + "\n", encoding="utf-8")
    md = read_model_description(str(folder / "modelDescription.xml"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for value, fails in ((0.6, False), (0.7, True)):
        fmu = FMU2Slave(  # one per run: fmpy's freeInstance unloads the binary
            guid=md.guid,
            unzipDirectory=str(folder),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="c",
        )
        fmu.instantiate()
        fmu.setReal([vr["design.clf_rate"]], [value])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if fails:
            with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
                fmu.exitInitializationMode()
        else:
            fmu.exitInitializationMode()
        fmu.freeInstance()


def test_what_the_native_fmu_cannot_take_is_named_in_one_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ccc = load_problem("ccc")
    with pytest.raises(ConfigError, match=r"^controller 'gpas'.*--runtime python"):
        export_controller(ccc, "gpas", tmp_path / "g.fmu", runtime="native")
    # a problem whose rows are NumPy callables (no C kernel)
    monkeypatch.setattr(CccProblem, "step_kernel", lambda self, *a: None)
    prepared = prepare_export(ccc, "lbsc", tmp_path / "n.fmu", ccc.load_scenario())
    with pytest.raises(ConfigError, match=r"no C step kernel.*--runtime python") as caught:
        native_config(prepared)
    assert "\n" not in str(caught.value)
    # the command line: one line on stderr, no traceback, the PythonFMU way named
    code = main(
        ["export", "controller", "--controller", "gpas", "--runtime", "native", "--out",
         str(tmp_path / "g.fmu")]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code != 0 and "--runtime python" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_the_export_is_reproducible_and_exports_share_one_binary(tmp_path: Path) -> None:
    """The binary depends on the sources only (built once, cached); what an export runs is
    in its resources: two exports of different controllers carry the same binary."""
    a = export_controller("ccc", "lbsc", tmp_path / "a.fmu", runtime="native")
    b = export_controller("ccc", "lbsc", tmp_path / "b.fmu", runtime="native")
    c = export_controller("ccc", "cbf-clf-qp", tmp_path / "c.fmu", runtime="native")
    assert a.read_bytes() == b.read_bytes()
    binaries = []
    for path in (a, c):
        with zipfile.ZipFile(path) as archive:
            (name,) = [n for n in archive.namelist() if n.startswith("binaries/")]
            binaries.append((name, archive.read(name)))
    assert binaries[0] == binaries[1]
    assert a.read_bytes() != c.read_bytes()  # the resources differ


def test_two_instances_of_one_native_fmu_are_independent(
    native: dict[tuple[str, int], Path],
) -> None:
    """Two instances in one process, stepped in turns with different measurements: each
    decides as it does alone."""

    def run(fmus: list[Any], vr: dict[str, int], shifts: list[float]) -> list[list[float]]:
        out: list[list[float]] = [[] for _ in fmus]
        for fmu in fmus:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        for k in range(60):
            for i, fmu in enumerate(fmus):
                fmu.setReal([vr["v4"]], [18.0 + shifts[i]])
                fmu.doStep(k * 0.02, 0.02)
                out[i].append(fmu.getReal([vr["u4"]])[0])
        for fmu in fmus:
            fmu.freeInstance()
        return out

    path = native[("ccc", 2)]
    a, vr = _slave(path, "a")
    b, _ = _slave(path, "b")
    together = run([a, b], vr, [0.0, 6.0])
    alone = [run([_slave(path, "c")[0]], vr, [shift])[0] for shift in (0.0, 6.0)]
    assert together == alone
    assert together[0] != together[1]


def test_fmusim_runs_the_native_controller_without_python(tmp_path: Path) -> None:
    """The Reference FMUs' fmusim (when ``$LBSC_FMI_FMUSIM`` or the PATH has it; CI cannot
    fetch it) runs the FMI 3.0 controller with no environment variable but PATH, on the
    measurements the native master recorded: its decisions within 1e-9 of the master's."""
    from lbsc_fmi.bench.engines import _fmusim, _replay_table, fmusim_command

    command = fmusim_command()
    if command is None:
        pytest.skip("no fmusim here (set $LBSC_FMI_FMUSIM)")
    binding = load_problem("ccc")
    scenario = binding.load_scenario().replace(duration=20.0)
    fmu = export_controller(
        binding, "lbsc", tmp_path / "c.fmu", scenario=scenario, fmi_version=3, runtime="native"
    )
    record = run_episode(scenario, make_controller("lbsc", scenario), problem=binding).trajectory
    table = tmp_path / "y.csv"
    h, n = scenario.control_period, scenario.n_steps
    _replay_table(binding, record, h, table)
    _, decided = _fmusim(command, fmu, table, n, h, "u4", tmp_path / "out.csv")
    expected = np.asarray(record["u4"][:n], dtype=float)
    assert len(decided) == n and np.ptp(expected) > 100.0
    assert np.max(np.abs(decided - expected) / np.maximum(1.0, np.abs(expected))) < 1e-9


def test_sensor_noise_aware_noise_floors_are_the_pythons(tmp_path: Path) -> None:
    """A scenario with measurement noise: LBSC bounds each channel's noise variance below by
    the noise propagated to its target (finite differences through the kernel in C, NumPy in
    Python); 40 decisions on the same measurements are the Python controller's to the bit."""
    from lbsc_fmi.scenario.files import scenario_to_dict

    binding = load_problem("ccc")
    data = scenario_to_dict(binding.load_scenario())
    data["sensors"].update(position_noise=0.05, velocity_noise=0.02, acceleration_noise=0.05)
    scenario = binding.scenario_from_dict(data)
    path = export_controller(
        binding, "lbsc", tmp_path / "c.fmu", scenario=scenario, runtime="native"
    )
    controller = make_controller("lbsc", scenario)
    controller.start(binding.control_problem(scenario))
    fmu, vr = _slave(path)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    y0 = initial_outputs(binding, scenario)
    refs = [vr[m] for m in binding.measurement_names]
    for k in range(40):
        y = y0 + 0.01 * k
        decision = controller.step(k * 0.02, y)
        fmu.setReal(refs, list(y))
        fmu.doStep(k * 0.02, 0.02)
        got = fmu.getReal([vr["u4"], vr["sigma_car4"], vr["sigma_car3"]])
        assert got == [float(decision.u[0]), *decision.sigma], k
    fmu.freeInstance()
    assert controller.learners_ is not None and min(controller.learners_.noise_floor) > 1e-3
