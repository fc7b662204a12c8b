"""Which implementation runs a controller's per-step work: the compiled core or the reference.

``compiled`` (the default when it is built): the sliding-window GP, the scalar lexicographic
QP, the built-in problems' constraint assembly and the plant's per-step FMI calls in C
extension modules built at install time. ``reference``: the NumPy / pure-Python
implementation, kept as the reference the compiled one is tested against
(tests/test_core_agreement.py). Both give the same decisions to the stated tolerances.
"""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

from lbsc_fmi.errors import ConfigError

__all__ = ["CORES", "compiled_available", "missing_extensions", "resolve_core"]

CORES = ("compiled", "reference")


def _problem_kernels() -> tuple[str, ...]:
    """The built-in problems' compiled kernels: one per ``lbsc_fmi/problems/<name>/_ckernel.c``
    (setup.py builds each such file; found here the same way, not listed)."""
    spec = importlib.util.find_spec("lbsc_fmi.problems")  # found, not imported
    roots = [Path(p) for p in (spec.submodule_search_locations or ())] if spec else []
    sources = sorted(source for root in roots for source in root.glob("*/_ckernel.c"))
    return tuple(f"lbsc_fmi.problems.{source.parent.name}._ckernel" for source in sources)


#: The extension modules the compiled core is made of (setup.py builds them).
EXTENSIONS = (
    "lbsc_fmi.control.gp._cwindow",
    "lbsc_fmi.control.qp._cscalar",
    *_problem_kernels(),
    "lbsc_fmi.problems._loaded_kernel",  # a symbolic problem's generated kernel
    "lbsc_fmi.plant._cstep",
)


def missing_extensions() -> list[str]:
    """The compiled core's extension modules that do not import here (empty: all built)."""
    missing = []
    for name in EXTENSIONS:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    return missing


def compiled_available() -> bool:
    return not missing_extensions()


def resolve_core(core: str | None) -> str:
    """``core`` checked (None: ``compiled`` when it is built, else ``reference``)."""
    if core is None:
        return "compiled" if compiled_available() else "reference"
    if core not in CORES:
        raise ConfigError(f"core: {core!r} is not one of {', '.join(CORES)}")
    if core == "compiled" and (missing := missing_extensions()):
        raise ConfigError(
            f"core: the compiled core is not built here (cannot import {', '.join(missing)}); "
            "reinstall lbsc-fmi with a C compiler (pip install .), or use --core reference"
        )
    return core
