"""Named real variables of an FMU instance, read or written with one FMI call per port.

Named variables are resolved once into value-reference arrays (:class:`RealPort`), whose values
live in a ctypes buffer seen as a NumPy array: the per-step hot path sets and gets values with
one FMI call per port and builds no lists. A port works on any :class:`PortOwner` (an
instance: :class:`~lbsc_fmi.plant.fmu.FmuSlave`), which makes the FMI calls and builds the
errors, so this module needs nothing of the slave's.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from fmpy.fmi1 import FMICallException
from numpy.typing import NDArray

from lbsc_fmi.errors import FmuStepError, NonFiniteOutputError
from lbsc_fmi.plant.fmu_file import FmuFile

__all__ = ["PortOwner", "RealPort"]


class PortOwner(Protocol):
    """What a :class:`RealPort` needs of its FMU instance: the real get/set calls on
    value-reference buffers (fmpy's, raising FMICallException), the error they become, the file
    and the communication time (for messages)."""

    file: FmuFile
    time: float

    def _get_real(self, refs: Any, n: int, buffer: Any, /) -> Any: ...

    def _set_real(self, refs: Any, n: int, buffer: Any, /) -> Any: ...

    def _call_error(self, exc: FMICallException, what: str) -> FmuStepError: ...


class RealPort:
    """A fixed list of real variables read or written together with one FMI call.

    ``values`` is a NumPy view of the ctypes buffer passed to the FMU: write into it, then
    :meth:`write`; or :meth:`read` and use it. Do not rebind it.
    """

    def __init__(self, slave: PortOwner, names: Sequence[str], refs: Sequence[int]) -> None:
        self.names = tuple(names)
        n = len(refs)
        self._slave = slave
        self._n = n
        self._refs = (ctypes.c_uint32 * n)(*refs)
        self._buffer = (ctypes.c_double * n)()
        self.values: NDArray[np.float64] = np.ctypeslib.as_array(self._buffer)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def read(self) -> NDArray[np.float64]:
        try:
            self._slave._get_real(self._refs, self._n, self._buffer)
        except FMICallException as exc:
            raise self._read_error(exc) from None
        if not np.isfinite(self.values).all():
            raise self._non_finite_error()
        return self.values

    def write(self) -> None:
        try:
            self._slave._set_real(self._refs, self._n, self._buffer)
        except FMICallException as exc:
            raise self._write_error(exc) from None

    # the error messages, shared with the compiled path (lbsc_fmi.plant.fast_io)

    def _read_error(self, exc: FMICallException) -> FmuStepError:
        return self._slave._call_error(exc, f"reading {', '.join(self.names)}")

    def _non_finite_error(self) -> NonFiniteOutputError:
        bad = [n for n, v in zip(self.names, self.values, strict=True) if not math.isfinite(v)]
        return NonFiniteOutputError(
            f"{self._slave.file.path.name}: non-finite output at t={self._slave.time:g} s: "
            + ", ".join(f"{n}={self.values[self.names.index(n)]}" for n in bad)
        )

    def _write_error(self, exc: FMICallException) -> FmuStepError:
        values = ", ".join(
            f"{n}={float(v)!r}" for n, v in zip(self.names, self.values, strict=True)
        )
        return self._slave._call_error(exc, f"setting {values}")
