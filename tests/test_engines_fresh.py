"""The exported loop run as a user runs it: ``lbsc-fmi export ssp``, then the archive in a new
process that imports nothing of lbsc-fmi itself (libcosim, FMPy's SSP runner, and a C master,
tests/data/c_master/loop.c), against the native master emulating that engine: positions,
velocities and the input within 1e-9 (relative to max(1, |value|)), for the paper scenario
and ACC (100 s, LBSC).

The loop's controller and scenario source are native FMUs (``--runtime native``, the
default): the C master runs them with no Python environment variables at all, ends as a C
program normally ends (every instance freed, every binary unloaded), 200 times in a row, and
under AddressSanitizer and UBSan with every binary rebuilt from the sources the FMUs carry.
The PythonFMU loop keeps working in a C master as the README tells (libpython preloaded).

A fresh process is what the in-process tests (test_engines.py) cannot show. (With the
PythonFMU controller, before the compiled core kept BLAS off the decision path and the runtime
limited every BLAS library, such a run differed from the native one by 0.46 N from step 504.)
"""

from __future__ import annotations

import io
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
"""  # and the process ends as any Python ends (native FMUs: nothing to work around)


#: How the PythonFMU controller's host process may die (README, known limitations; issue 18
#: replaces it by a native FMU): glibc's heap check aborting, rarely (1 of 22 CI runs).
_PYTHONFMU_ABORT = ("corrupted double-linked list", "free(): invalid", "double free")


def _python(script: str, *args: str, retries: int = 0) -> None:
    """``script`` in a fresh Python; ``retries``: how often the PythonFMU host's known abort
    is run again (a native loop gets none: any failure fails)."""
    env = {**os.environ}
    for key in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.pop(key, None)  # the user's default: as many BLAS threads as cores
    for attempt in range(retries + 1):  # the known abort is run again; anything else fails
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


def _native_components(ssp: Path) -> list[str]:
    """The archive's FMUs whose binary is native (lbsc-fmi's C, no Python)."""
    out = []
    with zipfile.ZipFile(ssp) as archive:
        for name in archive.namelist():
            if name.startswith("resources/") and name.endswith(".fmu"):
                md = read_model_description(io.BytesIO(archive.read(name)))
                if "PythonFMU" not in (md.generationTool or ""):
                    out.append(Path(name).stem)
    return sorted(out)


@pytest.fixture(scope="module")
def loops(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = {}
    for name in PROBLEMS:
        path = tmp_path_factory.mktemp(name) / "loop.ssp"
        export_loop(load_problem(name), "lbsc", path)
        assert _native_components(path) == ["controller", "plant", "source"]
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


def _compile_loop(work: Path, extra: tuple[str, ...] = ()) -> Path:
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler")
    out = work / "loop"
    source = HERE / "data" / "c_master" / "loop.c"
    subprocess.run(
        [compiler, "-O1", "-Wall", "-Wextra", "-Werror", *extra, "-I", str(HEADERS),
         str(source), "-o", str(out), "-ldl"],
        check=True,
    )  # fmt: skip
    return out


@pytest.fixture(scope="module")
def c_loop(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _compile_loop(tmp_path_factory.mktemp("c-loop"))


def _plan(
    ssp: Path, binding: Any, work: Path, *, steps: int | None = None, clean: bool = True
) -> tuple[Path, list[str]]:
    """The C master's plan for the archive's FMUs: the SSP's wiring, by value reference
    (``steps``: fewer than the scenario's; ``clean``: end by freeing and unloading all)."""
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
    lines.append(f"steps {steps or scenario.n_steps} {scenario.control_period!r}")
    if clean:
        lines.append("clean_exit")
    plan = work / "plan.txt"
    plan.write_text("\n".join(lines) + "\n")
    return plan, names


#: A C master's environment without Python: nothing but the command search path.
BARE_ENV = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}


def _run_plan(loop: Path, plan: Path, env: dict[str, str]) -> np.ndarray:
    run = subprocess.run([str(loop), str(plan)], env=env, capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == "", run.stderr[-3000:]
    return np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])


