"""A master loop's per-step FMU calls, in as few foreign calls as possible.

A co-simulation master makes the same five FMI calls per step: set the exogenous inputs, get
the outputs (or the other way round, for Jacobi coupling), set the controlled inputs, doStep.
Through :class:`~lbsc_fmi.plant.ports.RealPort` and fmpy, each is a ctypes call plus Python
status checking. :class:`CompiledStepIO` makes them from C (``lbsc_fmi.plant._cstep``): one
Python->C call for :meth:`StepIO.observe` and one for :meth:`StepIO.advance`.
:class:`ReferenceStepIO` has the same API on the RealPort calls; both give bit-identical
outputs (the same FMI calls with the same arguments) and raise the same exceptions.

One error path: the C core keeps its values in the RealPorts' own buffers and the clock in
FmuSlave's own attributes, and hands every failure back to :class:`_Errors` as a
:data:`StepError` code (named once, in ``step_errors.h``), which raises with the RealPort /
FmuSlave error builders the Python path uses: :class:`FmuStepError` with the FMU's last log
messages for a status above Warning (fmpy's check), NonFiniteOutputError naming the variables
for a non-finite output.

Get one with :meth:`FmuSlave.step_io <lbsc_fmi.plant.fmu.FmuSlave.step_io>`; this module needs
only what :class:`StepSlave` names of it.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from enum import IntEnum
from typing import Any, NoReturn, Protocol

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from numpy.typing import ArrayLike, NDArray

from lbsc_fmi._c_codes import c_codes
from lbsc_fmi.errors import ConfigError, FmuError, FmuStepError
from lbsc_fmi.plant.ports import PortOwner, RealPort

try:
    from lbsc_fmi.plant import _cstep  # type: ignore[attr-defined]
except ImportError:  # not built: the reference implementation serves
    _cstep = None

__all__ = [
    "CompiledStepIO",
    "ReferenceStepIO",
    "StepError",
    "StepIO",
    "StepSlave",
    "compiled_available",
    "make_step_io",
]

#: the C functions the core calls, per FMI version: set, get, doStep
FUNCTIONS = {
    2: ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"),
    3: ("fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep"),
}

#: on_error codes of the C core: CLOSED, SET_EXO, GET_Y, NONFINITE, SET_U, DO_STEP, BAD_EXO, BAD_U
StepError: Any = c_codes("StepError", __name__, "step_errors.h", "LBSC_STEP_ERRORS", IntEnum)


class StepSlave(PortOwner, Protocol):
    """What a StepIO needs of its FMU instance (:class:`~lbsc_fmi.plant.fmu.FmuSlave`): fmpy's
    instance, FmuSlave's clock (the C core reads and writes ``time``, ``_start_time``,
    ``_step_size``, ``_n_steps``), the step and its error."""

    _fmu: Any

    def step(self, h: float) -> None: ...

    def _step_error(self, exc: FMICallException, h: float) -> FmuStepError: ...


class StepIO(Protocol):
    """One master step's FMU calls on fixed ports.

    ``observe(exo_row, exo_first)``: set the exogenous inputs (``exo_row``; None: leave them)
    before (``exo_first``, Gauss-Seidel and Jacobi's step 0) or after (Jacobi) reading the
    outputs; returns the outputs, checked finite, as a view of ``y_port.values``, valid until
    the next call. ``advance(u_row, h, exo_row=None)``: [set the exogenous inputs,] set the
    controlled inputs, doStep of size ``h`` on FmuSlave's clock (as :meth:`FmuSlave.step`).
    """

    compiled: bool
    slave: StepSlave
    exo_port: RealPort
    u_port: RealPort
    y_port: RealPort

    def observe(self, exo_row: ArrayLike | None, exo_first: bool) -> NDArray[np.float64]: ...

    def advance(self, u_row: ArrayLike, h: float, exo_row: ArrayLike | None = None) -> None: ...


def compiled_available() -> bool:
    """Whether the C core (``lbsc_fmi.plant._cstep``) is built here."""
    return _cstep is not None


def make_step_io(
    slave: StepSlave, exo: RealPort, u: RealPort, y: RealPort, *, compiled: bool = True
) -> StepIO:
    """The compiled StepIO when asked for, built, and ``slave`` is an fmpy co-simulation
    instance (FMI 2 or 3); else the reference one."""
    if compiled and _cstep is not None and _is_cosimulation(slave):
        return CompiledStepIO(slave, exo, u, y)
    return ReferenceStepIO(slave, exo, u, y)


def _is_cosimulation(slave: StepSlave) -> bool:
    return isinstance(slave._fmu, FMU2Slave | FMU3Slave)


def _function_addresses(slave: StepSlave) -> tuple[int, int, int]:
    """The addresses of the FMU's set, get and doStep functions (fmpy's loaded library)."""
    dll = slave._fmu.dll
    version = 2 if slave.file.fmi_version == "2.0" else 3
    addresses = [
        ctypes.cast(getattr(dll, name), ctypes.c_void_p).value for name in FUNCTIONS[version]
    ]
    if not all(addresses):
        raise FmuError(
            f"{slave.file.path.name}: NULL address among {', '.join(FUNCTIONS[version])}"
        )
    return addresses[0], addresses[1], addresses[2]  # type: ignore[return-value]


class _Errors:
    """Raises what the Python path raises, for a failure code of either implementation."""

    def __init__(self, slave: StepSlave, exo: RealPort, u: RealPort, y: RealPort) -> None:
        self.slave, self.exo, self.u, self.y = slave, exo, u, y
        version = 2 if slave.file.fmi_version == "2.0" else 3
        set_f, get_f, step_f = FUNCTIONS[version]
        self.functions = {
            StepError.SET_EXO: set_f,
            StepError.GET_Y: get_f,
            StepError.SET_U: set_f,
            StepError.DO_STEP: step_f,
        }

    def __call__(self, code: int, status: int, obj: Any) -> NoReturn:
        name = self.slave.file.path.name
        if code == StepError.CLOSED:
            raise FmuError(f"{name}: the FMU instance is closed (StepIO used after close)")
        if code == StepError.NONFINITE:
            raise self.y._non_finite_error()
        if code in (StepError.BAD_EXO, StepError.BAD_U):
            raise self.bad_row(code == StepError.BAD_EXO, obj)
        exc = FMICallException(function=self.functions[code], status=status)
        if code == StepError.GET_Y:
            raise self.y._read_error(exc) from None
        if code == StepError.DO_STEP:
            raise self.slave._step_error(exc, obj) from None
        raise (self.exo if code == StepError.SET_EXO else self.u)._write_error(exc) from None

    def bad_row(self, exogenous: bool, row: object) -> ConfigError:
        arg, port = ("exo_row", self.exo) if exogenous else ("u_row", self.u)
        kind = "exogenous" if exogenous else "controlled"
        return ConfigError(
            f"StepIO: {arg} needs one number per {kind} input ({', '.join(port.names)}), "
            f"{len(port.names)} in all; got {row!r}"
        )


class CompiledStepIO:
    """StepIO through the C core: ``observe`` and ``advance`` are the core's methods."""

    compiled = True

    def __init__(self, slave: StepSlave, exo: RealPort, u: RealPort, y: RealPort) -> None:
        if _cstep is None:
            raise FmuError("the compiled StepIO needs lbsc_fmi.plant._cstep, which is not built")
        self.slave, self.exo_port, self.u_port, self.y_port = slave, exo, u, y
        set_a, get_a, step_a = _function_addresses(slave)
        fmu = slave._fmu
        component = getattr(fmu, "component", None) or getattr(fmu, "instance", None)
        if not component:
            raise FmuError(f"{slave.file.path.name}: the FMU is not instantiated")
        self._core = _cstep.Core(
            2 if slave.file.fmi_version == "2.0" else 3,
            set_a,
            get_a,
            step_a,
            component,
            list(exo._refs),
            exo.values,
            list(u._refs),
            u.values,
            list(y._refs),
            y.values,
            slave,
            _Errors(slave, exo, u, y),
        )
        self.observe: Callable[[ArrayLike | None, bool], NDArray[np.float64]] = self._core.observe
        self.advance: Callable[..., None] = self._core.advance


