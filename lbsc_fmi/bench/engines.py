"""``lbsc-fmi bench engines``: the exported controller's cost per step in other FMI tools
against the native master's, measured in the same run on the problem's built-in scenario.

The export is native (``--runtime native``: controller and scenario source in C). Per repeat,
back to back:

* ``native``: the native master, the closed loop in this process (Jacobi, as the engines run
  it), wall time per control step;
* ``libcosim``: the exported SSP loop in libcosim, ``simulate_until`` (the engine's own loop,
  as a C++ program runs it); ``libcosim-recorded``: stepped from Python with every plant
  output and controller diagnostic read each step (how ``verify --engine libcosim`` records);
* ``fmpy-ssp``: the loop in FMPy's SSP runner (pure Python: one ctypes call per connector
  and step, 67 for CCC's loop), with the share spent inside the FMUs' ``doStep``
  (``fmpy-ssp_in_fmus``);
* ``fmpy-fmus``: the same loop, the same step semantics, stepped through FMPy's FMU classes
  with one ``setReal`` and one ``getReal`` per FMU and step (:mod:`lbsc_fmi.bench.fmpy_loop`);
  its controller outputs equal the runner's (``fmpy-fmus_max_input_difference``);
* ``fmpy``: FMPy's ``simulate_fmu`` on the controller FMU alone, replaying the measurements
  the native master recorded (an input table of every measurement);
* ``fmusim`` (the Reference FMUs' simulator, when ``$LBSC_FMI_FMUSIM`` or ``fmusim`` on the
  PATH names it): the same replay from a CSV file, in a process with no Python environment
  variables, per step beyond a one-step run (its start-up and unzipping apart), and on the
  start values without an input table (``fmusim-no-table``), and replaying the table's first
  fifth (``fmusim-fifth``): at every step fmusim searches its whole table for the next input
  event (``FMINextInputEvent``) and each input's row from the first row (``FMIApplyInput``),
  so its cost per step grows with the table's length; the FMU's does not.

Each engine also runs its floor (``<engine>-floor``): the same loop or replay with the
controller FMU's model description over a binary that computes nothing
(:mod:`lbsc_fmi.bench.engine_floor`), so the engine makes the same calls and the FMU's share
is nil (in the loop, the plant then steps on the floor's inputs, 0). No controller FMU with
this interface steps faster in that engine.
``<engine>_above_floor_over_native`` is what the controller adds to its floor there (the
median over repeats of the engine's step less its floor's, run right after it), over the
native master's step.

The replays' inputs agree with the native master's decisions (``*_max_input_difference``).
Figures: the median over repeats with the range, and each over the native master's.
"""

from __future__ import annotations

import csv
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["bench_engines", "fmusim_command"]


def fmusim_command() -> str | None:
    """The fmusim executable: ``$LBSC_FMI_FMUSIM``, else ``fmusim`` on the PATH, else None."""
    explicit = os.environ.get("LBSC_FMI_FMUSIM")
    if explicit:
        return explicit if Path(explicit).is_file() else None
    return shutil.which("fmusim")


def _libcosim(ssp: Path, n: int, h: float) -> float:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp))
    t0 = time.perf_counter()
    execution.simulate_until(round(n * h * 1e9))
    return (time.perf_counter() - t0) / n * 1e6


def _fmpy_ssp(ssp: Path, n: int, h: float, u_name: str) -> tuple[float, float, Any]:
    """(per step, of which inside the FMUs' doStep (microseconds), the controller's
    ``u_name`` after each step)."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy.ssp.simulation import simulate_ssp

    inside = [0.0]
    original = FMU2Slave.doStep

    def timed(self: Any, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            inside[0] += time.perf_counter() - t0

    FMU2Slave.doStep = timed
    try:
        t0 = time.perf_counter()
        rows = simulate_ssp(str(ssp), stop_time=(n - 0.5) * h, step_size=h)
        total = time.perf_counter() - t0
    finally:
        FMU2Slave.doStep = original
    return total / n * 1e6, inside[0] / n * 1e6, rows[f"controller.{u_name}"][:n].astype(float)


def _replay_table(binding: Any, record: Any, h: float, path: Path, rows: int | None = None) -> None:
    names = list(binding.measurement_names)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time", *names])
        for k in range(record.n if rows is None else rows):
            writer.writerow([repr(k * h), *(repr(float(record[m][k])) for m in names)])


def _fmpy_replay(fmu: Path, table: Path, n: int, h: float, u_name: str) -> tuple[float, Any]:
    import fmpy
    from fmpy.util import read_csv

    signals = read_csv(str(table))
    t0 = time.perf_counter()
    rows = fmpy.simulate_fmu(
        str(fmu), stop_time=n * h, output_interval=h, input=signals, output=[u_name]
    )
    return (time.perf_counter() - t0) / n * 1e6, rows[u_name][1 : n + 1]


def _fmusim(
    command: str, fmu: Path, table: Path | None, steps: int, h: float, u_name: str, out: Path
) -> tuple[float, Any]:
    argv = [command, "--interface-type", "cs", "--stop-time", repr(steps * h)]
    argv += ["--output-interval", repr(h), "--output-variable", u_name]
    argv += ["--output-file", str(out)]
    if table is not None:
        argv += ["--input-file", str(table)]
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    t0 = time.perf_counter()
    subprocess.run([*argv, str(fmu)], env=env, check=True, capture_output=True)
    elapsed = time.perf_counter() - t0
    with out.open() as handle:
        values = [float(row[1]) for row in list(csv.reader(handle))[2:]]
    return elapsed, np.array(values[:steps])


def _fmusim_step(
    command: str, fmu: Path, table: Path | None, steps: int, h: float, u_name: str, work: Path
) -> tuple[float, Any]:
    """fmusim's cost per step beyond a one-step run (microseconds), and its outputs."""
    long, replayed = _fmusim(command, fmu, table, steps, h, u_name, work / "o.csv")
    short, _ = _fmusim(command, fmu, table, 1, h, u_name, work / "s.csv")
    return (long - short) / (steps - 1) * 1e6, replayed


