"""The FMI 2.0 co-simulation FMUs in an independent importer: libcosim (via libcosimpy).

libcosim (the Open Simulation Platform's C++ co-simulation engine) loads the FMU with its own
FMI 2.0 loader, instantiates, initializes and steps it on its own integer-nanosecond time grid.
We feed the same time-varying inputs each step as fmpy does and require equal outputs.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from plant_cases import ACC, CASES, CCC, PlantCase

from lbsc_fmi.plant.build import fmu_path

libcosimpy = pytest.importorskip("libcosimpy")

from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimManipulator import CosimManipulator  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

STEP_NS = 20_000_000  # 20 ms
N_STEPS = 1000  # 20 s


def ccc_inputs_at(t: float) -> list[float]:
    """u4, a1_cmd, f_roll, g_dtheta at t (time-varying, with jumps and saturation)."""
    u4 = 400.0 + 5000.0 * math.sin(0.7 * t)  # saturates at +-c M g now and then
    a1_cmd = 0.5 if t < 4.0 else (2.0 if 10.0 <= t < 13.0 else -0.3 * math.sin(0.4 * t))
    f_roll = 0.015 if t < 10.0 else 0.025
    g_dtheta = 1.5 * math.sin(0.5 * t)
    return [u4, a1_cmd, f_roll, g_dtheta]


def acc_inputs_at(t: float) -> list[float]:
    """F_w, v_lead at t (time-varying, with a jump of the lead's speed and saturation)."""
    f_w = -800.0 + 6000.0 * math.sin(0.7 * t)  # saturates at both bounds now and then
    v_lead = 16.0 + 3.0 * math.sin(0.3 * t) + (2.0 if t >= 12.0 else 0.0)
    return [f_w, v_lead]


INPUTS_AT = {CCC.model: ccc_inputs_at, ACC.model: acc_inputs_at}
FORCE = {CCC.model: "F4", ACC.model: "F"}  # an applied, saturated force


def run_fmpy(fmu: Path, case: PlantCase) -> np.ndarray:
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu))
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=case.model,
        instanceName="plant",
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    ins = [vr[n] for n in case.inputs]
    outs = [vr[n] for n in case.outputs]
    h = STEP_NS * 1e-9
    rows = []
    for k in range(N_STEPS):
        t = k * h
        slave.setReal(ins, INPUTS_AT[case.model](t))
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        rows.append(slave.getReal(outs))
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return np.array(rows)


def run_libcosim(fmu: Path, case: PlantCase) -> tuple[np.ndarray, list[int]]:
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=STEP_NS)
    slave = CosimLocalSlave(fmu_path=str(fmu), instance_name="plant")
    index = execution.add_local_slave(local_slave=slave)
    assert index >= 0
    manipulator = CosimManipulator.create_override()
    assert execution.add_manipulator(manipulator=manipulator)
    observer = CosimObserver.create_last_value()
    assert execution.add_observer(observer=observer)
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    ins = [refs[n] for n in case.inputs]
    outs = [refs[n] for n in case.outputs]
    rows, times = [], []
    for k in range(N_STEPS):
        t = k * STEP_NS * 1e-9
        # The override is applied to the FMU's inputs before the step's doStep ...
        assert manipulator.slave_real_values(index, ins, INPUTS_AT[case.model](t))
        assert execution.step()
        # ... and the last-value observer reads the outputs after it.
        rows.append(observer.last_real_values(index, outs))
        times.append(execution.status().current_time)
    return np.array(rows), times


@pytest.mark.parametrize("case", CASES, ids=str)
def test_libcosim_runs_the_fmi2_fmu_like_fmpy(case: PlantCase) -> None:
    fmu = fmu_path(2, case.model)
    reference = run_fmpy(fmu, case)
    cosim, times = run_libcosim(fmu, case)
    assert times[-1] == N_STEPS * STEP_NS  # libcosim reached 20 s on its ns grid
    assert cosim.shape == reference.shape == (N_STEPS, len(case.outputs))
    np.testing.assert_allclose(cosim, reference, rtol=0, atol=1e-9)
    # The run is not trivial: the force saturated at the upper bound and was negative too.
    force = reference[:, case.outputs.index(FORCE[case.model])]
    assert force.max() == pytest.approx(0.3 * 1650 * 9.81) and force.min() < 0.0
    assert np.ptp(reference[:, 0]) > 300.0  # the first position moved by 20 s of driving
