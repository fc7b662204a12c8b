"""The plant FMU (CCCPlant) as a real FMU: FMI 2.0 and 3.0, co-simulation and model exchange.

Every test drives the built binaries through fmpy (validation, simulation, the raw FMI calls).
The FMU runs by default with the true parameters of paper Table I (PlantParameters).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import math
import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2LastSuccessfulTime,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.validation import validate_fmu

from lbsc_fmi.plant.build import build_fmus, instantiation_token
from lbsc_fmi.plant.parameters import INPUTS, OUTPUTS, PlantParameters

VERSIONS = (2, 3)
P = PlantParameters()
U_MAX = P.c_a * P.M * P.g
U_MIN = -P.c_d * P.M * P.g
STATES = [f"p{i}" for i in range(1, 6)] + [f"v{i}" for i in range(1, 6)]


# ------------------------------------------------------------------------------------------
# Helpers
# ------------------------------------------------------------------------------------------


_UNZIPPED: dict[str, str] = {}
_KEEP_ALIVE: list[Any] = []


@pytest.fixture(scope="module")
def fmus() -> Iterator[dict[int, Path]]:
    yield build_fmus()
    for directory in _UNZIPPED.values():
        shutil.rmtree(directory, ignore_errors=True)
    _UNZIPPED.clear()


def _unzip(path: Path) -> str:
    key = str(path)
    if key not in _UNZIPPED:
        _UNZIPPED[key] = str(extract(key))
    return _UNZIPPED[key]


def _fmi2_callbacks(log: Callable[[int, str, str], None]) -> fmi2CallbackFunctions:
    """FMI 2.0 callbacks whose logger calls ``log(status, category, message)``.

    Deliberately without fmpy.logging.addLoggerProxy: that C proxy keeps ONE process-wide
    target, which would afterwards point at this short-lived callback for every FMU in the
    process (and crash once it is collected). The FMU's messages are complete strings (no
    printf arguments), so the plain callback sees them as they are.
    """
    from fmpy import calloc, free

    def logger(env: Any, name: Any, status: int, category: bytes, message: bytes) -> None:
        log(status, category.decode(), message.decode())

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    _KEEP_ALIVE.append(callbacks)  # ctypes keeps the callback alive through the struct
    return callbacks


class Plant:
    """A uniform handle on one instance of the FMU (FMI 2 or 3, CS or ME) via fmpy."""

    def __init__(self, path: Path, version: int, kind: str = "cs") -> None:
        self.version = version
        self.kind = kind
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        cls: Any = {(2, "cs"): FMU2Slave, (2, "me"): FMU2Model, (3, "cs"): FMU3Slave}.get(
            (version, kind), FMU3Model
        )
        self.fmu = cls(
            guid=self.md.guid,
            unzipDirectory=_unzip(path),
            modelIdentifier="CCCPlant",
            instanceName="plant",
        )
        if version == 2:
            self._cb = _fmi2_callbacks(self._log)
            self.fmu.instantiate(callbacks=self._cb)
        else:
            self.fmu.instantiate(logMessage=self._log3)

    def _log(self, status: int, category: str, message: str) -> None:
        self.messages.append((status, category, message))

    def _log3(self, env: Any, status: int, category: bytes, message: bytes) -> None:
        self.messages.append((status, category.decode(), message.decode()))

    def errors(self) -> str:
        return "\n".join(m for s, _, m in self.messages if s >= 3)

    def set(self, **values: float) -> None:
        vrs = [self.vr[n] for n in values]
        vals = [float(v) for v in values.values()]
        if self.version == 2:
            self.fmu.setReal(vrs, vals)
        else:
            self.fmu.setFloat64(vrs, vals)

    def get(self, *names: str) -> list[float]:
        vrs = [self.vr[n] for n in names]
        if self.version == 2:
            return list(self.fmu.getReal(vrs))
        return list(self.fmu.getFloat64(vrs))

    def initialize(self, start_time: float = 0.0, **values: float) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=start_time)
            self.set(**values)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
            if self.kind == "me":
                while self.fmu.newDiscreteStates()[0]:
                    pass
                self.fmu.enterContinuousTimeMode()
        else:
            self.set(**values)
            self.fmu.enterInitializationMode(startTime=start_time)
            self.fmu.exitInitializationMode()
            if self.kind == "me":
                while self.fmu.updateDiscreteStates()[0]:
                    pass
                self.fmu.enterContinuousTimeMode()

    def step(self, t: float, h: float) -> float:
        """doStep(t, h); returns the FMU's time afterwards."""
        if self.version == 2:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            return float(self.fmu.getRealStatus(fmi2LastSuccessfulTime))
        return float(self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)[3])

    # model exchange
    def set_states(self, x: list[float]) -> None:
        self.fmu.setContinuousStates((ctypes.c_double * 10)(*x), 10)

    def derivatives(self) -> list[float]:
        dx = (ctypes.c_double * 10)()
        if self.version == 2:
            self.fmu.getDerivatives(dx, 10)
        else:
            self.fmu.getContinuousStateDerivatives(dx, 10)
        return list(dx)

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def inputs_at(t: float) -> dict[str, float]:
    """Time-varying inputs that keep the platoon plausible and touch every input."""
    return {
        "u4": 350.0 + 900.0 * math.sin(0.3 * t),
        "a1_cmd": 0.4 * math.sin(0.2 * t),
        "f_roll": 0.015 if t < 5.0 else 0.03,
        "g_dtheta": 0.5 * math.sin(0.5 * t),
    }