def _summary(figures: dict[str, Any], name: str, values: list[float]) -> None:
    figures[f"{name}_step_us_median"] = statistics.median(values)
    figures[f"{name}_step_us_range"] = f"{min(values):.1f}-{max(values):.1f}"


def bench_engines(
    repeats: int = 3, problem: str | None = None, controller: str = "lbsc"
) -> dict[str, Any]:
    from lbsc_fmi.bench.engine_floor import floor_fmu, floor_ssp
    from lbsc_fmi.bench.fmpy_loop import fmpy_fmu_loop
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.engines import run_in_engine
    from lbsc_fmi.export.controller import export_controller
    from lbsc_fmi.export.loop import export_loop
    from lbsc_fmi.master.cosim import run_episode

    binding = load_problem(problem)
    base = binding.load_scenario()
    scenario = base.replace(coupling="jacobi")  # as the engines run it
    n, h = scenario.n_steps, scenario.control_period
    u_name = binding.input_names[0]
    fmusim = fmusim_command()
    per_step: dict[str, list[float]] = {
        k: [] for k in ("native", "libcosim", "libcosim-recorded", "fmpy-ssp", "fmpy-fmus", "fmpy")
    }
    per_step["fmpy-ssp_in_fmus"] = []
    if fmusim:
        per_step["fmusim"], per_step["fmusim-no-table"], per_step["fmusim-fifth"] = [], [], []
    floors = [e for e in ("libcosim", "fmpy-ssp", "fmpy-fmus", "fmpy", "fmusim") if e in per_step]
    per_step.update({f"{e}-floor": [] for e in floors})
    differences: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        ssp = work / "loop.ssp"
        export_loop(binding, controller, ssp, scenario=scenario, runtime="native")
        fmu = export_controller(
            binding, controller, work / "c.fmu", scenario=base, runtime="native"
        )
        record = run_episode(base, make_controller(controller, base), problem=binding).trajectory
        table, fifth = work / "measurements.csv", work / "fifth.csv"
        _replay_table(binding, record, h, table)
        _replay_table(binding, record, h, fifth, rows=n // 5)
        floor = floor_fmu(fmu, work / "floor.fmu")
        floor_loop = floor_ssp(ssp, "controller", work / "floor.ssp")
        decided = np.asarray(record[u_name][:n], dtype=float)
        for _ in range(repeats):
            native = run_episode(scenario, make_controller(controller, scenario), problem=binding)
            per_step["native"].append(native.wall_time / n * 1e6)
            # each engine, then at once its floor (the pairs' differences are figures)
            per_step["libcosim"].append(_libcosim(ssp, n, h))
            per_step["libcosim-floor"].append(_libcosim(floor_loop, n, h))
            run = run_in_engine(scenario, controller, engine="libcosim", problem=binding)
            per_step["libcosim-recorded"].append(run.wall_time / n * 1e6)
            total, inside, runner_u = _fmpy_ssp(ssp, n, h, u_name)
            per_step["fmpy-ssp"].append(total)
            per_step["fmpy-ssp_in_fmus"].append(inside)
            per_step["fmpy-ssp-floor"].append(_fmpy_ssp(floor_loop, n, h, u_name)[0])
            cost, loop_u = fmpy_fmu_loop(ssp, n, h, ("controller", u_name))
            per_step["fmpy-fmus"].append(cost)
            differences["fmpy-fmus"] = float(np.max(np.abs(loop_u - runner_u)))
            cost, _ = fmpy_fmu_loop(floor_loop, n, h, ("controller", u_name))
            per_step["fmpy-fmus-floor"].append(cost)
            cost, replayed = _fmpy_replay(fmu, table, n, h, u_name)
            per_step["fmpy"].append(cost)
            differences["fmpy"] = float(np.max(np.abs(replayed - decided)))
            per_step["fmpy-floor"].append(_fmpy_replay(floor, table, n, h, u_name)[0])
            if fmusim:
                cost, replayed = _fmusim_step(fmusim, fmu, table, n, h, u_name, work)
                per_step["fmusim"].append(cost)
                differences["fmusim"] = float(np.max(np.abs(replayed - decided)))
                cost, _ = _fmusim_step(fmusim, floor, table, n, h, u_name, work)
                per_step["fmusim-floor"].append(cost)
                cost, _ = _fmusim_step(fmusim, fmu, None, n, h, u_name, work)
                per_step["fmusim-no-table"].append(cost)
                cost, _ = _fmusim_step(fmusim, fmu, fifth, n // 5, h, u_name, work)
                per_step["fmusim-fifth"].append(cost)
    figures: dict[str, Any] = {
        "problem": binding.name,
        "controller": f"{controller} (native FMU)",
        "steps": n,
        "repeats": repeats,
        "fmusim": fmusim or "not found (set $LBSC_FMI_FMUSIM)",
    }
    for name, values in per_step.items():
        _summary(figures, name, values)
    native_median = figures["native_step_us_median"]
    for name in per_step:
        if name != "native":
            figures[f"{name}_over_native"] = figures[f"{name}_step_us_median"] / native_median
    for name in floors:
        above = [a - b for a, b in zip(per_step[name], per_step[f"{name}-floor"], strict=True)]
        figures[f"{name}_above_floor_over_native"] = statistics.median(above) / native_median
    for name, value in differences.items():
        figures[f"{name}_max_input_difference"] = value
    return figures
