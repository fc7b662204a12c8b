"""bench engines' floor (lbsc_fmi.bench.engine_floor): the controller's model description over
a binary that computes nothing. It must be a valid FMU with the controller's interface, keep
what is set, decide nothing, and replace only its own component in an SSP loop."""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lbsc_fmi.bench.engine_floor import floor_fmu, floor_ssp
from lbsc_fmi.binding.registry import load_problem, plant_fmu
from lbsc_fmi.errors import ConfigError

fmpy = pytest.importorskip("fmpy")

CCC = load_problem("ccc")


@pytest.fixture(scope="module")
def controller(tmp_path_factory: Any) -> Path:
    from lbsc_fmi.export.controller import export_controller

    work = tmp_path_factory.mktemp("floor")
    scenario = CCC.load_scenario()
    return export_controller(CCC, "lbsc", work / "c.fmu", scenario=scenario, runtime="native")


def test_the_floor_is_a_valid_fmu_with_the_controllers_interface(
    controller: Path, tmp_path: Path
) -> None:
    from fmpy.validation import validate_fmu

    floor = floor_fmu(controller, tmp_path / "floor.fmu")
    assert validate_fmu(str(floor)) == []
    with zipfile.ZipFile(controller) as a, zipfile.ZipFile(floor) as b:
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
        assert "resources/lbsc_native.txt" in a.namelist()
        assert [n for n in b.namelist() if n.startswith("resources/")] == []


def test_the_floor_keeps_what_is_set_and_decides_nothing(controller: Path, tmp_path: Path) -> None:
    from fmpy.fmi2 import FMU2Slave

    floor = floor_fmu(controller, tmp_path / "floor.fmu")
    md = fmpy.read_model_description(str(floor))
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    assert len(inputs) == len(CCC.measurement_names) and outputs
    unzipped = fmpy.extract(str(floor))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="floor",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    values = [0.5 + k for k in range(len(inputs))]
    for k in range(3):
        fmu.setReal(inputs, values)
        fmu.doStep(currentCommunicationPoint=0.1 * k, communicationStepSize=0.1)
        assert fmu.getReal(inputs) == values
        assert fmu.getReal(outputs) == [0.0] * len(outputs)
    fmu.terminate()
    fmu.freeInstance()


def test_the_floor_takes_only_fmi2_co_simulation() -> None:
    with pytest.raises(ConfigError, match=r"FMI 2\.0 co-simulation FMU .*FMI 3\.0"):
        floor_fmu(plant_fmu(CCC, 3), Path("unused.fmu"))


def test_a_floor_loop_replaces_only_the_controller(tmp_path: Path) -> None:
    from lbsc_fmi.bench.engines import _fmpy_ssp
    from lbsc_fmi.export.loop import export_loop

    scenario = CCC.load_scenario().replace(coupling="jacobi", duration=2.0)
    n, h, u = scenario.n_steps, scenario.control_period, CCC.input_names[0]
    ssp = export_loop(CCC, "lbsc", tmp_path / "loop.ssp", scenario=scenario, runtime="native").path
    floor = floor_ssp(ssp, "controller", tmp_path / "floor.ssp")
    with zipfile.ZipFile(ssp) as a, zipfile.ZipFile(floor) as b:
        assert a.namelist() == b.namelist()
        for name in a.namelist():
            same = a.read(name) == b.read(name)
            assert same == (name != "resources/controller.fmu"), name
    _, _, decided = _fmpy_ssp(ssp, n, h, u)
    _, _, nothing = _fmpy_ssp(floor, n, h, u)
    assert np.ptp(decided) > 0.0
    np.testing.assert_array_equal(nothing, np.zeros(n))
    with pytest.raises(ConfigError, match="no component 'nominal'"):
        floor_ssp(ssp, "nominal", tmp_path / "x.ssp")