@pytest.mark.slow
@pytest.mark.parametrize("problem", PROBLEMS)
def test_a_c_master_in_a_fresh_process_runs_as_the_native_master(loops, c_loop, problem, tmp_path):
    """No Python environment variables at all; the master ends by freeing every instance and
    unloading every binary, and returns from main."""
    binding = load_problem(problem)
    plan, _ = _plan(loops[problem], binding, tmp_path)
    seen = _run_plan(c_loop, plan, BARE_ENV)
    native = _native(binding)  # a plain C master: h exactly, the inputs set after initialization
    assert seen.shape == (len(native) + 1, native.shape[1])
    assert _relative(seen[:-1], native) < 1e-9


@pytest.mark.slow
def test_two_hundred_consecutive_c_master_runs_all_exit_cleanly(loops, c_loop, tmp_path):
    """200 fresh processes in a row, each loading the three native FMUs, running 2 s of the
    paper scenario and unloading them: every one exits 0, silent, with the same numbers."""
    binding = load_problem("ccc")
    plan, _ = _plan(loops["ccc"], binding, tmp_path, steps=100)
    first = _run_plan(c_loop, plan, BARE_ENV)
    for _ in range(199):
        np.testing.assert_array_equal(_run_plan(c_loop, plan, BARE_ENV), first)
    assert first.shape[0] == 101 and np.ptp(first[:, -1]) > 1.0  # the controller acts


def _rebuild_with_sanitizers(folder: Path, flags: tuple[str, ...]) -> None:
    """Every FMU's binary in ``folder`` compiled again from the sources it carries."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    assert compiler is not None
    for name in ("source", "plant", "controller"):
        fmu = folder / name
        (binary,) = (fmu / "binaries" / "linux64").glob("*.so")
        c_files = sorted(p.name for p in (fmu / "sources").glob("*.c"))
        subprocess.run(
            [compiler, "-std=c99", "-O1", "-g", "-ffp-contract=off", "-shared", "-fPIC",
             *flags, "-I.", *c_files, "-o", str(binary), "-lm"],
            cwd=fmu / "sources",
            check=True,
        )  # fmt: skip


@pytest.mark.slow
def test_address_and_undefined_behaviour_sanitizers_find_nothing_in_a_100_s_episode(
    loops, c_loop, tmp_path
):
    """The paper scenario's 100 s in the C master with plant, source and controller rebuilt
    from their packed sources under ASan (leaks included) and UBSan: no report, exit 0, and
    the numbers of the plain build."""
    flags = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")
    probe = subprocess.run(
        [shutil.which("gcc") or "cc", *flags, "-x", "c", "-", "-o", str(tmp_path / "probe")],
        input="int main(void) { return 0; }",
        capture_output=True,
        text=True,
    )
    if probe.returncode != 0:
        pytest.skip(f"no sanitizer runtime here: {probe.stderr[-200:]}")
    binding = load_problem("ccc")
    plan, _ = _plan(loops["ccc"], binding, tmp_path)
    _rebuild_with_sanitizers(tmp_path, flags)
    loop = _compile_loop(tmp_path, flags)
    env = {
        **BARE_ENV,
        "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1",
        "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
    }
    sanitized = _run_plan(loop, plan, env)
    plain = _native(binding)
    assert sanitized.shape == (len(plain) + 1, plain.shape[1]) and len(plain) == 5000
    assert _relative(sanitized[:-1], plain) < 1e-9


@pytest.mark.slow
def test_the_pythonfmu_loop_runs_in_a_c_master_as_the_readme_says(tmp_path):
    """The PythonFMU path keeps working where the native one cannot go: libpython preloaded,
    the environment named (README, "Running the PythonFMU export from C")."""
    pytest.importorskip("pythonfmu")
    libpython = _libpython()
    if libpython is None:
        pytest.skip("this Python has no shared libpython to preload (a PythonFMU needs one)")
    import site

    binding = load_problem("ccc")
    ssp = tmp_path / "loop.ssp"
    export_loop(binding, "lbsc", ssp, runtime="python")
    assert _native_components(ssp) == ["plant"]
    plan, _ = _plan(ssp, binding, tmp_path / "run", clean=False)
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    env.update(  # what the README tells a C master running a PythonFMU to set
        LD_PRELOAD=str(libpython),
        PYTHONHOME=sys.base_prefix,
        PYTHONPATH=os.pathsep.join([*site.getsitepackages(), str(HERE.parent)]),
    )
    loop = _compile_loop(tmp_path)
    run = subprocess.run([str(loop), str(plan)], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    seen = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    native = _native(binding)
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