class ReferenceStepIO:
    """StepIO on the RealPort calls and :meth:`FmuSlave.step`: the reference implementation."""

    compiled = False

    def __init__(self, slave: StepSlave, exo: RealPort, u: RealPort, y: RealPort) -> None:
        self.slave, self.exo_port, self.u_port, self.y_port = slave, exo, u, y
        self._fmu = slave._fmu
        self._n_exo, self._n_u = len(exo.names), len(u.names)
        self._errors = _Errors(slave, exo, u, y)

    def observe(self, exo_row: ArrayLike | None, exo_first: bool) -> NDArray[np.float64]:
        self._alive()
        late = exo_row is not None and not exo_first
        if exo_row is not None:
            if not exo_first:
                self._length(exo_row, self._n_exo, True)
            elif self._n_exo:
                self._fill(self.exo_port, exo_row, True)
                self.exo_port.write()
            else:
                self._length(exo_row, 0, True)
        y = self.y_port.read()
        if late and self._n_exo:
            self._fill(self.exo_port, exo_row, True)
            self.exo_port.write()
        return y

    def advance(self, u_row: ArrayLike, h: float, exo_row: ArrayLike | None = None) -> None:
        self._alive()
        if exo_row is not None:
            if self._n_exo:
                self._fill(self.exo_port, exo_row, True)
                self.exo_port.write()
            else:
                self._length(exo_row, 0, True)
        self._fill(self.u_port, u_row, False)
        self.u_port.write()
        self.slave.step(h)

    def _alive(self) -> None:
        if self.slave._fmu is not self._fmu:
            self._errors(StepError.CLOSED, 0, None)

    def _length(self, row: Any, n: int, exogenous: bool) -> None:
        try:
            ok = len(row) == n
        except TypeError:
            ok = False
        if not ok:
            raise self._errors.bad_row(exogenous, row)

    def _fill(self, port: RealPort, row: Any, exogenous: bool) -> None:
        self._length(row, len(port.names), exogenous)
        try:
            port.values[:] = row
        except (TypeError, ValueError):
            raise self._errors.bad_row(exogenous, row) from None
