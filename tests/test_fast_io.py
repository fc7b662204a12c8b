"""StepIO (lbsc_fmi.plant.fast_io): the compiled per-step FMI calls against the reference
StepIO and the plain RealPort / FmuSlave.step sequence of the master loop — bit-identical
outputs and clock, and the same exception type and message on every error path."""

from __future__ import annotations

import ctypes
import re
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from lbsc_fmi.binding.registry import load_problem, plant_fmu
from lbsc_fmi.errors import ConfigError, FmuError, FmuStepError, NonFiniteOutputError
from lbsc_fmi.plant import fast_io
from lbsc_fmi.plant.fast_io import CompiledStepIO, ReferenceStepIO, StepIO
from lbsc_fmi.plant.fmu import FmuSlave

needs_c = pytest.mark.skipif(not fast_io.compiled_available(), reason="_cstep not built")

# input amplitudes per problem: (exogenous, controlled), around the FMU's start values
AMPLITUDES = {"ccc": ((0.5, 0.002, 0.01), (600.0,)), "acc": ((2.0,), (400.0,))}
N_STEPS = 300


def _inputs(problem: str, base_exo: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    a_exo, a_u = AMPLITUDES[problem]
    exo = base_exo + np.asarray(a_exo) * np.sin(0.07 * k + np.arange(len(a_exo)))
    u = np.asarray(a_u) * np.cos(0.05 * k) + 0.1 * k % 7
    return exo, u


def _h(k: int) -> float:
    return 0.1 if k < N_STEPS // 2 else 0.02  # a change of step size re-anchors the clock


@pytest.fixture
def slave_for() -> Iterator[Callable[[str, int], FmuSlave]]:
    opened: list[FmuSlave] = []

    def make(problem: str, version: int) -> FmuSlave:
        slave = FmuSlave(plant_fmu(load_problem(problem), version))
        opened.append(slave)
        slave.initialize()
        return slave

    yield make
    for slave in opened:
        slave.close()


def _names(problem: str) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    b = load_problem(problem)
    return b.exogenous_names, b.input_names, b.measurement_names


def _run_step_io(slave: FmuSlave, problem: str, compiled: bool, jacobi: bool) -> np.ndarray:
    io = slave.step_io(*_names(problem), compiled=compiled)
    assert io.compiled is (compiled and fast_io.compiled_available())
    base = io.exo_port.read().copy()
    rows = []
    for k in range(N_STEPS):
        exo, u = _inputs(problem, base, k)
        y = io.observe(exo, not (jacobi and k > 0))
        assert np.shares_memory(y, io.y_port.values)
        rows.append(y.copy())
        io.advance(u, _h(k))
    return np.array(rows)


def _run_plain(slave: FmuSlave, problem: str, jacobi: bool) -> np.ndarray:
    """The master loop's own sequence (lbsc_fmi.master.cosim.run_episode)."""
    exo_names, u_names, y_names = _names(problem)
    exo_port, u_port, y_port = (
        slave.inputs(exo_names),
        slave.inputs(u_names),
        slave.outputs(y_names),
    )
    base = exo_port.read().copy()
    rows = []
    for k in range(N_STEPS):
        exo, u = _inputs(problem, base, k)
        late = jacobi and k > 0
        if not late:
            exo_port.values[:] = exo
            exo_port.write()
        rows.append(y_port.read().copy())
        if late:
            exo_port.values[:] = exo
            exo_port.write()
        u_port.values[:] = u
        u_port.write()
        slave.step(_h(k))
    return np.array(rows)


def _clock(slave: FmuSlave) -> tuple[float, float, float, int]:
    return slave.time, slave._start_time, slave._step_size, slave._n_steps


@needs_c
@pytest.mark.parametrize("jacobi", [False, True], ids=["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("problem", ["ccc", "acc"])
def test_outputs_are_bit_identical(slave_for, problem: str, version: int, jacobi: bool) -> None:
    slaves = [slave_for(problem, version) for _ in range(3)]
    compiled = _run_step_io(slaves[0], problem, True, jacobi)
    reference = _run_step_io(slaves[1], problem, False, jacobi)
    plain = _run_plain(slaves[2], problem, jacobi)
    assert compiled.shape == (N_STEPS, len(_names(problem)[2]))
    assert np.ptp(compiled, axis=0).max() > 1.0  # the inputs did move the plant
    assert np.array_equal(compiled, plain) and np.array_equal(reference, plain)
    assert compiled.tobytes() == plain.tobytes()  # bit-identical, signed zeros included
    clocks = [_clock(s) for s in slaves]
    assert clocks[0] == clocks[1] == clocks[2]
    assert clocks[0][1:] == (15.0, 0.02, N_STEPS // 2)  # anchored where h changed


@needs_c
def test_compiled_is_chosen_and_reference_on_request(slave_for) -> None:
    slave = slave_for("ccc", 2)
    assert isinstance(slave.step_io(*_names("ccc")), CompiledStepIO)
    assert isinstance(slave.step_io(*_names("ccc"), compiled=False), ReferenceStepIO)


def test_reference_when_the_extension_is_missing(slave_for, monkeypatch) -> None:
    monkeypatch.setattr(fast_io, "_cstep", None)
    assert isinstance(slave_for("acc", 3).step_io(*_names("acc")), ReferenceStepIO)


@needs_c
def test_clock_follows_state_restore(slave_for) -> None:
    """The core reads FmuSlave's clock at every step, so set_state rewinds it for both."""
    slave = slave_for("ccc", 2)
    io = slave.step_io(*_names("ccc"))
    base = io.exo_port.read().copy()
    for k in range(40):
        io.observe(_inputs("ccc", base, k)[0], True)
        io.advance(_inputs("ccc", base, k)[1], 0.1)
    saved = slave.get_state()
    ahead = []
    for _ in range(2):
        rows = []
        for k in range(40, 80):
            exo, u = _inputs("ccc", base, k)
            rows.append(io.observe(exo, True).copy())
            io.advance(u, 0.1)
        ahead.append((np.array(rows), _clock(slave)))
        slave.set_state(saved)
    slave.free_state(saved)
    assert np.array_equal(ahead[0][0], ahead[1][0]) and ahead[0][1] == ahead[1][1]


# -- error paths: same type and message on both implementations ------------------------------


def _both(
    slave_for, problem: str, version: int, provoke: Callable[[StepIO], object]
) -> list[BaseException]:
    """Run ``provoke`` on a fresh instance with each implementation; the raised exceptions."""
    raised = []
    for compiled in (True, False):
        slave = slave_for(problem, version)
        io = slave.step_io(*_names(problem), compiled=compiled)
        assert io.compiled is (compiled and fast_io.compiled_available())
        with pytest.raises(Exception) as info:
            provoke(io)
        raised.append(info.value)
    assert type(raised[0]) is type(raised[1])
    assert str(raised[0]) == str(raised[1])
    return raised


@needs_c
@pytest.mark.parametrize("version", [2, 3])
def test_non_finite_input_is_refused_alike(slave_for, version: int) -> None:
    def provoke(io: StepIO) -> None:
        io.observe([0.0, 0.015, 0.0], True)
        io.advance([500.0], 0.1)
        io.observe([0.0, 0.015, 0.0], True)
        io.advance([np.nan], 0.1)

    exc = _both(slave_for, "ccc", version, provoke)[0]
    assert isinstance(exc, FmuStepError)
    assert exc.__cause__ is None
    pattern = r"CCCPlant\.fmu: fmi[23]Set(Real|Float64) returned Error \(setting u4=nan\); FMU log"
    assert re.match(pattern, str(exc))


@needs_c
@pytest.mark.parametrize("exo_first", [True, False])
def test_non_finite_exogenous_input_is_refused_alike(slave_for, exo_first: bool) -> None:
    exc = _both(slave_for, "acc", 2, lambda io: io.observe([np.inf], exo_first))[0]
    assert isinstance(exc, FmuStepError)
    assert "fmi2SetReal returned Error (setting v_lead=inf)" in str(exc)


@needs_c
@pytest.mark.parametrize("version", [2, 3])
def test_do_step_discard_alike(slave_for, version: int) -> None:
    """g_dtheta = 1e308 overflows the state: Discard, clock unchanged, steps on when sane."""
    slaves: list[FmuSlave] = []

    def provoke(io: StepIO) -> None:
        slaves.append(io.slave)
        io.observe([0.0, 0.015, 0.0], True)
        io.advance([0.0], 0.02)
        io.observe([0.0, 0.015, 1e308], True)
        io.advance([0.0], 0.02)

    exc = _both(slave_for, "ccc", version, provoke)[0]
    assert isinstance(exc, FmuStepError)
    assert "DoStep returned Discard (doStep at t=0.02 s, h=0.02 s)" in str(exc)
    assert "non-finite" in str(exc)
    for slave in slaves:
        assert _clock(slave) == (0.02, 0.0, 0.02, 1)
    outputs = []
    for i, slave in enumerate(slaves):
        io = slave.step_io(*_names("ccc"), compiled=i == 0)
        io.advance([0.0], 0.02, [0.0, 0.015, 0.0])
        assert slave.time == 0.04
        outputs.append(io.observe(None, True).copy())
    assert np.array_equal(outputs[0], outputs[1])


@needs_c
@pytest.mark.parametrize("version", [2, 3])
def test_do_step_error_alike(slave_for, version: int) -> None:
    """doStep from the wrong communication point returns Error."""

    def provoke(io: StepIO) -> None:
        io.advance([0.0], 0.02)
        io.slave.time = 0.5
        io.advance([0.0], 0.02)

    exc = _both(slave_for, "acc", version, provoke)[0]
    assert isinstance(exc, FmuStepError)
    assert "DoStep returned Error (doStep at t=0.5 s, h=0.02 s); FMU log" in str(exc)


def _corrupting_get(version: int, real: int, positions: list[int]) -> ctypes._CFuncPtr:
    """A C-callable stand-in for fmiGetReal/fmi3GetFloat64 that returns NaN and inf."""
    args = [
        ctypes.c_void_p,
        ctypes.POINTER(ctypes.c_uint32),
        ctypes.c_size_t,
        ctypes.POINTER(ctypes.c_double),
    ]
    proto = ctypes.CFUNCTYPE(ctypes.c_int, *args, *([ctypes.c_size_t] if version == 3 else []))
    inner = proto(real)

    def get(*call: object) -> int:
        status = inner(*call)
        buf = call[3]
        buf[positions[0]] = float("nan")  # type: ignore[index]
        buf[positions[1]] = float("inf")  # type: ignore[index]
        return int(status)

    return proto(get)


@needs_c
@pytest.mark.parametrize("version", [2, 3])
def test_non_finite_outputs_alike(slave_for, version: int, monkeypatch) -> None:
    """An FMU whose get call hands back NaN/inf (emulated around the real call on both
    paths): NonFiniteOutputError names the variables, the same on both."""
    names = _names("ccc")[2]
    positions = [names.index("a5"), names.index("F2")]
    keep = []
    real_addresses = fast_io._function_addresses

    def addresses(slave: FmuSlave) -> tuple[int, int, int]:
        set_a, get_a, step_a = real_addresses(slave)
        keep.append(_corrupting_get(version, get_a, positions))
        return set_a, ctypes.cast(keep[-1], ctypes.c_void_p).value, step_a  # type: ignore[return-value]

    monkeypatch.setattr(fast_io, "_function_addresses", addresses)

    def provoke(io: StepIO) -> None:
        if not io.compiled:
            slave = io.slave
            real_get = slave._get_real

            def corrupt(refs: object, n: int, buf: ctypes.Array[ctypes.c_double]) -> None:
                real_get(refs, n, buf)
                buf[positions[0]] = float("nan")
                buf[positions[1]] = float("inf")

            slave._get_real = corrupt
        io.observe(None, True)

    exc = _both(slave_for, "ccc", version, provoke)[0]
    assert isinstance(exc, NonFiniteOutputError)
    assert str(exc) == "CCCPlant.fmu: non-finite output at t=0 s: a5=nan, F2=inf"


@needs_c
def test_bad_rows_and_closed_instance_alike(slave_for) -> None:
    for row in ([1.0, 2.0], 3.0, "abc"):
        exc = _both(slave_for, "acc", 2, lambda io, r=row: io.observe(r, True))[0]
        assert isinstance(exc, ConfigError)
        assert str(exc).startswith(
            "StepIO: exo_row needs one number per exogenous input (v_lead), 1 in all; got "
        )
    exc = _both(slave_for, "ccc", 2, lambda io: io.advance([1.0, 2.0], 0.1))[0]
    assert isinstance(
        exc, ConfigError
    ) and "u_row needs one number per controlled input (u4)" in str(exc)
    exc = _both(slave_for, "ccc", 2, lambda io: io.observe([0.0], False))[0]
    assert isinstance(exc, ConfigError) and "3 in all; got [0.0]" in str(exc)

    def closed(io: StepIO) -> None:
        io.slave.close()
        io.observe(None, True)

    exc = _both(slave_for, "acc", 3, closed)[0]
    assert type(exc) is FmuError and "the FMU instance is closed" in str(exc)


def _do_step_returning(status: int, version: int, real: int) -> ctypes._CFuncPtr:
    """A C-callable stand-in for fmiDoStep: the real step, then ``status`` if it was OK."""
    if version == 2:
        proto = ctypes.CFUNCTYPE(
            ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int
        )
    else:
        flag, last = ctypes.POINTER(ctypes.c_bool), ctypes.POINTER(ctypes.c_double)
        proto = ctypes.CFUNCTYPE(
            ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
            flag, flag, flag, last,
        )  # fmt: skip
    inner = proto(real)
    return proto(lambda *call: inner(*call) or status)


@needs_c
@pytest.mark.parametrize("status", [1, 2, 3])
@pytest.mark.parametrize("version", [2, 3])
def test_status_threshold_alike(slave_for, version: int, status: int, monkeypatch) -> None:
    """Warning passes (fmpy's check), Discard and Error raise: the same doStep stand-in on
    both paths (the compiled core's function address, fmpy's function table)."""
    step_name = fast_io.FUNCTIONS[version][2]
    keep = []
    real_addresses = fast_io._function_addresses

    def addresses(slave: FmuSlave) -> tuple[int, int, int]:
        set_a, get_a, step_a = real_addresses(slave)
        keep.append(_do_step_returning(status, version, step_a))
        return set_a, get_a, ctypes.cast(keep[-1], ctypes.c_void_p).value  # type: ignore[return-value]

    monkeypatch.setattr(fast_io, "_function_addresses", addresses)
    runs = []
    for compiled in (True, False):
        slave = slave_for("acc", version)
        if not compiled:
            step_a = ctypes.cast(getattr(slave._fmu.dll, step_name), ctypes.c_void_p).value
            keep.append(_do_step_returning(status, version, step_a))
            slave._fmu._functions[step_name] = keep[-1]
        io = slave.step_io(*_names("acc"), compiled=compiled)
        rows: list[np.ndarray] = []
        try:
            for k in range(20):
                rows.append(io.observe([13.0 + 0.1 * k], True).copy())
                io.advance([50.0 * k], 0.1)
        except FmuStepError as exc:
            runs.append((np.array(rows), str(exc), slave.time))
        else:
            runs.append((np.array(rows), None, slave.time))
    assert runs[0][1] == runs[1][1] and runs[0][2] == runs[1][2]
    assert np.array_equal(runs[0][0], runs[1][0])
    if status == 1:
        assert runs[0][1] is None and runs[0][0].shape == (20, 6)
    else:
        label = {2: "Discard", 3: "Error"}[status]
        assert (
            runs[0][1] == f"ACCPlant.fmu: {step_name} returned {label} (doStep at t=0.0 s, h=0.1 s)"
        )
