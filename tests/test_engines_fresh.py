"""The exported loop run as a user runs it: ``lbsc-fmi export ssp``, then the archive in a new
process that imports nothing of lbsc-fmi itself (libcosim, FMPy's SSP runner, and a C master,
tests/data/c_master/loop.c), against the native master emulating that engine: positions,
velocities and the input within 1e-9 (relative to max(1, |value|)), for the paper scenario
and ACC (100 s, LBSC).

A fresh process is what the in-process tests (test_engines.py) cannot show: the exported
controller's Python loads NumPy and SciPy itself there, each with its own BLAS. (Before the
compiled core kept BLAS off the decision path and the runtime limited every BLAS library,
such a run differed from the native one by 0.46 N from step 504.)
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.export.loop import export_loop
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.settings import FMPY_SSP, LIBCOSIM, Engine, RunSettings

pytest.importorskip("pythonfmu")
pytest.importorskip("libcosimpy")

HERE = Path(__file__).parent
HEADERS = HERE.parent / "fmus" / "third_party" / "fmi"
PROBLEMS = ("ccc", "acc")

# what the user's script does, in a process of its own: only the engine and NumPy imported
LIBCOSIM_SCRIPT = """
import json, sys
import numpy as np
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
ssp, out, names, n = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), int(sys.argv[4])
log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_ssp_file(ssp)
last = CosimObserver.create_last_value()
execution.add_observer(last)
plant = {i.name.decode(): i.index for i in execution.slave_infos()}["plant"]
refs = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
vrs = [refs[name] for name in names]
rows = []
for k in range(n):
    assert execution.step(), k
    rows.append(last.last_real_values(plant, vrs))
np.save(out, np.array(rows))
"""

FMPY_SCRIPT = """
import json, os, sys
import numpy as np
from fmpy.ssp.simulation import simulate_ssp
ssp, out, names, n, h = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
rows = simulate_ssp(ssp, stop_time=(n - 0.5) * h, step_size=h)[:n]
np.save(out, np.column_stack([rows["plant." + name].astype(float) for name in names]))
os._exit(0)  # as the README tells a master hosting the PythonFMU (its finalization can crash)
"""


#: How the PythonFMU controller's host process may die (README, known limitations; issue 18
#: replaces it by a native FMU): glibc's heap check aborting, rarely (1 of 22 CI runs).
_PYTHONFMU_ABORT = ("corrupted double-linked list", "free(): invalid", "double free")


def _python(script: str, *args: str) -> None:
    env = {**os.environ}
    for key in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.pop(key, None)  # the user's default: as many BLAS threads as cores
    for attempt in range(3):  # the known abort is run again; anything else fails at once
        run = subprocess.run(
            [sys.executable, "-c", script, *args],
            env=env,
            capture_output=True,
            text=True,
            timeout=900,
        )
        aborted = run.returncode in (-6, -11) and any(m in run.stderr for m in _PYTHONFMU_ABORT)
        if not aborted:
            break
        message = f"the PythonFMU host aborted (attempt {attempt + 1}): {run.stderr[-200:]}"
        warnings.warn(message, stacklevel=2)
    assert run.returncode == 0, run.stderr[-3000:]


def _judged(binding: Any) -> list[str]:
    names = [m.name for m in binding.measurements if m.noise in ("position", "velocity")]
    return [*names, *binding.input_names]


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def _native(binding: Any, emulation: Engine | None = None) -> np.ndarray:
    scenario = binding.load_scenario().replace(coupling="jacobi")
    settings = RunSettings(emulation=emulation)
    run = run_episode(
        scenario, make_controller("lbsc", scenario), problem=binding, settings=settings
    )
    assert run.completed
    return np.column_stack([run.trajectory[name] for name in _judged(binding)])


@pytest.fixture(scope="module")
def loops(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = {}
    for name in PROBLEMS:
        path = tmp_path_factory.mktemp(name) / "loop.ssp"
        export_loop(load_problem(name), "lbsc", path)
        out[name] = path
    return out


@pytest.mark.slow
@pytest.mark.parametrize("problem", PROBLEMS)
def test_libcosim_in_a_fresh_process_runs_as_the_native_master(loops, problem, tmp_path):
    binding = load_problem(problem)
    n = binding.load_scenario().n_steps
    names = _judged(binding)
    out = tmp_path / "libcosim.npy"
    _python(LIBCOSIM_SCRIPT, str(loops[problem]), str(out), json.dumps(names), str(n))
    seen = np.load(out)  # after step k: the outputs at t_k+1, the input the plant ran step k with
    native = _native(binding, LIBCOSIM)
    k = len(binding.input_names)
    assert _relative(seen[:-1, :-k], native[1:, :-k]) < 1e-9
    assert _relative(seen[:, -k:], native[:, -k:]) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("problem", PROBLEMS)
def test_fmpy_in_a_fresh_process_runs_as_the_native_master(loops, problem, tmp_path):
    binding = load_problem(problem)
    scenario = binding.load_scenario()
    names = _judged(binding)
    out = tmp_path / "fmpy.npy"
    _python(
        FMPY_SCRIPT,
        str(loops[problem]),
        str(out),
        json.dumps(names),
        str(scenario.n_steps),
        repr(scenario.control_period),
    )
    seen = np.load(out)  # row k: the outputs after step k, the inputs step k+1 will set
    native = _native(binding, FMPY_SSP)
    k = len(binding.input_names)
    assert _relative(seen[:-1, :-k], native[1:, :-k]) < 1e-9
    assert _relative(seen[:-1, -k:], native[1:, -k:]) < 1e-9


# ------------------------------------------------------------------------------ a C master


def _libpython() -> Path | None:
    import sysconfig

    name = sysconfig.get_config_var("LDLIBRARY") or ""
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        for candidate in (f"{name}.1.0", name):
            path = Path(folder or "") / candidate
            if folder and ".so" in candidate and path.is_file():
                return path
    return None


@pytest.fixture(scope="module")
def c_loop(tmp_path_factory: pytest.TempPathFactory) -> Path:
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler")
    out = tmp_path_factory.mktemp("c-loop") / "loop"
    source = HERE / "data" / "c_master" / "loop.c"
    subprocess.run(
        [compiler, "-O1", "-Wall", "-Wextra", "-Werror", "-I", str(HEADERS), str(source),
         "-o", str(out), "-ldl"],
        check=True,
    )  # fmt: skip
    return out


def _plan(ssp: Path, binding: Any, work: Path) -> tuple[Path, list[str]]:
    """The C master's plan for the archive's FMUs: the SSP's wiring, by value reference."""
    with zipfile.ZipFile(ssp) as archive:
        archive.extractall(work)
    fmus: dict[str, Any] = {}
    lines = []
    for name in ("source", "plant", "controller"):
        path = work / "resources" / f"{name}.fmu"
        if not path.is_file():
            continue
        md = read_model_description(str(path))
        unzipped = work / name
        with zipfile.ZipFile(path) as archive:
            archive.extractall(unzipped)
        fmus[name] = (len(fmus), {v.name: v.valueReference for v in md.modelVariables})
        lines.append(f"fmu {unzipped} {md.coSimulation.modelIdentifier} {md.guid}")

    def link(a: str, b: str, variable: str) -> str:
        (i, va), (j, vb) = fmus[a], fmus[b]
        return f"connect {i} {va[variable]} {j} {vb[variable]}"

    lines += [link("source", "plant", e) for e in binding.exogenous_names]
    lines += [link("plant", "controller", m) for m in binding.measurement_names]
    lines += [link("controller", "plant", u) for u in binding.input_names]
    names = _judged(binding)
    i, refs = fmus["plant"]
    lines += [f"record {i} {refs[name]}" for name in names]
    scenario = binding.load_scenario()
    lines.append(f"steps {scenario.n_steps} {scenario.control_period!r}")
    plan = work / "plan.txt"
    plan.write_text("\n".join(lines) + "\n")
    return plan, names


