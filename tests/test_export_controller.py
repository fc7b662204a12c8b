"""The exported controller FMU (``lbsc-fmi export controller``): valid FMI 2.0 and 3.0, the
interface the binding names, the initialization and sampling semantics, and the same decisions
as the native master when an independent fmpy loop drives it."""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu
from lxml import etree

from lbsc_fmi.binding.registry import load_problem, plant_fmu
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.controller import RUNTIMES, controller_interface, export_controller
from lbsc_fmi.export.native import NATIVE_CONTROLLERS
from lbsc_fmi.export.runtime import ControllerRuntime
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.record import schema as record_schema
from lbsc_fmi.record.columns import ColumnGroup, ColumnKind
from lbsc_fmi.record.schema import TIMING_COLUMNS, RecordSchema

pytest.importorskip("pythonfmu")
pytest.importorskip("pythonfmu3")

CCC = load_problem("ccc")
ACC = load_problem("acc")


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str, int, str], Path]:
    """Every controller on CCC in FMI 2 and 3, and LBSC on ACC in FMI 2 and 3, as PythonFMU
    and (every controller but GPAS) native."""
    root = tmp_path_factory.mktemp("exported")
    out = {}
    cases = [("ccc", c, v) for c in CONTROLLERS for v in (2, 3)]
    cases += [("acc", "lbsc", 2), ("acc", "lbsc", 3)]
    for problem, controller, version in cases:
        for runtime in RUNTIMES:
            if runtime == "native" and controller not in NATIVE_CONTROLLERS:
                continue
            path = root / f"{problem}-{controller}-{version}-{runtime}.fmu"
            out[(problem, controller, version, runtime)] = export_controller(
                problem, controller, path, fmi_version=version, runtime=runtime
            )
    return out


def _runtimes(controller: str) -> list[str]:
    return [r for r in RUNTIMES if r == "python" or controller in NATIVE_CONTROLLERS]


def _instantiate(path: Path, name: str = "controller") -> tuple[Any, dict[str, int]]:
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU2Slave if md.fmiVersion == "2.0" else FMU3Slave
    fmu = cls(
        guid=md.guid,  # fmpy keeps FMI 3's instantiationToken here too
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    return fmu, vr


def _set(fmu: Any, refs: list[int], values: Any) -> None:
    (fmu.setReal if isinstance(fmu, FMU2Slave) else fmu.setFloat64)(
        refs, [float(v) for v in values]
    )


def _get(fmu: Any, refs: list[int]) -> list[float]:
    return list((fmu.getReal if isinstance(fmu, FMU2Slave) else fmu.getFloat64)(refs))


def _enter_init(fmu: Any) -> None:
    if isinstance(fmu, FMU2Slave):
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)


def _get_int(fmu: Any, refs: list[int]) -> list[int]:
    return list((fmu.getInteger if isinstance(fmu, FMU2Slave) else fmu.getInt32)(refs))


