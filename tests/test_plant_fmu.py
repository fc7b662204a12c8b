"""The plant FMUs (CCCPlant, ACCPlant) as real FMUs: FMI 2.0 and 3.0, co-simulation and model
exchange.

Every test drives the built binaries through fmpy (validation, simulation, the raw FMI calls).
The tests here hold for every model (parametrized by tests/plant_cases.py); the CCC-specific
ones are at the end, the ACC-specific ones in test_acc_plant.py. The FMUs run by default with
their true parameters (PlantParameters, AccPlantParameters).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import shutil
import subprocess
import sys
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu
from plant_cases import (
    CASES,
    CCC,
    VERSIONS,
    Plant,
    PlantCase,
    fmi2_callbacks,
    remove_unzipped,
    run_steps,
    unzip,
)

from lbsc_fmi.plant.build import build_fmus, instantiation_token
from lbsc_fmi.problems.ccc.plant import INPUTS, PlantParameters

P = PlantParameters()
U_MAX = P.c_a * P.M * P.g
U_MIN = -P.c_d * P.M * P.g
STATES = list(CCC.states)

each_case = pytest.mark.parametrize("case", CASES, ids=str)
each_version = pytest.mark.parametrize("version", VERSIONS)


@pytest.fixture(scope="module")
def built() -> Iterator[dict[tuple[str, int], Path]]:
    paths = build_fmus()
    yield paths
    remove_unzipped()


@pytest.fixture
def fmu(built: dict[tuple[str, int], Path], case: PlantCase, version: int) -> Path:
    return built[case.model, version]


@pytest.fixture
def fmus(built: dict[tuple[str, int], Path]) -> dict[int, Path]:
    """The CCCPlant FMUs by version (the CCC-specific tests)."""
    return {version: built["CCCPlant", version] for version in VERSIONS}


# ------------------------------------------------------------------------------------------
# 1. Validation and the variable contract
# ------------------------------------------------------------------------------------------


@each_case
@each_version
def test_validate_fmu_finds_no_problems(fmu: Path) -> None:
    assert validate_fmu(str(fmu)) == []
    cli = subprocess.run(
        [sys.executable, "-m", "fmpy", "validate", str(fmu)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert cli.returncode == 0, cli.stdout + cli.stderr
    assert "No problems found" in cli.stdout


@each_case
@each_version
def test_fmu_layout(fmu: Path, case: PlantCase, version: int) -> None:
    import fmpy

    names = set(zipfile.ZipFile(fmu).namelist())
    platform_dir = fmpy.platform if version == 2 else fmpy.platform_tuple
    assert f"binaries/{platform_dir}/{case.model}{fmpy.sharedLibraryExtension}" in names
    assert "modelDescription.xml" in names
    wrapper = f"fmi{version}Functions"
    headers = {
        2: ["fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"],
        3: ["fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"],
    }[version]
    token_header = f"{case.model}_token.h"
    packed = ["model.c", "model.h", "fmu_core.c", "fmu_core.h", f"{wrapper}.c", token_header]
    for name in [*packed, *headers]:
        assert f"sources/{name}" in names
    assert ("sources/buildDescription.xml" in names) == (version == 3)
    md = read_model_description(str(fmu))
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == case.model
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert sorted(sources) == sorted(["model.c", "fmu_core.c", f"{wrapper}.c"])
    with zipfile.ZipFile(fmu) as zf:
        header = zf.read(f"sources/{token_header}").decode()
    assert md.guid == instantiation_token(case.model)
    assert f'"{md.guid}"' in header


@each_case
@each_version
def test_variables_follow_the_contract(fmu: Path, case: PlantCase, version: int) -> None:
    md = read_model_description(str(fmu))
    by_causality: dict[str, list[Any]] = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v)
    params = by_causality["parameter"]
    assert [v.name for v in params] == case.parameter_names
    for v in params:
        assert v.variability == "fixed" and v.initial == "exact"
        assert float(v.start) == getattr(case.parameters, v.name), v.name
    assert [v.name for v in by_causality["input"]] == list(case.inputs)
    assert all(v.variability == "continuous" for v in by_causality["input"])
    assert [v.name for v in by_causality["output"]] == list(case.outputs)
    assert [v.name for v in by_causality["local"]] == list(case.derivatives)
    state_of = {v.name: v.derivative.name for v in md.modelVariables if v.derivative}
    assert [state_of[u.variable.name] for u in md.derivatives] == list(case.states)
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
    for name, base in units.items():
        got = {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
        assert {k: v for k, v in got.items() if v} == expected_base[name], name
    unit_of = {v.name: v.unit for v in md.modelVariables}
    for name, unit in case.units.items():
        assert unit_of[name] == unit, name
    assert all(unit_of[n] for n in [*case.parameter_names, *case.inputs, *case.outputs])

    # The C start values equal the XML start values (read back from a fresh instance).
    plant = Plant(fmu, version)
    names = [v.name for v in md.modelVariables if v.start is not None]
    for name, value in zip(names, plant.get(*names), strict=True):
        xml = next(v for v in md.modelVariables if v.name == name)
        assert value == float(xml.start), name
    plant.fmu.freeInstance()


@each_case
@each_version
def test_wrong_token_is_refused(fmu: Path, case: PlantCase, version: int, tmp_path: Path) -> None:
    unzipped = Path(shutil.copytree(unzip(fmu), tmp_path / "fmu"))
    md_file = unzipped / "modelDescription.xml"
    token = instantiation_token(case.model)
    md_file.write_text(md_file.read_text().replace(token, "{00000000-0000-0000-0000-0000000000ff}"))
    md = read_model_description(str(unzipped))
    messages: list[str] = []
    kwargs = {"guid": md.guid, "unzipDirectory": str(unzipped), "modelIdentifier": case.model}
    if version == 2:
        fmu2: Any = FMU2Slave(**kwargs)
        callbacks = fmi2_callbacks(lambda status, category, message: messages.append(message))
        with pytest.raises(Exception, match="instantiate"):
            fmu2.instantiate(callbacks=callbacks)
        fmu2.freeLibrary()
    else:
        fmu3 = FMU3Slave(**kwargs)
        with pytest.raises(Exception, match="instantiate"):
            fmu3.instantiate(logMessage=lambda env, status, cat, msg: messages.append(msg.decode()))
        fmu3.freeLibrary()
    assert any("does not match" in m and token in m for m in messages), messages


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


def _constant_input(**values: float) -> np.ndarray:
    dtype = [("time", np.float64)] + [(name, np.float64) for name in values]
    return np.array([(0.0, *values.values())], dtype=dtype)


@each_case
@each_version
def test_recompiled_from_packed_sources_gives_same_outputs(
    fmu: Path, case: PlantCase, tmp_path: Path
) -> None:
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    unzipped = tmp_path / "unzipped"
    extract(str(fmu), unzipdir=str(unzipped))
    shutil.rmtree(unzipped / "binaries")
    with _cmake_on_path():
        assert shutil.which("cmake"), "cmake not found (it comes from PyPI: pip install cmake)"
        build_platform_binary(unzipped, build_dir=None)
    recompiled = tmp_path / "recompiled.fmu"
    create_zip_archive(str(recompiled), str(unzipped))
    assert validate_fmu(str(recompiled)) == []

    signals = _constant_input(**case.constant_inputs)
    kwargs: dict[str, Any] = {"stop_time": 10.0, "output_interval": 0.02, "input": signals}
    original = simulate_fmu(str(fmu), **kwargs)
    again = simulate_fmu(str(recompiled), **kwargs)
    for name in case.outputs:
        np.testing.assert_allclose(again[name], original[name], rtol=1e-12, atol=1e-9)


@each_case
@each_version
def test_packed_sources_are_warning_free_c99(fmu: Path, version: int, tmp_path: Path) -> None:
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc.split()[0]) is None:
        pytest.skip("no C compiler")
    extract(str(fmu), unzipdir=str(tmp_path))
    sources = tmp_path / "sources"
    command = [
        *cc.split(), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2",
        "-shared", "-fPIC", "-I.", "model.c", "fmu_core.c", f"fmi{version}Functions.c",
        "-o", str(tmp_path / "check.so"), "-lm",
    ]  # fmt: skip
    result = subprocess.run(command, cwd=sources, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


def _packed_source_files(unzipped: Path, version: int) -> list[str]:
    """The C files to compile, as the FMU itself lists them: ``<SourceFiles>`` of the model
    description (FMI 2.0), ``sources/buildDescription.xml`` (FMI 3.0)."""
    if version == 2:
        md = ElementTree.parse(unzipped / "modelDescription.xml")
        return [e.attrib["name"] for e in md.iterfind("CoSimulation/SourceFiles/File")]
    build = ElementTree.parse(unzipped / "sources" / "buildDescription.xml")
    return [e.attrib["name"] for e in build.iter("SourceFile")]


def _global_fmi_functions(files: list[Path], version: int, dynamic: bool = False) -> set[str]:
    """The defined global functions named ``[prefix]fmiN...`` in objects (``nm -g``) or the
    dynamic symbol table of a shared library (``nm -D``)."""
    flag = "-D" if dynamic else "-g"
    listing = subprocess.run(
        ["nm", flag, "--defined-only", *map(str, files)], capture_output=True, text=True,
        check=True,
    ).stdout  # fmt: skip
    name = re.compile(rf"\w*fmi{version}[A-Z]\w*")
    return {
        parts[2]
        for parts in (line.split() for line in listing.splitlines())
        if len(parts) == 3 and parts[1] == "T" and name.fullmatch(parts[2])
    }


@each_case
@each_version
def test_packed_sources_honour_the_function_prefix(
    fmu: Path, case: PlantCase, version: int, tmp_path: Path
) -> None:
    """The official headers' FMIN_FUNCTION_PREFIX: a static-linking build of the packed sources
    with ``-DFMIN_FUNCTION_PREFIX=MyModel_`` defines only ``MyModel_fmiN...`` functions, one
    for each standard name the unprefixed build (and the shipped binary) exports."""
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc.split()[0]) is None or shutil.which("nm") is None:
        pytest.skip("no C compiler or nm")
    unzipped = tmp_path / "unzipped"
    extract(str(fmu), unzipdir=str(unzipped))
    sources = unzipped / "sources"
    files = _packed_source_files(unzipped, version)
    assert files == ["model.c", "fmu_core.c", f"fmi{version}Functions.c"]
    symbols = {}
    for prefix in ("", "MyModel_"):
        out = tmp_path / (prefix or "bare")
        out.mkdir()
        define = [f"-DFMI{version}_FUNCTION_PREFIX={prefix}"] if prefix else []
        objects = []
        for name in files:
            objects.append(out / (Path(name).stem + ".o"))
            command = [
                *cc.split(), "-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall",
                "-Wextra", "-Wpedantic", "-Werror", "-I.", *define, "-c", name,
                "-o", str(objects[-1]),
            ]  # fmt: skip
            result = subprocess.run(
                command, cwd=sources, capture_output=True, text=True, check=False
            )
            assert result.returncode == 0, result.stderr
        symbols[prefix] = _global_fmi_functions(objects, version)
    bare, prefixed = symbols[""], symbols["MyModel_"]
    assert {f"fmi{version}DoStep", f"fmi{version}GetDirectionalDerivative"} <= bare
    assert all(name.startswith(f"fmi{version}") for name in bare)
    assert f"MyModel_fmi{version}DoStep" in prefixed
    assert prefixed == {"MyModel_" + name for name in bare}  # no bare fmiN name left
    shipped = next((unzipped / "binaries").glob(f"*/{case.model}.*"))
    assert _global_fmi_functions([shipped], version, dynamic=True) == bare


# ------------------------------------------------------------------------------------------
# 3. Model exchange vs co-simulation, declared dependencies
# ------------------------------------------------------------------------------------------


@each_case
@each_version
def test_model_exchange_agrees_with_cosimulation(fmu: Path, case: PlantCase) -> None:
    """20 s with fixed inputs: CVode on the ME interface vs the FMU's own RK4 (CS).

    Tolerance 1e-7 m on positions (up to ~600 m) and 1e-8 m/s on velocities. Both runs
    approximate the same ODE: the CS error is RK4's truncation at h = 1 ms (O(h^4), ~1e-12
    here), the ME error is CVode's at rtol = 1e-12 (measured differences ~3e-10 m and
    ~2e-10 m/s, so the bound has a margin of ~50x against solver noise). A modelling
    difference between the two interfaces (an input not applied in one of them, a different
    law, saturation or resistance) moves the cars by millimetres to metres in 20 s.
    """
    signals = _constant_input(**case.constant_inputs)
    kwargs: dict[str, Any] = {"stop_time": 20.0, "output_interval": 0.02, "input": signals}
    cs = simulate_fmu(str(fmu), fmi_type="CoSimulation", **kwargs)
    me = simulate_fmu(str(fmu), fmi_type="ModelExchange", relative_tolerance=1e-12, **kwargs)
    np.testing.assert_allclose(me["time"], cs["time"], atol=1e-9)
    md = read_model_description(str(fmu))
    unit_of = {v.name: v.unit for v in md.modelVariables}
    for name in case.states:
        atol = 1e-7 if unit_of[name] == "m" else 1e-8
        np.testing.assert_allclose(me[name], cs[name], rtol=0, atol=atol, err_msg=name)
    # The run exercises the model: the states move by metres.
    moved = [np.ptp(cs[name]) for name in case.states if unit_of[name] == "m"]
    assert min(moved) > 5.0


def _declared_dependencies(md: Any) -> dict[str, set[str]]:
    out = {}
    for unknown in [*md.outputs, *md.derivatives]:
        deps = unknown.dependencies
        assert deps is not None, unknown.variable.name
        out[unknown.variable.name] = {d.name for d in deps}
    return out


@each_case
@each_version
def test_declared_dependencies_match_the_equations(
    fmu: Path, case: PlantCase, version: int
) -> None:
    """Perturb every known (input, state) and see which outputs / derivatives move."""
    plant = Plant(fmu, version, kind="me")
    plant.initialize()
    md = read_model_description(str(fmu))
    declared = _declared_dependencies(md)
    unknowns = sorted(declared)
    knowns = [*case.inputs, *case.states]
    found: dict[str, set[str]] = {name: set() for name in unknowns}
    for point in case.points:

        def evaluate(x: list[float], u: dict[str, float]) -> dict[str, float]:
            plant.set_states(x)
            plant.set(**u)
            return dict(zip(unknowns, plant.get(*unknowns), strict=True))

        base = evaluate(list(point.x), point.u)
        for known in knowns:
            x, u = list(point.x), dict(point.u)
            if known in u:
                u[known] += 1e-3 * max(1.0, abs(u[known]))
            else:
                j = case.states.index(known)
                x[j] += 1e-3 * max(1.0, abs(x[j]))
            moved = evaluate(x, u)
            for name in unknowns:
                if moved[name] != base[name]:
                    found[name].add(known)
        for name in unknowns:
            assert found[name] <= declared[name], (name, found[name] - declared[name])
    assert found == declared
    plant.free()


@each_case
@each_version
def test_initial_unknowns_depend_only_on_declared_parameters(
    fmu: Path, case: PlantCase, version: int
) -> None:
    md = read_model_description(str(fmu))
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(declared) == set(case.outputs) | set(case.derivatives)
    plant = Plant(fmu, version)
    if version == 2:
        plant.fmu.setupExperiment(startTime=0.0)
        plant.fmu.enterInitializationMode()
    else:
        plant.fmu.enterInitializationMode(startTime=0.0)
    knowns = [*case.parameter_names, *case.inputs]
    names = sorted(declared)
    for setting in case.init_settings:
        plant.set(**setting)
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


@each_case
@each_version
def test_wrong_communication_point_is_refused_and_time_does_not_drift(
    fmu: Path, case: PlantCase, version: int
) -> None:
    plant = Plant(fmu, version)
    plant.initialize()
    h = 0.02
    assert plant.step(0.0, h) == h
    before = plant.get(*case.outputs)
    with pytest.raises(FMICallException):
        plant.step(0.5, h)
    message = plant.errors()
    assert "0.5" in message and "0.02" in message, message
    assert plant.get(*case.outputs) == before  # nothing moved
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


@each_case
@each_version
def test_reset_gives_bit_identical_rerun(fmu: Path, case: PlantCase, version: int) -> None:
    first_parameter = case.parameter_names[0]  # the mass, in both models
    heavier = {first_parameter: 1800.0}
    plant = Plant(fmu, version)
    plant.initialize(**heavier)
    first = run_steps(case, plant, 0.0, 300)
    plant.fmu.reset()
    # Back to the start values: parameters, inputs and the states taken from parameters.
    defaults = case.parameters.start_values()
    input_starts = [float(v.start) for v in plant.md.modelVariables if v.causality == "input"]
    assert plant.get(first_parameter, *case.inputs) == [defaults[first_parameter], *input_starts]
    assert plant.get(*case.states) == [defaults[name] for name in case.state_parameters]
    plant.initialize(**heavier)
    second = run_steps(case, plant, 0.0, 300)
    np.testing.assert_array_equal(first, second)
    plant.free()


@each_case
@each_version
def test_fmu_state_get_set_and_serialize(fmu: Path, case: PlantCase, version: int) -> None:
    plant = Plant(fmu, version)
    plant.initialize()
    run_steps(case, plant, 0.0, 500)  # to t = 10
    state = plant.fmu.getFMUState()
    reference = run_steps(case, plant, 10.0, 500)  # to t = 20
    plant.fmu.setFMUState(state)
    np.testing.assert_array_equal(run_steps(case, plant, 10.0, 500), reference)

    if version == 2:
        blob = plant.fmu.serializeFMUstate(state)
        restored = plant.fmu.deSerializeFMUstate(blob)
    else:
        blob = plant.fmu.serializeFMUState(state)
        restored = plant.fmu.deserializeFMUState(blob)
    plant.fmu.setFMUState(restored)
    np.testing.assert_array_equal(run_steps(case, plant, 10.0, 500), reference)

    # A fresh instance continues from the serialized state exactly.
    other = Plant(fmu, version)
    deserialize = other.fmu.deSerializeFMUstate if version == 2 else other.fmu.deserializeFMUState
    fresh = deserialize(blob)
    other.fmu.setFMUState(fresh)
    np.testing.assert_array_equal(run_steps(case, other, 10.0, 500), reference)

    # Corrupt or truncated bytes are refused with an error, not a crash.
    with pytest.raises(FMICallException):
        deserialize(b"X" + blob[1:])
    with pytest.raises(FMICallException):
        deserialize(blob[:-8])
    plant.fmu.freeFMUState(state)
    plant.fmu.freeFMUState(restored)
    other.fmu.freeFMUState(fresh)
    plant.free()
    other.free()


# Each byte XOR 0xFF, and each of its 8 single-bit flips.
_CORRUPTIONS = (0xFF, *(1 << bit for bit in range(8)))


def _with_crc(payload: bytes) -> bytes:
    """A serialized state with a valid trailer: the CRC-32 (zlib's) of the payload, LE."""
    return payload + zlib.crc32(payload).to_bytes(4, "little")


@each_case
@each_version
def test_every_corrupted_byte_of_a_serialized_state_is_refused(
    fmu: Path, case: PlantCase, version: int
) -> None:
    plant = Plant(fmu, version)
    plant.initialize()
    run_steps(case, plant, 0.0, 250)  # to t = 5
    if version == 2:
        serialize, deserialize = plant.fmu.serializeFMUstate, plant.fmu.deSerializeFMUstate
    else:
        serialize, deserialize = plant.fmu.serializeFMUState, plant.fmu.deserializeFMUState
    state = plant.fmu.getFMUState()
    blob = serialize(state)
    reference = run_steps(case, plant, 5.0, 250)
    # The trailer is the CRC-32 of everything before it (zlib.crc32 verifies a state).
    assert blob == _with_crc(blob[:-4])

    refused = 0
    for i in range(len(blob)):
        for mask in _CORRUPTIONS:
            corrupt = bytearray(blob)
            corrupt[i] ^= mask
            plant.messages.clear()
            with pytest.raises(FMICallException):
                deserialize(bytes(corrupt))
            assert "the state is corrupt (CRC-32 mismatch" in plant.errors(), (i, mask)
            refused += 1
    assert refused == len(_CORRUPTIONS) * len(blob)

    # Behind the CRC the header and value checks still hold (a CRC is no signature).
    magic = case.model.encode() + b"-state"
    assert blob.startswith(magic)
    token_at = 24  # after magic[16], layout, model_size
    checks = {
        "not a " + case.model + " FMU state": b"Z" + blob[1:-4],
        "instantiation token mismatch": blob[:token_at] + b"0" + blob[token_at + 1 : -4],
    }
    for message, payload in checks.items():
        plant.messages.clear()
        with pytest.raises(FMICallException):
            deserialize(_with_crc(payload))
        assert message in plant.errors()

    # The intact state still round-trips exactly; the run from it continues bit-identically.
    restored = deserialize(blob)
    assert serialize(restored) == blob
    plant.fmu.setFMUState(restored)
    np.testing.assert_array_equal(run_steps(case, plant, 5.0, 250), reference)
    plant.fmu.freeFMUState(state)
    plant.fmu.freeFMUState(restored)
    plant.free()


# ------------------------------------------------------------------------------------------
# 6. Bad values: errors, never crashes
# ------------------------------------------------------------------------------------------


@each_case
@each_version
def test_non_finite_values_are_errors(fmu: Path, case: PlantCase, version: int) -> None:
    mass = case.parameter_names[0]
    plant = Plant(fmu, version)
    with pytest.raises(FMICallException):
        plant.set(**{mass: float("nan")})
    with pytest.raises(FMICallException):
        plant.set(internal_step=0.0)
    plant.initialize()
    plant.step(0.0, 0.02)
    for name in case.inputs:
        for bad in (float("nan"), float("inf"), -float("inf")):
            before = plant.get(name)
            with pytest.raises(FMICallException):
                plant.set(**{name: bad})
            assert plant.get(name) == before
    assert "Non-finite" in plant.errors()
    # A finite but absurd input makes the state overflow: the step is discarded, state kept.
    state = plant.get(*case.states)
    sane = dict(zip(case.overflow, plant.get(*case.overflow), strict=True))
    plant.set(**case.overflow)
    with pytest.raises(FMICallException) as info:
        plant.step(0.02, 0.02)
    assert info.value.status == 2  # Discard
    assert any(s == 2 and "became non-finite" in m for s, _, m in plant.messages)
    assert plant.get(*case.states) == state
    plant.set(**sane)
    assert plant.step(0.02, 0.02) == pytest.approx(0.04)
    # Non-finite or non-positive step sizes are refused too.
    for h in (float("nan"), 0.0, -0.02):
        with pytest.raises(FMICallException):
            plant.step(0.04, h)
    plant.free()


@each_case
@each_version
def test_model_exchange_refuses_non_finite_states(fmu: Path, case: PlantCase, version: int) -> None:
    plant = Plant(fmu, version, kind="me")
    plant.initialize()
    x = plant.get(*case.states)
    bad = list(x)
    bad[-1] = float("nan")
    with pytest.raises(FMICallException):
        plant.set_states(bad)
    assert plant.get(*case.states) == x
    plant.set_states(x)
    assert plant.derivatives() == plant.get(*case.derivatives)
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


@each_case
def test_unused_types_and_unknown_references_are_errors(
    built: dict[tuple[str, int], Path], case: PlantCase
) -> None:
    plant = Plant(built[case.model, 2], 2)
    with pytest.raises(FMICallException):
        plant.fmu.getReal([9999])
    with pytest.raises(FMICallException):
        plant.fmu.setReal([plant.vr[case.outputs[0]]], [1.0])  # outputs are not settable
    assert plant.fmu.getInteger([]) == []
    plant.fmu.freeInstance()


# ------------------------------------------------------------------------------------------
# 7. CCCPlant: equations, saturation, direct feedthrough, parameters
# ------------------------------------------------------------------------------------------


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


@each_version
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


@each_version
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


@each_version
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


@each_version
def test_parameters_take_effect(fmus: dict[int, Path], version: int) -> None:
    plant = Plant(fmus[version], version)
    plant.initialize(M=2000.0, c_a=0.25, internal_step=0.005)
    plant.set(u4=1e9)
    assert plant.get("F4") == [0.25 * 2000.0 * P.g]
    plant.free()