def run_steps(plant: Plant, t0: float, n: int, h: float = 0.02) -> np.ndarray:
    """n steps from t0 with inputs_at(t_k) held over each step; outputs after every step."""
    rows = []
    for k in range(n):
        t = t0 + k * h
        plant.set(**inputs_at(t))
        plant.step(t, h)
        rows.append(plant.get(*OUTPUTS))
    return np.array(rows)


def model_equations(x: np.ndarray, u: dict[str, float], p: PlantParameters = P) -> np.ndarray:
    """Independent numpy statement of the plant equations: (a[5], F[5]) for state x."""
    pos, vel = x[:5], x[5:]
    lo, hi = -p.c_d * p.M * p.g, p.c_a * p.M * p.g
    resistance = p.f0 + p.f1 * vel + p.f2 * vel**2
    rolling = u["f_roll"] * p.M * p.g

    def ov(b: float) -> float:
        if b <= p.B_st:
            return 0.0
        if b >= p.B_go:
            return p.v_max
        return p.ov_slope * (b - p.B_st)

    raw = np.empty(5)
    raw[0] = p.M * (u["a1_cmd"] - u["g_dtheta"]) + resistance[0] + rolling
    for i in (1, 2, 4):
        b = pos[i - 1] - pos[i] - p.car_length
        raw[i] = p.k_b * (ov(b) - vel[i]) + p.k_p * (vel[i - 1] - vel[i])
    raw[3] = u["u4"]
    force = np.clip(raw, lo, hi)
    accel = (-resistance - rolling) / p.M + u["g_dtheta"] + force / p.M
    return np.concatenate([accel, force])


