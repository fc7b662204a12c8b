"""The FMU layer: run a checked FMU (:mod:`lbsc_fmi.plant.fmu_file`) as a co-simulation slave
through fmpy's low-level API (``FMU2Slave`` / ``FMU3Slave``).

Named variables are resolved once into ports (:class:`~lbsc_fmi.plant.ports.RealPort`, one
FMI call per port). Every FMI call that can fail goes through :meth:`FmuSlave._check`, which
turns fmpy's ``FMICallException`` into :class:`FmuStepError` with the FMU's own last log
messages. :meth:`FmuSlave.step_io` makes a master step's calls from C, one foreign call per
phase, raising the same errors (:mod:`lbsc_fmi.plant.fast_io`).
"""

from __future__ import annotations

import contextlib
import ctypes
import shutil
import tempfile
import weakref
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.model_description import ScalarVariable
from numpy.typing import NDArray

from lbsc_fmi.errors import (
    ConfigError,
    FmuError,
    FmuFileError,
    FmuStepError,
    FmuVariableError,
    NonFiniteOutputError,
)
from lbsc_fmi.plant.fast_io import StepIO, make_step_io
from lbsc_fmi.plant.fmu_file import FmuFile, open_fmu, settable_before_initialization
from lbsc_fmi.plant.fmu_logging import LogBuffer, fmi2_callbacks, status_label
from lbsc_fmi.plant.ports import RealPort

__all__ = ["FmuFile", "FmuSlave", "RealPort", "StepIO", "open_fmu"]


