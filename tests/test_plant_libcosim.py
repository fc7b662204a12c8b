"""The FMI 2.0 co-simulation FMU in an independent importer: libcosim (via libcosimpy).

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

from lbsc_fmi.plant.build import fmu_path
from lbsc_fmi.plant.parameters import INPUTS, OUTPUTS

libcosimpy = pytest.importorskip("libcosimpy")

from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimManipulator import CosimManipulator  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

STEP_NS = 20_000_000  # 20 ms
N_STEPS = 1000  # 20 s


def inputs_at(t: float) -> list[float]:
    """u4, a1_cmd, f_roll, g_dtheta at t (time-varying, with jumps and saturation)."""
    u4 = 400.0 + 5000.0 * math.sin(0.7 * t)  # saturates at +-c M g now and then
    a1_cmd = 0.5 if t < 4.0 else (2.0 if 10.0 <= t < 13.0 else -0.3 * math.sin(0.4 * t))
    f_roll = 0.015 if t < 10.0 else 0.025
    g_dtheta = 1.5 * math.sin(0.5 * t)
    return [u4, a1_cmd, f_roll, g_dtheta]


def run_fmpy(fmu: Path) -> np.ndarray:
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu))
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier="CCCPlant",
        instanceName="plant",
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    ins = [vr[n] for n in INPUTS]
    outs = [vr[n] for n in OUTPUTS]
    h = STEP_NS * 1e-9
    rows = []
    for k in range(N_STEPS):
        t = k * h
        slave.setReal(ins, inputs_at(t))
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        rows.append(slave.getReal(outs))
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return np.array(rows)


def run_libcosim(fmu: Path) -> tuple[np.ndarray, list[int]]:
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
    ins = [refs[n] for n in INPUTS]
    outs = [refs[n] for n in OUTPUTS]
    rows, times = [], []
    for k in range(N_STEPS):
        t = k * STEP_NS * 1e-9
        # The override is applied to the FMU's inputs before the step's doStep ...
        assert manipulator.slave_real_values(index, ins, inputs_at(t))
        assert execution.step()
        # ... and the last-value observer reads the outputs after it.
        rows.append(observer.last_real_values(index, outs))
        times.append(execution.status().current_time)
    return np.array(rows), times


def test_libcosim_runs_the_fmi2_fmu_like_fmpy() -> None:
    fmu = fmu_path(2)
    reference = run_fmpy(fmu)
    cosim, times = run_libcosim(fmu)
    assert times[-1] == N_STEPS * STEP_NS  # libcosim reached 20 s on its ns grid
    assert cosim.shape == reference.shape == (N_STEPS, len(OUTPUTS))
    np.testing.assert_allclose(cosim, reference, rtol=0, atol=1e-9)
    # The run is not trivial: car 4's force saturated, the lead's command was followed.
    f4 = reference[:, OUTPUTS.index("F4")]
    assert f4.max() == pytest.approx(0.3 * 1650 * 9.81) and f4.min() < 0.0
    assert reference[-1, OUTPUTS.index("p1")] > 240.0 + 18.0 * 20.0