def _gauss_seidel(
    binding: Any,
    scenario: Any,
    controller_fmu: Path,
    version: int,
    watch: dict[str, list[float]] | None = None,
    integers: tuple[str, ...] = (),
) -> np.ndarray:
    """A plain-fmpy Gauss-Seidel master: plant outputs at t_k -> controller -> plant step.
    ``watch``: the controller outputs to collect after each step (``integers`` among them
    read as Integer)."""
    plant, pv = _instantiate(plant_fmu(binding, version), "plant")
    start = binding.start_values(scenario)
    _enter_init(plant)
    _set(plant, [pv[k] for k in start], start.values())
    exo = binding.exogenous_inputs(scenario)
    e_refs = [pv[n] for n in binding.exogenous_names]
    _set(plant, e_refs, exo.values[0])
    plant.exitInitializationMode()
    control, cv = _instantiate(controller_fmu)
    y_refs = [pv[n] for n in binding.measurement_names]
    _enter_init(control)
    _set(control, [cv[n] for n in binding.measurement_names], _get(plant, y_refs))
    control.exitInitializationMode()
    h = scenario.control_period
    u_refs = [cv[n] for n in binding.input_names]
    inputs = []
    for k in range(scenario.n_steps):
        _set(plant, e_refs, exo.values[k])
        _set(control, [cv[n] for n in binding.measurement_names], _get(plant, y_refs))
        control.doStep(k * h, h)
        u = _get(control, u_refs)
        for name, seen in (watch or {}).items():
            get = _get_int if name in integers else _get
            seen.extend(get(control, [cv[name]]))
        _set(plant, [pv[n] for n in binding.input_names], u)
        plant.doStep(k * h, h)
        inputs.append(u)
    for fmu in (control, plant):
        fmu.terminate()
        fmu.freeInstance()
    return np.array(inputs)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize(
    ("controller", "runtime"), [(c, r) for c in CONTROLLERS for r in _runtimes(c)]
)
def test_every_export_passes_fmpy_validation(
    exported: dict[tuple[str, str, int, str], Path], controller: str, version: int, runtime: str
) -> None:
    assert validate_fmu(str(exported[("ccc", controller, version, runtime)])) == []


def test_the_interface_is_the_bindings_with_units_ranges_and_requirements(
    exported: dict[tuple[str, str, int, str], Path],
) -> None:
    path = exported[("ccc", "lbsc", 2, "python")]
    md = read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    scenario = CCC.load_scenario()
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == list(CCC.measurement_names)
    assert by_name["v4"].unit == "m/s" and by_name["F4"].unit == "N"
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == ["u4", *controller_interface(CCC, scenario)]
    control = CCC.control_problem(scenario)
    assert (
        float(by_name["u4"].min) == control.u_min[0]
        and float(by_name["u4"].max) == control.u_max[0]
    )
    assert by_name["qp_status"].type == "Integer"
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert float(params["design.clf_rate"].start) == scenario.design.clf_rate
    assert params["design.clf_rate"].unit == "1/s"
    assert params["design.gp.window"].type == "Integer" and int(params["design.gp.window"].min) == 2
    assert params["design.gp.surprise_refit"].type == "Boolean"
    # the start values of the inputs are the plant's initial outputs for the scenario
    starts = [float(by_name[n].start) for n in CCC.measurement_names]
    np.testing.assert_array_equal(starts, initial_outputs(CCC, scenario))
    with zipfile.ZipFile(path) as archive:
        root = etree.fromstring(archive.read("modelDescription.xml"))
        docs = archive.read("documentation/index.html").decode()
    requires = root.find("VendorAnnotations/Tool[@name='lbsc-fmi']/Requires")
    assert requires is not None and requires.get("python") and requires.get("lbsc_fmi")
    assert "Python" in root.get("description", "")
    assert "LD_PRELOAD" in docs and "libpython" in docs


@pytest.mark.parametrize(
    ("problem", "controller", "version", "duration", "runtime"),
    [
        *(
            (p, c, v, d, r)
            for p, c, v, d in (
                ("ccc", "lbsc", 2, 3.0),
                ("ccc", "lbsc", 3, 3.0),
                ("ccc", "cbf-clf-qp", 2, 3.0),
                ("ccc", "lbsc-paper", 3, 3.0),
                ("ccc", "lbsc-n", 2, 3.0),
                ("acc", "lbsc", 3, 3.0),
            )
            for r in RUNTIMES
        ),
        ("ccc", "gpas", 2, 1.0, "python"),
    ],
)
def test_an_fmpy_gauss_seidel_loop_reproduces_the_native_master(
    exported: dict[tuple[str, str, int, str], Path],
    problem: str,
    controller: str,
    version: int,
    duration: float,
    runtime: str,
) -> None:
    binding = load_problem(problem)
    scenario = binding.load_scenario().replace(duration=duration)
    native = run_episode(scenario, make_controller(controller, scenario), problem=binding)
    assert native.completed
    schema = RecordSchema.of(binding, binding.control_problem(scenario))
    expected = native.trajectory.data[: native.trajectory.n, schema.inputs]
    got = _gauss_seidel(
        binding, scenario, exported[(problem, controller, version, runtime)], version
    )
    assert np.ptp(expected) > 1.0  # the input moves: a real comparison
    np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("runtime", RUNTIMES)
