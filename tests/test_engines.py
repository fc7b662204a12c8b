"""The exported loop (``lbsc-fmi export ssp``) in libcosim and in FMPy's SSP runner, against the
native master in the same coupling: the paper scenario and the ACC benchmark to their end.

Both engines are Jacobi. Each difference from the native Jacobi master has a cause in the
engine's documented semantics, and each is pinned here by emulating it in the native master:

* libcosim keeps time on an integer nanosecond grid and gives each FMU ``t_j+1 - t_j`` as a
  double, a few ulp off h (``clock="nanoseconds"``). Without the emulation a learning-free
  controller still agrees to 1e-12; LBSC's GP refits amplify the ulps within seconds.
* FMPy's ``simulate_ssp`` sets every connector to 0 before its loop, so the plant's first step
  runs with all inputs 0 (``zero_first_inputs``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.engines import run_in_engine
from lbsc_fmi.master.cosim import RunResult, run_episode
from lbsc_fmi.record.schema import TIMING_COLUMNS, RecordSchema
from lbsc_fmi.settings import FMPY_SSP, LIBCOSIM, Engine, RunSettings, engine_named

pytest.importorskip("pythonfmu")
libcosimpy = pytest.importorskip("libcosimpy")

CCC = load_problem("ccc")
ACC = load_problem("acc")


def _signals(binding: Any, run: RunResult) -> np.ndarray:
    """Positions, velocities and the input: what the agreement is judged on."""
    traj = run.trajectory
    names = [m.name for m in binding.measurements if m.noise in ("position", "velocity")]
    return np.column_stack([traj[n] for n in (*names, *binding.input_names)])


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def _native(
    binding: Any, scenario: Any, controller: str, emulation: Engine | None = None
) -> RunResult:
    """The native master in Jacobi coupling; the controller is told so by the scenario (as the
    exported loop's is), so it learns against the input the plant ran with."""
    scenario = scenario.replace(coupling="jacobi")
    settings = RunSettings(emulation=emulation)
    controller_ = make_controller(controller, scenario)
    return run_episode(scenario, controller_, problem=binding, settings=settings)


@pytest.fixture(scope="module")
def paper_libcosim() -> RunResult:
    return run_in_engine(CCC.load_scenario(), "lbsc", engine="libcosim", problem=CCC)


@pytest.mark.slow
def test_libcosim_runs_the_paper_loop_like_the_native_jacobi_master(
    paper_libcosim: RunResult,
) -> None:
    scenario = CCC.load_scenario()
    run = paper_libcosim
    assert run.completed and run.trajectory.n == scenario.n_steps == 5000  # 100 s
    assert run.engine == "libcosim" and run.coupling == "jacobi"
    native = _native(CCC, scenario, "lbsc", LIBCOSIM)
    assert _relative(_signals(CCC, run), _signals(CCC, native)) < 1e-9
    # the diagnostics are the controller's own: V and the GP band agree too
    for column in ("V", "mu_car4", "sigma_car4", "qp_status"):
        np.testing.assert_allclose(run.trajectory[column], native.trajectory[column], rtol=1e-9)
    # not a vacuous agreement: Jacobi is not Gauss-Seidel
    gauss_seidel = run_episode(scenario, make_controller("lbsc", scenario), problem=CCC)
    assert _relative(_signals(CCC, run), _signals(CCC, gauss_seidel)) > 1e-6


@pytest.mark.slow
def test_the_nanosecond_clock_explains_the_remaining_difference(
    paper_libcosim: RunResult,
) -> None:
    """libcosim equals the native master on libcosim's nanosecond clock (previous test); on
    the exact clock the same master differs by more than that test's 1e-9 (measured 3.2e-8:
    the time feature's nanosecond rounding carried through the GP refits; 1e-6 before the
    refits' evaluation cap), while the nominal controller, which has no GP, agrees within
    1e-12 on either clock."""
    scenario = CCC.load_scenario()
    exact = _native(CCC, scenario, "lbsc")  # h exactly, every step
    assert _relative(_signals(CCC, paper_libcosim), _signals(CCC, exact)) > 1e-9
    short = scenario.replace(duration=20.0, phases=())
    cbf = run_in_engine(short, "cbf-clf-qp", engine="libcosim", problem=CCC)
    assert _relative(_signals(CCC, cbf), _signals(CCC, _native(CCC, short, "cbf-clf-qp"))) < 1e-12


@pytest.mark.slow
def test_fmpy_runs_the_paper_loop_like_the_native_master_with_its_start() -> None:
    scenario = CCC.load_scenario()
    run = run_in_engine(scenario, "lbsc", engine="fmpy-ssp", problem=CCC)
    assert run.completed and run.trajectory.n == 5000
    assert run.trajectory["u4"][0] == 0.0  # FMPy's connectors start at 0
    native = _native(CCC, scenario, "lbsc", FMPY_SSP)
    assert _relative(_signals(CCC, run), _signals(CCC, native)) < 1e-9
    plain = _native(CCC, scenario, "lbsc")
    assert _relative(_signals(CCC, run), _signals(CCC, plain)) > 1e-6


@pytest.mark.parametrize("engine", ["libcosim", "fmpy-ssp"])
def test_the_acc_loop_agrees_in_both_engines(engine: str) -> None:
    scenario = ACC.load_scenario()
    run = run_in_engine(scenario, "lbsc", engine=engine, problem=ACC)
    assert run.completed and run.trajectory.n == scenario.n_steps
    native = _native(ACC, scenario, "lbsc", engine_named(engine))
    assert _relative(_signals(ACC, run), _signals(ACC, native)) < 1e-9
    # every diagnostic the table has the controller FMU output is recorded, Integer ones too
    diagnostics = RecordSchema.of(ACC, ACC.control_problem(scenario)).diagnostics
    assert diagnostics.integer == ("stability_traded", "qp_status")
    assert {"u_ref_F_w", "intervention_F_w"} <= set(diagnostics.names)
    for name in diagnostics.names:
        if name not in TIMING_COLUMNS:
            got, want = run.trajectory[name], native.trajectory[name]
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12, err_msg=name)
    for name in diagnostics.integer:
        assert np.array_equal(run.trajectory[name], np.round(run.trajectory[name]))


