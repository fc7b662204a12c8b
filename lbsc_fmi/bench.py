"""On-demand speed figures (``lbsc-fmi bench ...``); never run as timed tests."""

from __future__ import annotations

import functools
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["bench_plant", "run"]


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _episode(
    slave: Any, u_port: Any, y_port: Any, params: dict[str, float], inputs: Any, h: float
) -> None:
    if slave.initialized:
        slave.reset()
    slave.initialize(params)
    values = u_port.values
    for row in inputs:
        values[:] = row
        u_port.write()
        slave.step(h)
        y_port.read()


def bench_plant(repeats: int = 5) -> dict[str, float]:
    """100 s of plant co-simulation at 20 ms (5000 steps, all inputs set and all outputs read
    every step) through the Python FMU layer; median wall time per FMI version."""
    from lbsc_fmi.plant.build import fmu_path
    from lbsc_fmi.plant.fmu import FmuSlave
    from lbsc_fmi.plant.parameters import INPUTS, OUTPUTS
    from lbsc_fmi.scenario.model import paper_scenario
    from lbsc_fmi.scenario.signals import exogenous_inputs

    scenario = paper_scenario()
    exo = exogenous_inputs(scenario).stacked()
    u4 = np.full((len(exo), 1), 500.0)
    inputs = np.hstack([u4, exo])
    h = scenario.control_period
    figures = {}
    for version in (2, 3):
        with FmuSlave(fmu_path(version)) as slave:
            u_port, y_port = slave.inputs(INPUTS), slave.outputs(OUTPUTS)
            params = scenario.plant.start_values()
            episode = functools.partial(_episode, slave, u_port, y_port, params, inputs, h)
            episode()  # warm-up
            figures[f"fmi{version}_s_median"] = _median_time(episode, repeats)
    return figures


def run(target: str, repeats: int = 5) -> dict[str, Any]:
    if target == "plant":
        return bench_plant(repeats)
    if target == "controller":
        from lbsc_fmi.control.bench import bench_controller

        return bench_controller(repeats)
    from lbsc_fmi.verification.bench import bench_campaign

    return bench_campaign(repeats)