@pytest.mark.parametrize(("problem", "version"), [("ccc", 2), ("acc", 3)])
def test_the_fmus_diagnostic_outputs_are_the_records_decision_columns(
    exported: dict[tuple[str, str, int, str], Path], problem: str, version: int, runtime: str
) -> None:
    """Names, types and values from the one table: the exported LBSC's diagnostics after
    each step are, bit for bit, the native record's columns of the same name (the measured
    compute times aside)."""
    binding = load_problem(problem)
    scenario = binding.load_scenario().replace(duration=3.0)
    schema = RecordSchema.of(binding, binding.control_problem(scenario))
    names, integers = schema.diagnostics.names, schema.diagnostics.integer
    path = exported[(problem, "lbsc", version, runtime)]
    md = read_model_description(str(path))
    outputs = {v.name: v.type for v in md.modelVariables if v.causality == "output"}
    assert list(outputs) == [*binding.input_names, *names]
    assert [n for n in names if outputs[n] in ("Integer", "Int32")] == list(integers) != []
    watch: dict[str, list[float]] = {name: [] for name in names}
    _gauss_seidel(binding, scenario, path, version, watch, integers)
    native = run_episode(scenario, make_controller("lbsc", scenario), problem=binding)
    traj = native.trajectory
    assert native.completed and traj.n == scenario.n_steps
    for name in names:
        if name in TIMING_COLUMNS:
            assert np.all(np.array(watch[name]) >= 0.0)
        else:
            np.testing.assert_array_equal(watch[name], traj[name], err_msg=name)
    assert np.ptp(traj.data[: traj.n, schema.mu]) > 0.0  # the GP learns: a real comparison