@pytest.mark.slow
@pytest.mark.parametrize("problem", PROBLEMS)
def test_a_c_master_in_a_fresh_process_runs_as_the_native_master(loops, c_loop, problem, tmp_path):
    libpython = _libpython()
    if libpython is None:
        pytest.skip("this Python has no shared libpython to preload (a PythonFMU needs one)")
    import site

    binding = load_problem(problem)
    plan, _ = _plan(loops[problem], binding, tmp_path)
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    env.update(  # what the README tells a C master running a PythonFMU to set
        LD_PRELOAD=str(libpython),
        PYTHONHOME=sys.base_prefix,
        PYTHONPATH=os.pathsep.join([*site.getsitepackages(), str(HERE.parent)]),
    )
    run = subprocess.run(
        [str(c_loop), str(plan)], env=env, capture_output=True, text=True, timeout=900
    )
    assert run.returncode == 0, run.stderr[-3000:]
    seen = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    native = _native(binding)  # a plain C master: h exactly, the inputs set after initialization
    assert seen.shape == (len(native) + 1, native.shape[1])
    assert _relative(seen[:-1], native) < 1e-9


# ------------------------------------------------------------------ the command line, both ways


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["libcosim", "fmpy-ssp"])
def test_the_cli_runs_an_engine_and_reproduces_it_natively(engine, tmp_path):
    """``simulate --engine E`` (the exported loop in E) and ``simulate --engine-emulation E``
    (the native master as E runs it), each a fresh lbsc-fmi process: the same trajectory
    within 1e-9 (30 s of the paper scenario, LBSC)."""
    from fmpy.util import read_csv

    from lbsc_fmi.problems.ccc import paper_scenario
    from lbsc_fmi.scenario import save_scenario

    scenario = save_scenario(
        paper_scenario().replace(duration=30.0, phases=()), tmp_path / "short.toml"
    )
    runs = {}
    for flag in ("--engine", "--engine-emulation"):
        out = tmp_path / flag.strip("-")
        args = [sys.executable, "-m", "lbsc_fmi.cli", "simulate", "--controller", "lbsc"]
        args += ["--scenario", str(scenario), flag, engine, "--out", str(out)]
        run = subprocess.run(args, capture_output=True, text=True, timeout=900)
        assert run.returncode == 0, run.stdout + run.stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["coupling"] == "jacobi"
        assert summary["engine"] == (engine if flag == "--engine" else "native")
        runs[flag] = read_csv(str(out / "trajectory.csv"))
    names = _judged(load_problem("ccc"))
    a, b = (np.column_stack([runs[f][n] for n in names]) for f in runs)
    assert len(a) == len(b) == 1500
    assert _relative(a, b) < 1e-9
