"""``lbsc-fmi bench engines``: the exported loop's cost per step in libcosim and in FMPy's SSP
runner against the native master, measured in the same run on the same scenario.

Each repeat runs the three back to back (native master in Jacobi coupling, libcosim, FMPy)
on the problem's built-in scenario; the export (building the FMUs) is timed apart from the
run. Per-step figures are wall time per control step, the median over repeats, with the range.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

__all__ = ["bench_engines"]


def bench_engines(
    repeats: int = 3, problem: str | None = None, controller: str = "lbsc"
) -> dict[str, Any]:
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.engines import run_in_engine
    from lbsc_fmi.master.cosim import run_episode

    binding = load_problem(problem)
    scenario = binding.load_scenario().replace(coupling="jacobi")  # as the engines run it
    n = scenario.n_steps
    per_step: dict[str, list[float]] = {"native": [], "libcosim": [], "fmpy-ssp": []}
    totals: dict[str, list[float]] = {"libcosim": [], "fmpy-ssp": []}
    for _ in range(repeats):
        native = run_episode(scenario, make_controller(controller, scenario), problem=binding)
        per_step["native"].append(native.wall_time / n * 1e6)
        for engine in ("libcosim", "fmpy-ssp"):
            t0 = time.perf_counter()
            run = run_in_engine(scenario, controller, engine=engine, problem=binding)
            totals[engine].append(time.perf_counter() - t0)
            per_step[engine].append(run.wall_time / n * 1e6)
    figures: dict[str, Any] = {
        "problem": binding.name,
        "controller": controller,
        "steps": n,
        "repeats": repeats,
    }
    for name, values in per_step.items():
        figures[f"{name}_step_us_median"] = statistics.median(values)
        figures[f"{name}_step_us_range"] = f"{min(values):.1f}-{max(values):.1f}"
    for name, values in totals.items():
        figures[f"{name}_export_and_run_s_median"] = statistics.median(values)
    for engine in ("libcosim", "fmpy-ssp"):
        figures[f"{engine}_over_native"] = (
            figures[f"{engine}_step_us_median"] / figures["native_step_us_median"]
        )
    return figures
