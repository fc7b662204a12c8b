"""A problem's plant FMU as an instance: opened for a session, and its outputs at t = 0 for a
scenario (what the master starts from, and what an exported controller's start values are)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem, plant_fmu
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["initial_outputs", "plant_session"]


@contextmanager
def plant_session(
    fmi_version: int = 2, fmu: str | Path | None = None, *, problem: ProblemBinding | None = None
) -> Iterator[FmuSlave]:
    """An instantiated plant FMU of ``problem`` (default: the paper's), closed on exit."""
    if fmu is None:
        fmu = plant_fmu(load_problem(problem), fmi_version)
    slave = FmuSlave(fmu)
    try:
        yield slave
    finally:
        slave.close()


def initial_outputs(
    binding: ProblemBinding, scenario: ScenarioBase, slave: FmuSlave | None = None
) -> NDArray[np.float64]:
    """The plant's measured outputs at t = 0 for the scenario's start values and inputs."""
    if slave is None:
        with plant_session(problem=binding) as own:
            return initial_outputs(binding, scenario, own)
    slave.initialize(binding.start_values(scenario))  # from a clean instance, whatever came before
    exo = binding.exogenous_inputs(scenario)
    if exo.names:
        port = slave.inputs(exo.names)
        port.values[:] = exo.values[0]
        port.write()
    return slave.outputs(binding.measurement_names).read().copy()