class FmuSlave:
    """One co-simulation instance of an FMU, with a clean life cycle.

    ``FmuSlave(path)`` unpacks and instantiates; :meth:`initialize` sets start values
    (parameters, inputs, an initial state) and start time and leaves initialization mode;
    :meth:`step` advances one communication step;
    :meth:`reset` returns to the instantiated state; :meth:`close` terminates, frees the
    instance and deletes the unpacked files (also on errors, also when garbage collected).

    One run never changes the next: :meth:`initialize` starts from a clean instance whatever
    the previous run left (reset after a completed or stopped run; a new instance after any
    FMI call failed, since an FMU that returned Error may be stuck in initialization mode or
    worse), and the log that error messages quote holds this run's messages only.
    """

    def __init__(
        self, path: str | Path | FmuFile, *, instance_name: str = "plant", log_capacity: int = 20
    ) -> None:
        self.file = open_fmu(path)
        self.time = 0.0
        self._start_time = 0.0
        self._step_size = 0.0
        self._n_steps = 0
        self._initialized = False
        self._used = False  # an initialization was begun since the instance was made or reset
        self._broken = False  # an FMI call failed: the next initialize makes a new instance
        self._instance_name = instance_name
        self._log = LogBuffer(maxlen=log_capacity)
        self._unzipdir = tempfile.mkdtemp(prefix="lbsc-fmi-")
        self._finalizer = weakref.finalize(self, shutil.rmtree, self._unzipdir, True)
        self._fmu: Any = None
        try:
            try:
                fmpy.extract(str(self.file.path), self._unzipdir)
            except Exception as exc:  # fmpy raises plain Exceptions (and zipfile's errors)
                raise FmuFileError(f"{self.file.path}: cannot unpack the FMU: {exc}") from None
            self._instantiate(instance_name)
        except BaseException:
            self.close()
            raise

    # -- life cycle -------------------------------------------------------------------------

    def _instantiate(self, instance_name: str) -> None:
        md = self.file.model_description
        kwargs = {
            "guid": self.file.token,
            "unzipDirectory": self._unzipdir,
            "modelIdentifier": self.file.model_identifier,
            "instanceName": instance_name,
        }
        if self.file.fmi_version == "2.0":
            self._fmu = FMU2Slave(**kwargs)
            self._callbacks = fmi2_callbacks(self._log)
            self._check(
                lambda: self._fmu.instantiate(callbacks=self._callbacks, loggingOn=False),
                "instantiate",
            )
            c = self._fmu.component
            self._get_real = _bind(self._fmu.fmi2GetReal, c)
            self._set_real = _bind(self._fmu.fmi2SetReal, c)
            self._do_step = lambda t, h: self._fmu.fmi2DoStep(c, t, h, 1)
            dd2 = self._fmu.fmi2GetDirectionalDerivative
            self._directional = lambda u, nu, k, nk, seed, out: dd2(c, u, nu, k, nk, seed, out)
        else:
            self._fmu = FMU3Slave(**kwargs)
            self._check(lambda: self._fmu.instantiate(logMessage=self._log_fmi3), "instantiate")
            c = self._fmu.component
            get64, set64 = self._fmu.fmi3GetFloat64, self._fmu.fmi3SetFloat64
            self._get_real = lambda refs, n, buf: get64(c, refs, n, buf, n)
            self._set_real = lambda refs, n, buf: set64(c, refs, n, buf, n)
            flags = [ctypes.c_bool(False) for _ in range(3)]
            last = ctypes.c_double(0.0)
            refs_out = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]
            self._do_step = lambda t, h: self._fmu.fmi3DoStep(c, t, h, True, *refs_out)
            dd3 = self._fmu.fmi3GetDirectionalDerivative
            self._directional = lambda u, nu, k, nk, seed, out: dd3(
                c, u, nu, k, nk, seed, nk, out, nu
            )
        self._variables = {v.name: v for v in md.modelVariables}

    def initialize(
        self, parameters: Mapping[str, float] | None = None, *, start_time: float = 0.0
    ) -> None:
        """Set start values (by name), enter and exit initialization mode at ``start_time``,
        from a clean instance (see the class docstring).

        ``parameters`` are the start values of parameters and inputs, and of the initial state
        of an FMU that takes it as start values: outputs, locals or continuous states whose
        ``initial`` is exact or approx (FMI 2.0 and 3.0 both let a master set those before
        initialization); FmuVariableError names any other variable."""
        self._log.clear()
        if self._broken:
            self._renew()
        elif self._used:
            self.reset()
        self._used = True
        if parameters:
            port = self._start_port(list(parameters))
            port.values[:] = list(parameters.values())
            self._check(port.write, "setting parameters")
        if self.file.fmi_version == "2.0":
            self._check(lambda: self._fmu.setupExperiment(startTime=start_time), "setupExperiment")
            self._check(self._fmu.enterInitializationMode, "enterInitializationMode")
        else:
            self._check(
                lambda: self._fmu.enterInitializationMode(startTime=start_time),
                "enterInitializationMode",
            )
        self._check(self._fmu.exitInitializationMode, "exitInitializationMode")
        self.time = self._start_time = start_time
        self._step_size, self._n_steps = 0.0, 0
        self._initialized = True

    def step(self, h: float) -> None:
        """One communication step of size ``h`` from the current time.

        Time is kept as anchor + n*h for a constant h, so it does not drift over many steps.
        """
        if h != self._step_size:
            self._start_time, self._step_size, self._n_steps = self.time, h, 0
        try:
            self._do_step(self.time, h)
        except FMICallException as exc:
            raise self._step_error(exc, h) from None
        self._n_steps += 1
        self.time = self._start_time + self._n_steps * h

    def step_io(
        self,
        exogenous_names: Sequence[str],
        input_names: Sequence[str],
        output_names: Sequence[str],
        *,
        compiled: bool = True,
    ) -> StepIO:
        """The per-step calls of a master loop, one foreign call each when ``compiled`` (and
        the extension is built): see :mod:`lbsc_fmi.plant.fast_io`."""
        return make_step_io(
            self,
            self.inputs(exogenous_names),
            self.inputs(input_names),
            self.outputs(output_names),
            compiled=compiled,
        )

    @property
    def initialized(self) -> bool:
        return self._initialized

    def reset(self) -> None:
        """Back to the instantiated state: start values apply again; call initialize next.
        An instance whose last FMI call failed is replaced by a new one instead."""
        if self._broken:
            self._renew()
            return
        self._check(self._fmu.reset, "reset")
        self._initialized = self._used = False
        self.time = 0.0

    def _renew(self) -> None:
        """Free the instance (and unload its library) and instantiate the FMU again."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None and getattr(fmu, "component", None):
            with contextlib.suppress(Exception):
                fmu.freeInstance()
        self._initialized = self._used = self._broken = False
        self.time = 0.0
        self._instantiate(self._instance_name)

    def close(self) -> None:
        """Terminate (if initialized), free the instance, delete the unpacked files. Idempotent."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None and getattr(fmu, "component", None):
            with contextlib.suppress(Exception):
                if self._initialized:
                    fmu.terminate()
            with contextlib.suppress(Exception):
                fmu.freeInstance()
        self._initialized = False
        self._finalizer()

    def __enter__(self) -> FmuSlave:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- variables ----------------------------------------------------------------------------

    def port(self, names: Sequence[str], *, causality: tuple[str, ...] | None = None) -> RealPort:
        """Resolve ``names`` once; FmuVariableError names every variable the FMU lacks."""
        variables = self._resolve(names)
        if causality is not None:
            wrong = [v for v in variables if v.causality not in causality]
            if wrong:
                raise FmuVariableError(
                    f"{self.file.path.name}: cannot set "
                    + ", ".join(f"{v.name!r} (causality {v.causality})" for v in wrong)
                    + f"; settable causalities here: {', '.join(causality)}"
                )
        return RealPort(self, names, [v.valueReference for v in variables])

    def _start_port(self, names: Sequence[str]) -> RealPort:
        """The port of start values ``names`` (see :meth:`initialize`)."""
        variables = self._resolve(names)
        states = self.file.continuous_states
        wrong = [v for v in variables if not settable_before_initialization(v, states)]
        if wrong:
            raise FmuVariableError(
                f"{self.file.path.name}: cannot set "
                + ", ".join(
                    f"{v.name!r} (causality {v.causality}, variability {v.variability}, "
                    f"initial {v.initial})"
                    for v in wrong
                )
                + " before initialization; settable then: parameters, inputs, and outputs, "
                "locals or continuous states with initial exact or approx"
            )
        return RealPort(self, names, [v.valueReference for v in variables])

    def _resolve(self, names: Sequence[str]) -> list[ScalarVariable]:
        """The real variables called ``names``; FmuVariableError names every one the FMU lacks
        and every one that is not real-valued."""
        missing = [n for n in names if n not in self._variables]
        if missing:
            raise FmuVariableError(
                f"{self.file.path.name}: no variable named {', '.join(map(repr, missing))} "
                f"(the FMU has {len(self._variables)} variables; see `lbsc-fmi fmu info`)"
            )
        variables = [self._variables[n] for n in names]
        not_real = [v.name for v in variables if v.type not in ("Real", "Float64")]
        if not_real:
            raise FmuVariableError(f"{self.file.path.name}: not real-valued: {', '.join(not_real)}")
        return variables

    def _references(self, names: Sequence[str]) -> list[int]:
        return [v.valueReference for v in self._resolve(names)]

    def inputs(self, names: Sequence[str]) -> RealPort:
        return self.port(names, causality=("input",))

    def outputs(self, names: Sequence[str]) -> RealPort:
        return self.port(names)

    # -- directional derivatives --------------------------------------------------------------

    def directional_derivative(
        self, unknowns: Sequence[str], knowns: Sequence[str], seed: Sequence[float]
    ) -> NDArray[np.float64]:
        """``J @ seed``, J = d(unknowns)/d(knowns) at the current state and inputs (FMI
        getDirectionalDerivative): unknowns are outputs, states or derivatives, knowns states
        or continuous inputs, one seed value per known."""
        values = np.asarray(seed, dtype=np.float64)
        if values.shape != (len(knowns),):
            raise ConfigError(
                f"directional derivative: one seed value per known ({len(knowns)} knowns), "
                f"got shape {values.shape}"
            )
        return self._derivatives(unknowns, knowns, values[None, :])[0]

    def jacobian(self, unknowns: Sequence[str], knowns: Sequence[str]) -> NDArray[np.float64]:
        """The matrix d(unknowns)/d(knowns), ``len(unknowns) x len(knowns)``, column by column
        (one directional derivative per known)."""
        return self._derivatives(unknowns, knowns, np.eye(len(knowns))).T

    def _derivatives(
        self, unknowns: Sequence[str], knowns: Sequence[str], seeds: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """One directional derivative per row of ``seeds``; row i of the result is J @ seeds[i]."""
        if not self.file.provides_directional_derivatives:
            raise FmuError(
                f"{self.file.path.name}: the FMU does not provide directional derivatives "
                "(providesDirectionalDerivative is not true in its model description)"
            )
        nu, nk = len(unknowns), len(knowns)
        u_refs = (ctypes.c_uint32 * nu)(*self._references(unknowns))
        k_refs = (ctypes.c_uint32 * nk)(*self._references(knowns))
        seed = (ctypes.c_double * nk)()
        out = (ctypes.c_double * nu)()
        what = f"d({', '.join(unknowns)})/d({', '.join(knowns)})"
        result = np.empty((len(seeds), nu))
        for i, row in enumerate(seeds):
            seed[:] = row.tolist()
            self._check(lambda: self._directional(u_refs, nu, k_refs, nk, seed, out), what)
            result[i] = out
        return result

    # -- FMU state -------------------------------------------------------------------------

    def get_state(self) -> tuple[object, float, float, float, int]:
        state = self._check(
            self._fmu.getFMUState if self._is3 else self._fmu.getFMUstate, "getFMUstate"
        )
        return (state, self.time, self._start_time, self._step_size, self._n_steps)

    def set_state(self, saved: tuple[object, float, float, float, int]) -> None:
        state, *clock = saved
        self._check(
            lambda: (self._fmu.setFMUState if self._is3 else self._fmu.setFMUstate)(state),
            "setFMUstate",
        )
        self.time, self._start_time, self._step_size, self._n_steps = clock  # type: ignore[assignment]

    def free_state(self, saved: tuple[object, float, float, float, int]) -> None:
        free = self._fmu.freeFMUState if self._is3 else self._fmu.freeFMUstate
        self._check(lambda: free(saved[0]), "freeFMUstate")

    @property
    def _is3(self) -> bool:
        return self.file.fmi_version == "3.0"

    # -- status checking: the one path -------------------------------------------------------

    def _check(self, call: Callable[[], Any], what: str) -> Any:
        try:
            return call()
        except FMICallException as exc:
            raise self._call_error(exc, what) from None
        except Exception as exc:  # fmpy raises plain Exception when instantiation returns NULL
            if isinstance(exc, FmuStepError | FmuVariableError | NonFiniteOutputError):
                raise
            self._broken = True
            raise FmuStepError(
                f"{self.file.path.name}: {what} failed: {exc}{self._log_tail()}"
            ) from None

    def _call_error(self, exc: FMICallException, what: str) -> FmuStepError:
        self._broken = True  # every failed FMI call comes through here (fast_io's too)
        return FmuStepError(
            f"{self.file.path.name}: {exc.function} returned {status_label(exc.status)} "
            f"({what}){self._log_tail()}"
        )

    def _step_error(self, exc: FMICallException, h: float) -> FmuStepError:
        return self._call_error(exc, f"doStep at t={self.time!r} s, h={h!r} s")

    def _log_tail(self) -> str:
        return ("; FMU log: " + " | ".join(self._log)) if self._log else ""

    def _log_fmi3(self, _env: object, status: int, category: bytes, message: bytes) -> None:
        self._log.append(f"[{status_label(status)}] {message.decode(errors='replace')}")


def _bind(function: Callable[..., Any], component: object) -> Callable[[Any, int, Any], Any]:
    return lambda refs, n, buf: function(component, refs, n, buf)