# ------------------------------------------------------------------------------------------
# 1. Validation and the variable contract
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_validate_fmu_finds_no_problems(fmus: dict[int, Path], version: int) -> None:
    assert validate_fmu(str(fmus[version])) == []
    cli = subprocess.run(
        [sys.executable, "-m", "fmpy", "validate", str(fmus[version])],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert cli.returncode == 0, cli.stdout + cli.stderr
    assert "No problems found" in cli.stdout


@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_layout(fmus: dict[int, Path], version: int) -> None:
    import fmpy

    names = set(zipfile.ZipFile(fmus[version]).namelist())
    platform_dir = fmpy.platform if version == 2 else fmpy.platform_tuple
    assert f"binaries/{platform_dir}/CCCPlant{fmpy.sharedLibraryExtension}" in names
    assert "modelDescription.xml" in names
    wrapper = f"fmi{version}Functions"
    headers = {
        2: ["fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"],
        3: ["fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"],
    }[version]
    for name in ["model.c", "model.h", f"{wrapper}.c", "CCCPlant_token.h", *headers]:
        assert f"sources/{name}" in names
    assert ("sources/buildDescription.xml" in names) == (version == 3)
    md = read_model_description(str(fmus[version]))
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert sorted(sources) == sorted(["model.c", f"{wrapper}.c"])
    with zipfile.ZipFile(fmus[version]) as zf:
        header = zf.read("sources/CCCPlant_token.h").decode()
    assert md.guid == instantiation_token()
    assert f'"{md.guid}"' in header


@pytest.mark.parametrize("version", VERSIONS)
def test_variables_follow_the_contract(fmus: dict[int, Path], version: int) -> None:
    md = read_model_description(str(fmus[version]))
    by_causality: dict[str, list[Any]] = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v)
    fields = [f.name for f in dataclasses.fields(PlantParameters)]
    params = by_causality["parameter"]
    assert [v.name for v in params] == fields
    for v in params:
        assert v.variability == "fixed" and v.initial == "exact"
        assert float(v.start) == getattr(P, v.name), v.name
    assert [v.name for v in by_causality["input"]] == list(INPUTS)
    assert all(v.variability == "continuous" for v in by_causality["input"])
    assert [v.name for v in by_causality["output"]] == list(OUTPUTS)
    assert set(by_causality) <= {"parameter", "input", "output", "local", "independent"}
    if version == 3:
        assert [v.name for v in by_causality["independent"]] == ["time"]

    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    expected_base = {
        "kg": {"kg": 1},
        "m": {"m": 1},
        "s": {"s": 1},
        "m/s": {"m": 1, "s": -1},
        "m/s2": {"m": 1, "s": -2},
        "N": {"kg": 1, "m": 1, "s": -2},
        "N.s/m": {"kg": 1, "s": -1},
        "N.s2/m2": {"kg": 1, "m": -1},
        "1/s": {"s": -1},
        "1": {},
    }
    for name, exponents in expected_base.items():
        base = units[name]
        got = {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
        assert {k: v for k, v in got.items() if v} == exponents, name
    unit_of = {v.name: v.unit for v in md.modelVariables}
    expected_units = {
        "M": "kg", "g": "m/s2", "k_b": "N.s/m", "k_p": "N.s/m", "f0": "N", "f1": "N.s/m",
        "f2": "N.s2/m2", "v_max": "m/s", "c_a": "1", "c_d": "1", "B_st": "m", "B_go": "m",
        "car_length": "m", "ov_slope": "1/s", "internal_step": "s",
        "u4": "N", "a1_cmd": "m/s2", "f_roll": "1", "g_dtheta": "m/s2", "headway": "m",
    }  # fmt: skip
    for i in range(1, 6):
        expected_units.update(
            {f"p0_{i}": "m", f"v0_{i}": "m/s", f"p{i}": "m", f"v{i}": "m/s"}
            | {f"a{i}": "m/s2", f"F{i}": "N"}
        )
    for name, unit in expected_units.items():
        assert unit_of[name] == unit, name

    # The C start values equal the XML start values (read back from a fresh instance).
    plant = Plant(fmus[version], version)
    names = [v.name for v in md.modelVariables if v.start is not None]
    for name, value in zip(names, plant.get(*names), strict=True):
        xml = next(v for v in md.modelVariables if v.name == name)
        assert value == float(xml.start), name
    plant.fmu.freeInstance()


@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_token_is_refused(fmus: dict[int, Path], version: int, tmp_path: Path) -> None:
    unzip = Path(shutil.copytree(_unzip(fmus[version]), tmp_path / "fmu"))
    md_file = unzip / "modelDescription.xml"
    token = instantiation_token()
    md_file.write_text(md_file.read_text().replace(token, "{00000000-0000-0000-0000-0000000000ff}"))
    md = read_model_description(str(unzip))
    messages: list[str] = []
    if version == 2:
        fmu: Any = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier="CCCPlant")
        callbacks = _fmi2_callbacks(lambda status, category, message: messages.append(message))
        with pytest.raises(Exception, match="instantiate"):
            fmu.instantiate(callbacks=callbacks)
        assert any("does not match" in m for m in messages)
    else:
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier="CCCPlant")
        with pytest.raises(Exception, match="instantiate"):
            fmu.instantiate(logMessage=lambda env, status, cat, msg: messages.append(msg.decode()))
        assert any("does not match" in m for m in messages)
    fmu.freeLibrary()


