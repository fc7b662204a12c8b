"""What the plant-FMU tests share: one case per model in fmus/ (its variables, signals and
operating points) and a uniform handle on one FMU instance through fmpy's raw classes.

Not a test module: test_plant_*.py, test_acc_plant.py and test_jacobian.py import it.
"""

from __future__ import annotations

import ctypes
import math
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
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

from lbsc_fmi.problems.acc.plant import ACC_INPUTS, ACC_OUTPUTS, ACC_STATES, AccPlantParameters
from lbsc_fmi.problems.ccc.plant import INPUTS, OUTPUTS, PlantParameters

VERSIONS = (2, 3)


@dataclass(frozen=True)
class OperatingPoint:
    """A state and inputs inside one branch of every saturation and kink (so that finite
    differences of size 1e-3 stay in it)."""

    name: str
    x: tuple[float, ...]
    u: dict[str, float]


@dataclass(frozen=True)
class PlantCase:
    model: str
    parameters: Any  # PlantParameters | AccPlantParameters (field names = FMU parameters)
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    state_parameters: tuple[str, ...]  # the parameters the initial states are taken from
    inputs_at: Callable[[float], dict[str, float]]  # plausible time-varying inputs
    constant_inputs: dict[str, float]  # for model exchange vs co-simulation
    points: tuple[OperatingPoint, ...]
    overflow: dict[str, float]  # a finite input that makes a state overflow within a step
    # values set in initialization mode that move the initial unknowns into other branches
    init_settings: tuple[dict[str, float], ...] = ({},)
    units: dict[str, str] = field(default_factory=dict)  # name -> declared unit

    @property
    def derivatives(self) -> tuple[str, ...]:
        return tuple(f"der({s})" for s in self.states)

    @property
    def parameter_names(self) -> list[str]:
        return list(self.parameters.start_values())

    def __str__(self) -> str:
        return self.model


def _ccc_inputs_at(t: float) -> dict[str, float]:
    return {
        "u4": 350.0 + 900.0 * math.sin(0.3 * t),
        "a1_cmd": 0.4 * math.sin(0.2 * t),
        "f_roll": 0.015 if t < 5.0 else 0.03,
        "g_dtheta": 0.5 * math.sin(0.5 * t),
    }


def _acc_inputs_at(t: float) -> dict[str, float]:
    return {"F_w": -600.0 + 900.0 * math.sin(0.3 * t), "v_lead": 18.0 + 2.0 * math.sin(0.2 * t)}


_CCC_UNITS = {
    "M": "kg", "g": "m/s2", "k_b": "N.s/m", "k_p": "N.s/m", "f0": "N", "f1": "N.s/m",
    "f2": "N.s2/m2", "v_max": "m/s", "c_a": "1", "c_d": "1", "B_st": "m", "B_go": "m",
    "car_length": "m", "ov_slope": "1/s", "internal_step": "s",
    "u4": "N", "a1_cmd": "m/s2", "f_roll": "1", "g_dtheta": "m/s2", "headway": "m",
} | {
    name: unit
    for i in range(1, 6)
    for name, unit in [(f"p0_{i}", "m"), (f"v0_{i}", "m/s"), (f"p{i}", "m"), (f"v{i}", "m/s"),
                       (f"a{i}", "m/s2"), (f"F{i}", "N")]
}  # fmt: skip

CCC = PlantCase(
    model="CCCPlant",
    parameters=PlantParameters(),
    inputs=INPUTS,
    outputs=OUTPUTS,
    states=(*(f"p{i}" for i in range(1, 6)), *(f"v{i}" for i in range(1, 6))),
    state_parameters=(*(f"p0_{i}" for i in range(1, 6)), *(f"v0_{i}" for i in range(1, 6))),
    inputs_at=_ccc_inputs_at,
    constant_inputs={"u4": 500.0, "a1_cmd": 0.15, "f_roll": 0.02, "g_dtheta": 0.3},
    points=(
        # every human driver on the ramp of the optimal-velocity law, no force saturated
        OperatingPoint(
            "ramp",
            (300.0, 240.0, 190.0, 150.0, 80.0, 21.0, 20.5, 20.0, 19.8, 19.6),
            {"u4": 400.0, "a1_cmd": 0.3, "f_roll": 0.02, "g_dtheta": 0.2},
        ),
        # headways beyond B_go: V = v_max
        OperatingPoint(
            "free-flow",
            (500.0, 380.0, 260.0, 140.0, 20.0, 25.0, 24.5, 24.8, 25.2, 24.9),
            {"u4": -1500.0, "a1_cmd": -0.5, "f_roll": 0.015, "g_dtheta": -0.4},
        ),
        # headways below B_st: V = 0
        OperatingPoint(
            "stopped",
            (100.0, 80.0, 62.0, 40.0, 20.0, 5.0, 5.2, 4.9, 5.1, 5.0),
            {"u4": 100.0, "a1_cmd": 0.2, "f_roll": 0.03, "g_dtheta": 0.0},
        ),
        # every force saturated (car 3 below, the others above)
        OperatingPoint(
            "saturated",
            (300.0, 290.0, 280.0, 100.0, 0.0, 35.0, 5.0, 30.0, 18.0, 2.0),
            {"u4": 1e5, "a1_cmd": 10.0, "f_roll": 0.02, "g_dtheta": 0.2},
        ),
    ),
    overflow={"g_dtheta": 1e308},
    init_settings=({}, {"a1_cmd": 10.0, "u4": 1e5, "v0_1": 40.0, "v0_3": 40.0, "p0_5": -200.0}),
    units=_CCC_UNITS,
)

