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
    slave.initialize(params)
    values = u_port.values
    for row in inputs:
        values[:] = row
        u_port.write()
        slave.step(h)
        y_port.read()


def bench_plant(repeats: int = 5, problem: str | None = None) -> dict[str, float]:
    """The problem's built-in scenario's length of plant co-simulation (the paper's: 100 s at
    20 ms, 5000 steps), all inputs set and all outputs read every step, through the Python
    FMU layer; median wall time per FMI version."""
    from lbsc_fmi.binding import load_problem, plant_fmu
    from lbsc_fmi.plant.fmu import FmuSlave

    binding = load_problem(problem)
    scenario = binding.load_scenario()
    exo = binding.exogenous_inputs(scenario).values
    u = np.full((len(exo), len(binding.inputs)), 500.0)
    inputs = np.hstack([u, exo])
    h = scenario.control_period
    figures = {}
    for version in (2, 3):
        with FmuSlave(plant_fmu(binding, version)) as slave:
            names = (*binding.input_names, *binding.exogenous_names)
            u_port, y_port = slave.inputs(names), slave.outputs(binding.measurement_names)
            params = binding.start_values(scenario)
            episode = functools.partial(_episode, slave, u_port, y_port, params, inputs, h)
            episode()  # warm-up
            figures[f"fmi{version}_s_median"] = _median_time(episode, repeats)
    return figures


def run(target: str, repeats: int = 5, problem: str | None = None) -> dict[str, Any]:
    if target == "plant":
        return bench_plant(repeats, problem)
    if target == "controller":
        from lbsc_fmi.bench.controller import bench_controller

        return bench_controller(repeats, problem)
    if target == "qp":
        from lbsc_fmi.bench.qp import benchmark_qp

        return benchmark_qp()
    if target == "engines":
        from lbsc_fmi.bench.engines import bench_engines

        return bench_engines(repeats, problem)
    if target == "stl":
        from lbsc_fmi.bench.stl import bench_stl

        return bench_stl(repeats, problem)
    if target == "symbolic":
        from lbsc_fmi.bench.symbolic import bench_symbolic

        return bench_symbolic(repeats, problem)
    if target == "worst-step":
        from lbsc_fmi.bench.worst import bench_worst_step

        return bench_worst_step(min(repeats, 5), problem)
    if target == "gp":
        from lbsc_fmi.bench.gp import benchmark_gp

        return benchmark_gp()
    from lbsc_fmi.bench.campaign import bench_campaign

    return bench_campaign(repeats, problem=problem)