# ------------------------------------------------------------------------------------------
# 2. The packed sources compile stand-alone (fmpy's CMake tooling and plain cc -Werror)
# ------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _cmake_on_path() -> Iterator[None]:
    """fmpy's build_platform_binary runs ``cmake``: the venv's (from PyPI) must be on PATH."""
    old = os.environ.get("PATH", "")
    os.environ["PATH"] = os.path.dirname(sys.executable) + os.pathsep + old
    try:
        yield
    finally:
        os.environ["PATH"] = old


@pytest.mark.parametrize("version", VERSIONS)
def test_recompiled_from_packed_sources_gives_same_outputs(
    fmus: dict[int, Path], version: int, tmp_path: Path
) -> None:
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    unzip = tmp_path / "unzipped"
    extract(str(fmus[version]), unzipdir=str(unzip))
    shutil.rmtree(unzip / "binaries")
    with _cmake_on_path():
        assert shutil.which("cmake"), "cmake not found (it comes from PyPI: pip install cmake)"
        build_platform_binary(unzip, build_dir=None)
    recompiled = tmp_path / "recompiled.fmu"
    create_zip_archive(str(recompiled), str(unzip))
    assert validate_fmu(str(recompiled)) == []

    signals = _constant_input(u4=800.0, a1_cmd=0.2, f_roll=0.02, g_dtheta=-0.1)
    kwargs: dict[str, Any] = {"stop_time": 10.0, "output_interval": 0.02, "input": signals}
    original = simulate_fmu(str(fmus[version]), **kwargs)
    again = simulate_fmu(str(recompiled), **kwargs)
    for name in OUTPUTS:
        np.testing.assert_allclose(again[name], original[name], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("version", VERSIONS)
def test_packed_sources_are_warning_free_c99(
    fmus: dict[int, Path], version: int, tmp_path: Path
) -> None:
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc.split()[0]) is None:
        pytest.skip("no C compiler")
    extract(str(fmus[version]), unzipdir=str(tmp_path))
    sources = tmp_path / "sources"
    command = [
        *cc.split(), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2",
        "-shared", "-fPIC", "-I.", "model.c", f"fmi{version}Functions.c",
        "-o", str(tmp_path / "check.so"), "-lm",
    ]  # fmt: skip
    result = subprocess.run(command, cwd=sources, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


# ------------------------------------------------------------------------------------------
# 3. Equations, model exchange vs co-simulation, declared dependencies
# ------------------------------------------------------------------------------------------


def _constant_input(**values: float) -> np.ndarray:
    dtype = [("time", np.float64)] + [(name, np.float64) for name in values]
    return np.array([(0.0, *values.values())], dtype=dtype)


@pytest.mark.parametrize("version", VERSIONS)
def test_equations_match_independent_statement(fmus: dict[int, Path], version: int) -> None:
    """Accelerations and forces at random states and inputs equal a numpy statement."""
    rng = np.random.default_rng(2024)
    plant = Plant(fmus[version], version, kind="me")
    plant.initialize()
    for _ in range(200):
        gaps = rng.uniform(5.0, 130.0, size=4)
        pos = 500.0 - np.concatenate([[0.0], np.cumsum(gaps)])
        vel = rng.uniform(0.0, 40.0, size=5)
        x = np.concatenate([pos, vel])
        u = {
            "u4": float(rng.uniform(-8000.0, 8000.0)),
            "a1_cmd": float(rng.uniform(-4.0, 4.0)),
            "f_roll": float(rng.uniform(0.0, 0.05)),
            "g_dtheta": float(rng.uniform(-3.0, 3.0)),
        }
        plant.set_states(list(x))
        plant.set(**u)
        expected = model_equations(x, u)
        got = np.array(plant.get(*(f"a{i}" for i in range(1, 6)), *(f"F{i}" for i in range(1, 6))))
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
        dx = plant.derivatives()
        np.testing.assert_array_equal(dx[:5], vel)
        np.testing.assert_array_equal(dx[5:], got[:5])
        assert plant.get("headway")[0] == pos[2] - pos[3] - P.car_length
    plant.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_model_exchange_agrees_with_cosimulation(fmus: dict[int, Path], version: int) -> None:
    """20 s with fixed inputs: CVode on the ME interface vs the FMU's own RK4 (CS).

    Tolerance 1e-7 m on positions (up to ~600 m) and 1e-8 m/s on velocities. Both runs
    approximate the same ODE: the CS error is RK4's truncation at h = 1 ms (O(h^4), ~1e-12
    here), the ME error is CVode's at rtol = 1e-12 (measured differences ~3e-10 m and
    ~2e-10 m/s, so the bound has a margin of ~50x against solver noise). A modelling
    difference between the two interfaces (an input not applied in one of them, a different
    OV law, saturation or resistance) moves the cars by millimetres to metres in 20 s.
    """
    signals = _constant_input(u4=500.0, a1_cmd=0.15, f_roll=0.02, g_dtheta=0.3)
    cs = simulate_fmu(
        str(fmus[version]),
        fmi_type="CoSimulation",
        stop_time=20.0,
        output_interval=0.02,
        input=signals,
    )
    me = simulate_fmu(
        str(fmus[version]),
        fmi_type="ModelExchange",
        stop_time=20.0,
        output_interval=0.02,
        relative_tolerance=1e-12,
        input=signals,
    )
    np.testing.assert_allclose(me["time"], cs["time"], atol=1e-9)
    for i in range(1, 6):
        np.testing.assert_allclose(me[f"p{i}"], cs[f"p{i}"], rtol=0, atol=1e-7)
        np.testing.assert_allclose(me[f"v{i}"], cs[f"v{i}"], rtol=0, atol=1e-8)
    # The run exercises the model: car 4 closes in on car 3 (OV law of car 5 reacts).
    assert 25.0 < cs["headway"].min() < cs["headway"][0] - 20.0
    assert cs["F5"].max() > 400.0


def _declared_dependencies(md: Any) -> dict[str, set[str]]:
    out = {}
    for unknown in [*md.outputs, *md.derivatives]:
        deps = unknown.dependencies
        assert deps is not None, unknown.variable.name
        out[unknown.variable.name] = {d.name for d in deps}
    return out


@pytest.mark.parametrize("version", VERSIONS)
def test_declared_dependencies_match_the_equations(fmus: dict[int, Path], version: int) -> None:
    """Perturb every known (input, state) and see which outputs / derivatives move."""
    plant = Plant(fmus[version], version, kind="me")
    plant.initialize()
    md = read_model_description(str(fmus[version]))
    declared = _declared_dependencies(md)
    state_of = {v.name: v.derivative.name for v in md.modelVariables if v.derivative}
    assert [state_of[u.variable.name] for u in md.derivatives] == STATES
    unknowns = sorted(declared)
    knowns = [*INPUTS, *STATES]
    nominal = {
        "x": [300.0, 240.0, 190.0, 150.0, 80.0, 21.0, 20.5, 20.0, 19.8, 19.6],
        "u": {"u4": 400.0, "a1_cmd": 0.3, "f_roll": 0.02, "g_dtheta": 0.2},
    }
    saturated = {
        "x": [300.0, 290.0, 280.0, 100.0, 0.0, 35.0, 5.0, 30.0, 18.0, 2.0],
        "u": {"u4": 1e5, "a1_cmd": 10.0, "f_roll": 0.02, "g_dtheta": 0.2},
    }
    found: dict[str, set[str]] = {name: set() for name in unknowns}
    for point in (nominal, saturated):
        x0, u0 = list(point["x"]), dict(point["u"])

        def evaluate(x: list[float], u: dict[str, float]) -> dict[str, float]:
            plant.set_states(x)
            plant.set(**u)
            values = dict(zip(unknowns, plant.get(*unknowns), strict=True))
            return values

        base = evaluate(x0, u0)
        for known in knowns:
            x, u = list(x0), dict(u0)
            if known in u:
                u[known] += 1e-3 * max(1.0, abs(u[known]))
            else:
                j = STATES.index(known)
                x[j] += 1e-3 * max(1.0, abs(x[j]))
            moved = evaluate(x, u)
            for name in unknowns:
                if moved[name] != base[name]:
                    found[name].add(known)
        for name in unknowns:
            assert found[name] <= declared[name], (name, found[name] - declared[name])
    assert found == declared
    plant.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_initial_unknowns_depend_only_on_declared_parameters(
    fmus: dict[int, Path], version: int
) -> None:
    md = read_model_description(str(fmus[version]))
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(declared) == set(OUTPUTS) | {v.name for v in md.modelVariables if v.derivative}
    plant = Plant(fmus[version], version)
    if version == 2:
        plant.fmu.setupExperiment(startTime=0.0)
        plant.fmu.enterInitializationMode()
    else:
        plant.fmu.enterInitializationMode(startTime=0.0)
    knowns = [f.name for f in dataclasses.fields(PlantParameters)] + list(INPUTS)
    names = sorted(declared)
    for setting in ({}, {"a1_cmd": 10.0, "u4": 1e5, "v0_1": 40.0, "v0_3": 40.0, "p0_5": -200.0}):
        plant.set(**{k: getattr(P, k) if hasattr(P, k) else 0.0 for k in setting} | setting)
        base = dict(zip(names, plant.get(*names), strict=True))
        for known in knowns:
            (value,) = plant.get(known)
            plant.set(**{known: value + 1e-3 * max(1.0, abs(value))})
            moved = dict(zip(names, plant.get(*names), strict=True))
            plant.set(**{known: value})
            for name in names:
                if moved[name] != base[name]:
                    assert known in declared[name], (name, known)
    plant.fmu.exitInitializationMode()
    plant.free()


# ------------------------------------------------------------------------------------------
# 4. Communication points and drift-free time
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_communication_point_is_refused_and_time_does_not_drift(
    fmus: dict[int, Path], version: int
) -> None:
    plant = Plant(fmus[version], version)
    plant.initialize()
    h = 0.02
    assert plant.step(0.0, h) == h
    before = plant.get(*OUTPUTS)
    with pytest.raises(FMICallException):
        plant.step(0.5, h)
    message = plant.errors()
    assert "0.5" in message and "0.02" in message, message
    assert plant.get(*OUTPUTS) == before  # nothing moved
    # The correct continuation still works, and 5000 steps of 0.02 s land exactly on 100 s.
    time = 0.0
    for k in range(1, 5000):
        time = plant.step(k * h, h)
    assert time == 5000 * h == 100.0  # accumulation would give 99.9999999999986
    assert plant.step(5000 * h, h) == 5001 * h
    # A changed step size re-anchors the time grid: 10 steps of 0.05 from 100.02.
    t_anchor = 5001 * h
    for k in range(10):
        time = plant.step(t_anchor + k * 0.05, 0.05)
    assert time == t_anchor + 10 * 0.05
    with pytest.raises(FMICallException):
        plant.step(time + 1e-6, h)
    plant.step(time + 1e-12, h)  # within the tolerance 1e-9*max(1,|t|)
    plant.free()


# ------------------------------------------------------------------------------------------
# 5. Reset, FMU state, serialization
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_reset_gives_bit_identical_rerun(fmus: dict[int, Path], version: int) -> None:
    plant = Plant(fmus[version], version)
    plant.initialize(M=1800.0)
    first = run_steps(plant, 0.0, 300)
    plant.fmu.reset()
    assert plant.get("M", "u4", "f_roll", "p1") == [P.M, 0.0, 0.015, P.p0_1]
    plant.initialize(M=1800.0)
    second = run_steps(plant, 0.0, 300)
    np.testing.assert_array_equal(first, second)
    plant.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_state_get_set_and_serialize(fmus: dict[int, Path], version: int) -> None:
    plant = Plant(fmus[version], version)
    plant.initialize()
    run_steps(plant, 0.0, 500)  # to t = 10
    state = plant.fmu.getFMUState()
    reference = run_steps(plant, 10.0, 500)  # to t = 20
    plant.fmu.setFMUState(state)
    np.testing.assert_array_equal(run_steps(plant, 10.0, 500), reference)

    if version == 2:
        blob = plant.fmu.serializeFMUstate(state)
        restored = plant.fmu.deSerializeFMUstate(blob)
    else:
        blob = plant.fmu.serializeFMUState(state)
        restored = plant.fmu.deserializeFMUState(blob)
    plant.fmu.setFMUState(restored)
    np.testing.assert_array_equal(run_steps(plant, 10.0, 500), reference)

    # A fresh instance continues from the serialized state exactly.
    other = Plant(fmus[version], version)
    fresh = (
        other.fmu.deSerializeFMUstate(blob) if version == 2 else other.fmu.deserializeFMUState(blob)
    )
    other.fmu.setFMUState(fresh)
    np.testing.assert_array_equal(run_steps(other, 10.0, 500), reference)

    # Corrupt or truncated bytes are refused with an error, not a crash.
    deserialize = other.fmu.deSerializeFMUstate if version == 2 else other.fmu.deserializeFMUState
    with pytest.raises(FMICallException):
        deserialize(b"X" + blob[1:])
    with pytest.raises(FMICallException):
        deserialize(blob[:-8])
    plant.fmu.freeFMUState(state)
    plant.fmu.freeFMUState(restored)
    other.fmu.freeFMUState(fresh)
    plant.free()
    other.free()


# ------------------------------------------------------------------------------------------
# 6. Saturation, direct feedthrough, parameters
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_saturation_and_exact_lead_command(fmus: dict[int, Path], version: int) -> None:
    plant = Plant(fmus[version], version)
    plant.initialize()
    plant.set(u4=1e9)
    assert plant.get("F4") == [U_MAX]
    plant.set(u4=-1e9)
    assert plant.get("F4") == [U_MIN]
    plant.set(u4=1234.5)
    assert plant.get("F4") == [1234.5]
    # A feasible lead command is realized exactly, also with grade and rolling resistance.
    for a1_cmd, g_dtheta, f_roll in [(0.5, 0.0, 0.015), (-2.5, -1.3, 0.035), (2.0, -0.5, 0.0)]:
        plant.set(a1_cmd=a1_cmd, g_dtheta=g_dtheta, f_roll=f_roll)
        assert plant.get("a1") == [a1_cmd]
        assert U_MIN < plant.get("F1")[0] < U_MAX
    # ... and integrated: v1 = 18 + 0.5 t.
    plant.set(a1_cmd=0.5, g_dtheta=0.0, f_roll=0.015)
    for k in range(200):
        plant.step(k * 0.02, 0.02)
    (v1,) = plant.get("v1")
    assert abs(v1 - (18.0 + 0.5 * 4.0)) < 1e-10
    # An impossible command is physically saturated: a1 < a1_cmd, F1 at the bound.
    plant.set(a1_cmd=10.0)
    a1, f1 = plant.get("a1", "F1")
    assert f1 == U_MAX
    expected = model_equations(
        np.array(plant.get(*STATES)), dict(zip(INPUTS, plant.get(*INPUTS), strict=True))
    )[0]
    assert a1 == pytest.approx(expected, rel=1e-14) and a1 < 10.0
    plant.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_outputs_after_initialization_and_direct_feedthrough(
    fmus: dict[int, Path], version: int
) -> None:
    plant = Plant(fmus[version], version)
    plant.initialize(p0_5=-10.0, v0_4=20.0, u4=600.0)
    x = np.array(plant.get(*STATES))
    np.testing.assert_array_equal(x, [240, 180, 120, 60, -10, 18, 18, 18, 20, 18])
    u = dict(zip(INPUTS, plant.get(*INPUTS), strict=True))
    np.testing.assert_allclose(
        plant.get(*(f"a{i}" for i in range(1, 6)), *(f"F{i}" for i in range(1, 6))),
        model_equations(x, u),
        rtol=1e-13,
    )
    plant.step(0.0, 0.02)
    # Inputs set after a step show in a_i, F_i at once (no step needed) ...
    a4_before, p4_before = plant.get("a4", "p4")
    plant.set(u4=-3000.0, g_dtheta=0.7)
    a4, f4, p4 = plant.get("a4", "F4", "p4")
    assert f4 == -3000.0 and p4 == p4_before and a4 != a4_before
    x = np.array(plant.get(*STATES))
    u = dict(zip(INPUTS, plant.get(*INPUTS), strict=True))
    assert a4 == pytest.approx(model_equations(x, u)[3], rel=1e-13)
    # ... while fixed parameters cannot change after initialization.
    with pytest.raises(FMICallException):
        plant.set(M=2000.0)
    assert "fixed" in plant.errors()
    plant.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_parameters_take_effect(fmus: dict[int, Path], version: int) -> None:
    plant = Plant(fmus[version], version)
    plant.initialize(M=2000.0, c_a=0.25, internal_step=0.005)
    plant.set(u4=1e9)
    assert plant.get("F4") == [0.25 * 2000.0 * P.g]
    plant.free()


# ------------------------------------------------------------------------------------------
# 9. Bad values: errors, never crashes
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_non_finite_values_are_errors(fmus: dict[int, Path], version: int) -> None:
    plant = Plant(fmus[version], version)
    with pytest.raises(FMICallException):
        plant.set(M=float("nan"))
    with pytest.raises(FMICallException):
        plant.set(internal_step=0.0)
    plant.initialize()
    plant.step(0.0, 0.02)
    for name in INPUTS:
        for bad in (float("nan"), float("inf"), -float("inf")):
            before = plant.get(name)
            with pytest.raises(FMICallException):
                plant.set(**{name: bad})
            assert plant.get(name) == before
    assert "Non-finite" in plant.errors()
    # A finite but absurd input makes the state overflow: the step is discarded, state kept.
    state = plant.get(*STATES)
    plant.set(g_dtheta=1e308)
    with pytest.raises(FMICallException) as info:
        plant.step(0.02, 0.02)
    assert info.value.status == 2  # Discard
    assert any(s == 2 and "became non-finite" in m for s, _, m in plant.messages)
    assert plant.get(*STATES) == state
    plant.set(g_dtheta=0.0)
    assert plant.step(0.02, 0.02) == pytest.approx(0.04)
    # Non-finite or non-positive step sizes are refused too.
    for h in (float("nan"), 0.0, -0.02):
        with pytest.raises(FMICallException):
            plant.step(0.04, h)
    plant.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_model_exchange_refuses_non_finite_states(fmus: dict[int, Path], version: int) -> None:
    plant = Plant(fmus[version], version, kind="me")
    plant.initialize()
    x = plant.get(*STATES)
    bad = list(x)
    bad[7] = float("nan")
    with pytest.raises(FMICallException):
        plant.set_states(bad)
    assert plant.get(*STATES) == x
    plant.set_states(x)
    plant.set(a1_cmd=0.1)
    assert plant.derivatives()[5] == 0.1
    # A co-simulation call on a model-exchange instance is an error (raw call: fmpy's
    # model-exchange classes do not bind fmi*DoStep).
    dll, c = plant.fmu.dll, ctypes.c_void_p(plant.fmu.component)
    if version == 2:
        status = dll.fmi2DoStep(c, ctypes.c_double(0.0), ctypes.c_double(0.02), 1)
    else:
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        status = dll.fmi3DoStep(
            c, ctypes.c_double(0.0), ctypes.c_double(0.02), ctypes.c_bool(True),
            *(ctypes.byref(f) for f in flags), ctypes.byref(last),
        )  # fmt: skip
    assert status == 3  # Error
    assert "only available for Co-Simulation" in plant.errors()
    plant.free()


def test_unused_types_and_unknown_references_are_errors(fmus: dict[int, Path]) -> None:
    plant = Plant(fmus[2], 2)
    with pytest.raises(FMICallException):
        plant.fmu.getReal([9999])
    with pytest.raises(FMICallException):
        plant.fmu.setReal([plant.vr["p1"]], [1.0])  # outputs are not settable
    assert plant.fmu.getInteger([]) == []
    plant.fmu.freeInstance()
