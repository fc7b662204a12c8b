"""``lbsc-fmi bench symbolic``: a problem written symbolically against the same problem written
by hand, on the compiled core, in the same run: ACC and CCC (``lbsc_fmi/problems/*/symbolic.py``,
their C generated from SymPy, against the built-in kernels; ``--problem`` picks one). Per
repeat, interleaved (which goes first alternates), one warm LBSC episode of the problem's
scenario each: the controller's median and p99 step time (the record's ``step_time_us``) and
the episode's wall time per step. The decisions' largest relative difference is printed too
(the two are the same problem).
"""

from __future__ import annotations

import dataclasses
import statistics
from typing import Any

import numpy as np

__all__ = ["bench_symbolic"]


def bench_symbolic(repeats: int = 5, problem: str | None = None) -> dict[str, Any]:
    from lbsc_fmi.errors import ConfigError

    names = ("acc", "ccc") if problem is None else (problem,)
    unknown = [n for n in names if n not in ("acc", "ccc")]
    if unknown:
        raise ConfigError(f"bench symbolic: --problem {unknown[0]!r} is not one of acc, ccc")
    figures: dict[str, Any] = {"controller": "lbsc (compiled core)", "repeats": repeats}
    for name in names:
        for key, value in _compare(name, repeats).items():
            figures[f"{name}_{key}"] = value
    return figures


def _symbolic_form(problem: str) -> Any:
    if problem == "acc":
        from lbsc_fmi.problems.acc.symbolic import symbolic_acc_problem

        return symbolic_acc_problem
    from lbsc_fmi.problems.ccc.symbolic import symbolic_ccc_problem

    return symbolic_ccc_problem


def _compare(problem: str, repeats: int) -> dict[str, Any]:
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.master.cosim import run_episode

    builtin = load_problem(problem)
    symbolic = dataclasses.replace(builtin, control_problem=_symbolic_form(problem))
    u_name = builtin.input_names[0]
    scenario = builtin.load_scenario()
    variants = {"builtin": builtin, "symbolic": symbolic}
    step: dict[str, list[float]] = {k: [] for k in variants}
    p99: dict[str, list[float]] = {k: [] for k in variants}
    wall: dict[str, list[float]] = {k: [] for k in variants}
    inputs: dict[str, Any] = {}
    for binding in variants.values():  # warm: kernels built, lambdas made, pools filled
        run_episode(
            scenario.replace(duration=1.0), make_controller("lbsc", scenario), problem=binding
        )
    for r in range(repeats):
        for name in list(variants) if r % 2 == 0 else list(variants)[::-1]:
            run = run_episode(scenario, make_controller("lbsc", scenario), problem=variants[name])
            trajectory = run.trajectory
            times = np.asarray(trajectory["step_time_us"][: trajectory.n], dtype=float)
            step[name].append(float(np.median(times)))
            p99[name].append(float(np.percentile(times, 99)))
            wall[name].append(run.wall_time / trajectory.n * 1e6)
            inputs[name] = np.asarray(trajectory[u_name][: trajectory.n], dtype=float)
    figures: dict[str, Any] = {"steps": scenario.n_steps}
    for name in variants:
        figures[f"{name}_step_us_median"] = statistics.median(step[name])
        figures[f"{name}_step_us_range"] = f"{min(step[name]):.1f}-{max(step[name]):.1f}"
        figures[f"{name}_step_us_p99_median"] = statistics.median(p99[name])
        figures[f"{name}_episode_us_per_step_median"] = statistics.median(wall[name])
    figures["symbolic_over_builtin_step"] = (
        figures["symbolic_step_us_median"] / figures["builtin_step_us_median"]
    )
    figures["symbolic_over_builtin_episode"] = (
        figures["symbolic_episode_us_per_step_median"]
        / figures["builtin_episode_us_per_step_median"]
    )
    a, b = inputs["builtin"], inputs["symbolic"]
    figures["max_relative_input_difference"] = float(
        np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a)))
    )
    return figures
