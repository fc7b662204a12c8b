"""Log messages of FMU instances: a bounded buffer per instance, and the FMI 2.0 logger.

FMI 2.0 loggers are variadic: fmpy's native proxy formats the message and forwards it to ONE
process-wide Python callback. So there is exactly one, alive for the whole process, and it
dispatches on the componentEnvironment pointer that each instance's callbacks carry.
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import weakref
from collections import deque

import fmpy
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

__all__ = ["STATUS", "LogBuffer", "fmi2_callbacks", "status_label"]

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


def status_label(status: int) -> str:
    return STATUS[status] if 0 <= status < len(STATUS) else str(status)


class LogBuffer(deque[str]):
    """A bounded list of an instance's last log messages (weak-referenceable)."""


_FMI2_LOGS: weakref.WeakValueDictionary[int, LogBuffer] = weakref.WeakValueDictionary()
_fmi2_env_ids = itertools.count(1)


def _dispatch_fmi2(
    env: int | None, _name: bytes, status: int, _category: bytes, message: bytes
) -> None:
    log = _FMI2_LOGS.get(env or 0)
    if log is not None:
        log.append(f"[{status_label(status)}] {message.decode(errors='replace')}")


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_fmi2)


def fmi2_callbacks(log: LogBuffer) -> fmi2CallbackFunctions:
    """FMI 2.0 callbacks whose messages land in ``log`` (formatted by fmpy's proxy)."""
    env = next(_fmi2_env_ids)
    _FMI2_LOGS[env] = log
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _FMI2_LOGGER
    callbacks.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    callbacks.componentEnvironment = env
    with contextlib.suppress(Exception):  # without the proxy, messages arrive unformatted
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(callbacks))
    return callbacks