_ACC_UNITS = {
    "m": "kg", "g": "m/s2", "f0": "N", "f1": "N.s/m", "f2": "N.s2/m2", "c_a": "1",
    "c_d": "1", "p_init": "m", "v_init": "m/s", "z_init": "m", "internal_step": "s",
    "F_w": "N", "v_lead": "m/s", "p": "m", "v": "m/s", "z": "m", "a": "m/s2",
    "z_dot": "m/s", "F": "N", "der(p)": "m/s", "der(v)": "m/s2", "der(z)": "m/s",
}  # fmt: skip

ACC = PlantCase(
    model="ACCPlant",
    parameters=AccPlantParameters(),
    inputs=ACC_INPUTS,
    outputs=ACC_OUTPUTS,
    states=ACC_STATES,
    state_parameters=("p_init", "v_init", "z_init"),
    inputs_at=_acc_inputs_at,
    constant_inputs={"F_w": -300.0, "v_lead": 18.0},
    points=(
        OperatingPoint("cruise", (0.0, 20.0, 100.0), {"F_w": 1000.0, "v_lead": 13.89}),
        OperatingPoint("braking", (50.0, 25.0, 40.0), {"F_w": -2000.0, "v_lead": 22.0}),
        OperatingPoint("saturated-high", (10.0, 15.0, 60.0), {"F_w": 1e4, "v_lead": 20.0}),
        OperatingPoint("saturated-low", (10.0, 28.0, 30.0), {"F_w": -1e4, "v_lead": 10.0}),
    ),
    overflow={"v_lead": 1e308},
    init_settings=({}, {"F_w": 1e5, "v_init": 35.0}),
    units=_ACC_UNITS,
)

CASES = (CCC, ACC)


# ------------------------------------------------------------------------------------------
# A handle on one FMU instance
# ------------------------------------------------------------------------------------------

_UNZIPPED: dict[str, str] = {}
_KEEP_ALIVE: list[Any] = []


def unzip(path: Path) -> str:
    """The FMU unpacked once per process (see remove_unzipped)."""
    key = str(path)
    if key not in _UNZIPPED:
        _UNZIPPED[key] = str(extract(key))
    return _UNZIPPED[key]


def remove_unzipped() -> None:
    """Delete the FMUs unpacked by unzip() (at the end of a test module)."""
    for directory in _UNZIPPED.values():
        shutil.rmtree(directory, ignore_errors=True)
    _UNZIPPED.clear()


def fmi2_callbacks(log: Callable[[int, str, str], None]) -> fmi2CallbackFunctions:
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
    """A uniform handle on one instance of an FMU (FMI 2 or 3, CS or ME) via fmpy."""

    def __init__(self, path: Path, version: int, kind: str = "cs") -> None:
        self.version = version
        self.kind = kind
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.n_states = sum(1 for v in self.md.modelVariables if v.derivative is not None)
        self.messages: list[tuple[int, str, str]] = []
        cls: Any = {(2, "cs"): FMU2Slave, (2, "me"): FMU2Model, (3, "cs"): FMU3Slave}.get(
            (version, kind), FMU3Model
        )
        self.fmu = cls(
            guid=self.md.guid,
            unzipDirectory=unzip(path),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="plant",
        )
        if version == 2:
            self._cb = fmi2_callbacks(self._log)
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

    def jacobian(self, unknowns: list[str], knowns: list[str]) -> np.ndarray:
        """d(unknowns)/d(knowns) column by column through getDirectionalDerivative."""
        u_refs = [self.vr[n] for n in unknowns]
        k_refs = [self.vr[n] for n in knowns]
        columns = []
        for j in range(len(knowns)):
            seed = [1.0 if i == j else 0.0 for i in range(len(knowns))]
            columns.append(self.fmu.getDirectionalDerivative(u_refs, k_refs, seed))
        return np.array(columns).T

    # model exchange
    def set_states(self, x: list[float]) -> None:
        n = self.n_states
        self.fmu.setContinuousStates((ctypes.c_double * n)(*x), n)

    def derivatives(self) -> list[float]:
        n = self.n_states
        dx = (ctypes.c_double * n)()
        if self.version == 2:
            self.fmu.getDerivatives(dx, n)
        else:
            self.fmu.getContinuousStateDerivatives(dx, n)
        return list(dx)

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def run_steps(case: PlantCase, plant: Plant, t0: float, n: int, h: float = 0.02) -> np.ndarray:
    """n steps from t0 with case.inputs_at(t_k) held over each step; outputs after each."""
    rows = []
    for k in range(n):
        t = t0 + k * h
        plant.set(**case.inputs_at(t))
        plant.step(t, h)
        rows.append(plant.get(*case.outputs))
    return np.array(rows)


def relative_error(got: np.ndarray, expected: np.ndarray) -> float:
    """max |got - expected| / |expected| over the entries, where an exactly zero expected
    entry counts absolutely (it must be matched to the same bound)."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    scale = np.where(expected == 0.0, 1.0, np.abs(expected))
    return float(np.max(np.abs(got - expected) / scale)) if expected.size else 0.0