def test_two_exported_controllers_in_one_libcosim_execution(tmp_path: Any) -> None:
    """LBSC and CBF-CLF-QP on two plant instances in one execution run as each does alone."""
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from lbsc_fmi.binding.registry import plant_fmu
    from lbsc_fmi.export.controller import export_controller
    from lbsc_fmi.export.source import export_source

    log_output_level(CosimLogLevel.ERROR)
    scenario = CCC.load_scenario().replace(duration=4.0, phases=(), coupling="jacobi")
    h, n = scenario.control_period, scenario.n_steps
    source = export_source(CCC, tmp_path / "source.fmu", scenario=scenario)
    execution = CosimExecution.from_step_size(step_size=round(h * 1e9))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)

    def refs(path: Any) -> dict[str, int]:
        return {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}

    def add(path: Any, name: str) -> int:
        index: int = execution.add_local_slave(
            CosimLocalSlave(fmu_path=str(path), instance_name=name)
        )
        return index

    isrc = add(source, "source")
    sv = refs(source)
    plants = {}
    for controller in ("lbsc", "cbf-clf-qp"):
        fmu = export_controller(CCC, controller, tmp_path / f"{controller}.fmu", scenario=scenario)
        pfmu = plant_fmu(CCC, 2)
        ip, ic = add(pfmu, f"plant_{controller}"), add(fmu, f"controller_{controller}")
        pv, cv = refs(pfmu), refs(fmu)
        for name, value in CCC.start_values(scenario).items():
            execution.real_initial_value(ip, pv[name], float(value))
        for m in CCC.measurement_names:
            execution.connect_real_variables(ip, pv[m], ic, cv[m])
        execution.connect_real_variables(ic, cv["u4"], ip, pv["u4"])
        for e in CCC.exogenous_names:
            execution.connect_real_variables(isrc, sv[e], ip, pv[e])
        plants[controller] = (ip, pv["u4"])
    inputs: dict[str, list[float]] = {c: [] for c in plants}
    for _ in range(n):
        assert execution.step()
        for c, (ip, ref) in plants.items():
            inputs[c].append(observer.last_real_values(ip, [ref])[0])
    for controller in plants:
        alone = _native(CCC, scenario, controller, LIBCOSIM)
        np.testing.assert_allclose(inputs[controller], alone.trajectory["u4"], rtol=1e-9, atol=0)
    assert not np.allclose(inputs["lbsc"], inputs["cbf-clf-qp"])


def test_the_fmpy_fmu_loop_decides_as_fmpys_ssp_runner(tmp_path: Any) -> None:
    """bench engines' FMPy loop (lbsc_fmi.bench.fmpy_loop: one setReal / getReal per FMU and
    step) runs the SSP runner's step semantics: the native controller's input over 6 s, GP
    refits included (the first full window at step 29), equals the runner's bit for bit."""
    from lbsc_fmi.bench.engines import _fmpy_ssp
    from lbsc_fmi.bench.fmpy_loop import fmpy_fmu_loop
    from lbsc_fmi.export.loop import export_loop

    scenario = CCC.load_scenario().replace(coupling="jacobi", duration=6.0)
    n, h, u = scenario.n_steps, scenario.control_period, CCC.input_names[0]
    ssp = export_loop(CCC, "lbsc", tmp_path / "loop.ssp", scenario=scenario, runtime="native").path
    _, _, runner = _fmpy_ssp(ssp, n, h, u)
    _, looped = fmpy_fmu_loop(ssp, n, h, ("controller", u))
    assert len(looped) == n and np.ptp(looped) > 0.0
    np.testing.assert_array_equal(looped, runner)