def test_an_fmu_exported_with_a_new_table_row_outputs_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A kind added to (a copy of) the table, nothing else: the exported controller outputs
    it, Integer-typed as the table says, with the value the native master records."""
    table = list(record_schema.TABLE)
    status = [g.kinds[0].key for g in table].index("qp_status")
    again = ColumnKind("status_again", source="qp_status", exported=True, integer=True)
    sigma = ColumnKind("sigma_twice", "sigma2_{}", "sigma", scale=2.0, exported=True)
    table.insert(status, ColumnGroup(lambda _: ("status_again",), (again,), scalar=True))
    table.insert(status, ColumnGroup(lambda p: p.channels, (sigma,)))
    monkeypatch.setattr(record_schema, "TABLE", tuple(table))
    scenario = CCC.load_scenario().replace(duration=0.1, phases=())
    with pytest.raises(ConfigError, match=r"sigma_twice.*--runtime python"):
        export_controller(CCC, "lbsc", tmp_path / "n.fmu", scenario=scenario, runtime="native")
    path = export_controller(CCC, "lbsc", tmp_path / "c.fmu", scenario=scenario, runtime="python")
    md = read_model_description(str(path))
    types = {v.name: v.type for v in md.modelVariables if v.causality == "output"}
    assert types["status_again"] == types["qp_status"] == "Integer"
    assert types["sigma2_car4"] == types["sigma2_car3"] == "Real"
    resources = Path(extract(str(path), str(tmp_path / "unzipped"))) / "resources"
    runtime = ControllerRuntime(resources)
    runtime.setup(0.0)
    runtime.enter_initialization()
    runtime.exit_initialization()  # the decision of t_0
    names = (*CCC.input_names, *runtime.config.diagnostics)
    native = run_episode(scenario, make_controller("lbsc", scenario), problem=CCC).trajectory
    assert native.columns == RecordSchema.of(CCC, CCC.control_problem(scenario)).columns
    for j, name in enumerate(names):
        if name not in TIMING_COLUMNS:
            assert runtime.outputs[j] == native[name][0], name
    assert native["sigma2_car4"][0] == 2 * native["sigma_car4"][0] > 0.0
    # an FMU whose outputs are not what this table says is refused
    monkeypatch.setattr(record_schema, "TABLE", tuple(t for t in table if t.kinds[0] != again))
    with pytest.raises(ConfigError, match="status_again"):
        ControllerRuntime(resources)


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_the_first_output_is_decided_in_initialization_from_the_plant_state(
    exported: dict[tuple[str, str, int, str], Path], runtime: str
) -> None:
    scenario = CCC.load_scenario()  # lbsc-paper: lbsc's rate level caps its first decision
    native = run_episode(
        scenario.replace(duration=0.02), make_controller("lbsc-paper", scenario), problem=CCC
    )
    u0 = native.trajectory["u4"][0]
    fmu, vr = _instantiate(exported[("ccc", "lbsc-paper", 2, runtime)])
    y_refs = [vr[n] for n in CCC.measurement_names]
    _enter_init(fmu)
    start = _get(fmu, y_refs)
    # read in initialization mode, from the start values (the plant's initial outputs)
    assert _get(fmu, [vr["u4"]]) == [u0] and u0 != 0.0
    # a direct-feedthrough input changing (the wheel force the plant now applies) does not
    # re-decide: the measurement at t_0 is the plant's before the controller acts
    changed = list(start)
    changed[CCC.measurement_names.index("F4")] = 999.0
    changed[CCC.measurement_names.index("a4")] = 0.3
    _set(fmu, y_refs, changed)
    assert _get(fmu, [vr["u4"]]) == [u0]
    # another initial state does: a fresh decision from it
    changed[CCC.measurement_names.index("p3")] += 5.0
    _set(fmu, y_refs, changed)
    moved = _get(fmu, [vr["u4"]])[0]
    assert moved != u0
    fmu.exitInitializationMode()
    assert _get(fmu, [vr["u4"]]) == [moved]
    # do_step at t_0 takes no second decision; at t_1 it decides
    fmu.doStep(0.0, 0.02)
    assert _get(fmu, [vr["u4"]]) == [moved]
    fmu.doStep(0.02, 0.02)
    assert _get(fmu, [vr["u4"]]) != [moved]
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_design_parameter_changes_the_controller(
    exported: dict[tuple[str, str, int, str], Path], runtime: str
) -> None:
    def first_decision(rate: float | None) -> float:
        fmu, vr = _instantiate(exported[("ccc", "cbf-clf-qp", 2, runtime)])
        if rate is not None:
            fmu.setReal([vr["design.clf_rate"]], [rate])
        _enter_init(fmu)
        fmu.exitInitializationMode()
        for k in range(5):
            fmu.doStep(k * 0.02, 0.02)
        out = fmu.getReal([vr["V"], vr["u4"]])
        fmu.terminate()
        fmu.freeInstance()
        return float(out[1])

    assert first_decision(None) == first_decision(0.6)  # the scenario's value
    assert first_decision(5.0) != first_decision(0.6)


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_bad_design_parameter_or_step_size_is_an_fmi_error(
    exported: dict[tuple[str, str, int, str], Path], runtime: str
) -> None:
    fmu, vr = _instantiate(exported[("ccc", "lbsc", 2, runtime)])
    fmu.setReal([vr["design.gp.c_delta"]], [-1.0])
    _enter_init(fmu)
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        fmu.exitInitializationMode()
    fmu.freeInstance()
    fmu, vr = _instantiate(exported[("ccc", "lbsc", 2, runtime)])
    _enter_init(fmu)
    fmu.exitInitializationMode()
    with pytest.raises(Exception, match="fmi2DoStep"):
        fmu.doStep(0.0, 0.05)  # longer than the 0.02 s sampling period
    fmu.freeInstance()


@pytest.mark.parametrize(
    ("runtime", "other"), [("python", "gpas"), ("native", "cbf-clf-qp"), ("native", "lbsc-n")]
)
def test_two_exported_controllers_share_a_process(
    exported: dict[tuple[str, str, int, str], Path], runtime: str, other: str
) -> None:
    """Each FMU runs its own controller (PythonFMU: unique module and class names; native:
    no global state; two exports of one problem share one binary's name)."""
    scenario = CCC.load_scenario().replace(duration=1.0)
    pair = ("lbsc", other)
    fmus = {c: exported[("ccc", c, 2, runtime)] for c in pair}
    alone = {c: _gauss_seidel(CCC, scenario, fmus[c], 2) for c in pair}
    a, _ = _instantiate(fmus["lbsc"], "a")
    b, _ = _instantiate(fmus[other], "b")  # both alive in the process
    together = {c: _gauss_seidel(CCC, scenario, fmus[c], 2) for c in pair}
    for fmu in (a, b):
        fmu.freeInstance()
    assert not np.array_equal(alone["lbsc"], alone[other])
    for c in alone:
        np.testing.assert_array_equal(together[c], alone[c])


def test_bad_export_arguments_are_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="controller: 'pid'"):
        export_controller("ccc", "pid", tmp_path / "x.fmu")
    with pytest.raises(ConfigError, match=r"\.fmu"):
        export_controller("ccc", "lbsc", tmp_path / "x.zip")
    with pytest.raises(ConfigError, match="fmi_version"):
        export_controller("ccc", "lbsc", tmp_path / "x.fmu", fmi_version=1)
    with pytest.raises(ConfigError, match="fmi_version"):
        export_controller("ccc", "lbsc", tmp_path / "x.fmu", fmi_version=1, runtime="native")
    with pytest.raises(ConfigError, match="runtime: 'java'"):
        export_controller("ccc", "lbsc", tmp_path / "x.fmu", runtime="java")
    with pytest.raises(ConfigError, match=r"^controller 'gpas'.*--runtime python"):
        export_controller("ccc", "gpas", tmp_path / "x.fmu", runtime="native")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "reference",
    [
        {"kind": "problem", "name": "rolling_resistance"},
        {
            "kind": "signal",
            "signals": {"F_w": {"kind": "sine", "value": 300.0, "amplitude": 800.0, "omega": 2.0}},
        },
    ],
    ids=["problem", "signal"],
)
@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_reference_input_the_scenario_computes_is_computed_inside(
    tmp_path: Path, reference: dict[str, Any], runtime: str
) -> None:
    """Kinds problem and signal: no reference input on the FMU; each decision's u_ref is the
    native master's (and so is the decision), and a signal holds its last value after the
    exported scenario's end. The native FMU cannot run a problem's Python function: it says
    so."""
    from lbsc_fmi.scenario.files import scenario_to_dict

    data = scenario_to_dict(ACC.load_scenario().replace(duration=3.0, phases=()))
    data["reference_input"] = reference
    scenario = ACC.scenario_from_dict(data)
    out = tmp_path / "c.fmu"
    if runtime == "native" and reference["kind"] == "problem":
        with pytest.raises(ConfigError, match=r"kind 'problem'.*--runtime python"):
            export_controller(ACC, "lbsc", out, scenario=scenario, runtime=runtime)
        return
    path = export_controller(ACC, "lbsc", out, scenario=scenario, runtime=runtime)
    md = read_model_description(str(path))
    assert [v.name for v in md.modelVariables if v.causality == "input"] == list(
        ACC.measurement_names
    )
    watch: dict[str, list[float]] = {"u_ref_F_w": [], "intervention_F_w": []}
    got = _gauss_seidel(ACC, scenario, path, 2, watch)
    native = run_episode(scenario, make_controller("lbsc", scenario), problem=ACC)
    traj = native.trajectory
    assert native.completed and np.ptp(traj["u_ref_F_w"]) > 10.0  # u_ref moves
    np.testing.assert_array_equal(got[:, 0], traj["F_w"])
    for name, seen in watch.items():
        np.testing.assert_array_equal(seen, traj[name], err_msg=name)
    if reference["kind"] == "signal" and runtime == "native":
        fmu, vr = _instantiate(path)
        _enter_init(fmu)
        fmu.exitInitializationMode()
        last = scenario.n_steps - 1
        for k in range(last + 41):
            fmu.doStep(k * 0.02, 0.02)
            if k >= last:
                assert _get(fmu, [vr["u_ref_F_w"]]) == [traj["u_ref_F_w"][last]]
        fmu.freeInstance()
    elif reference["kind"] == "signal":
        resources = Path(extract(str(path), str(tmp_path / "unzipped"))) / "resources"
        runtime = ControllerRuntime(resources)
        runtime.setup(0.0)
        runtime.enter_initialization()
        runtime.exit_initialization()
        at = runtime.config.diagnostics.index("u_ref_F_w") + 1
        last = scenario.n_steps - 1
        for k in (last, last + 1, last + 40):
            runtime.do_step(k * 0.02, 0.02)
            assert runtime.outputs[at] == traj["u_ref_F_w"][last]


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_nominal_fmu_reference_is_an_input_and_the_fmu_needs_no_file(
    tmp_path: Path, runtime: str
) -> None:
    """Kind fmu: the FMU has the input reference_F_w and keeps no path to the nominal FMU
    (the importer runs it): the export runs after that file is gone."""
    from lbsc_fmi.scenario.files import scenario_to_dict

    nominal = tmp_path / "nominal.fmu"
    nominal.write_bytes(plant_fmu(ACC, 2).read_bytes())  # any FMI 2.0 FMU with a Real output
    data = scenario_to_dict(ACC.load_scenario().replace(duration=1.0, phases=()))
    data["reference_input"] = {"kind": "fmu", "path": str(nominal), "outputs": {"F_w": "F"}}
    scenario = ACC.scenario_from_dict(data)
    path = export_controller(ACC, "lbsc", tmp_path / "c.fmu", scenario=scenario, runtime=runtime)
    nominal.unlink()
    md = read_model_description(str(path))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == [*ACC.measurement_names, "reference_F_w"]
    if runtime == "native":  # each decision stays closest to the input's value
        fmu, vr = _instantiate(path)
        _enter_init(fmu)
        decided = []
        for value in (0.0, 1500.0):
            _set(fmu, [vr["reference_F_w"]], [value])
            decided.append(_get(fmu, [vr["u_ref_F_w"], vr["F_w"]]))
        fmu.freeInstance()
        for (u_ref, u), value in zip(decided, (0.0, 1500.0), strict=True):
            controller = make_controller("lbsc", scenario.replace(reference_input=None))
            controller.start(ACC.control_problem(scenario))
            y0 = initial_outputs(ACC, scenario)
            assert u_ref == value
            assert u == float(controller.step(0.0, y0, np.array([value])).u[0])  # a fresh one
        return
    resources = Path(extract(str(path), str(tmp_path / "unzipped"))) / "resources"
    runtime = ControllerRuntime(resources)
    assert runtime.config.reference == "fmu"
    assert runtime.config.reference_inputs == ("reference_F_w",)
    assert runtime.config.nominal["fmu"] == "nominal.fmu"
    assert runtime.base_scenario.reference_input is None
    with zipfile.ZipFile(path) as archive:
        docs = archive.read("documentation/index.html").decode()
    assert "reference_F_w" in docs and "F &rarr; reference_F_w" in docs
