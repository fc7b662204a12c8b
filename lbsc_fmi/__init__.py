"""lbsc-fmi: learning-based safety-stability-driven control around a real FMU plant."""

from __future__ import annotations

from lbsc_fmi.errors import (
    BuildError,
    ConfigError,
    FmuError,
    FmuFileError,
    FmuStepError,
    FmuVariableError,
    LbscError,
    NonFiniteOutputError,
    SolverError,
)


def _build_version() -> str:
    """The version setuptools-scm recorded at build time (the version file, else the installed
    metadata); "0+unknown" for a source tree that was never built."""
    try:
        from lbsc_fmi._version import version

        return str(version)
    except ImportError:
        import importlib.metadata

        try:
            return importlib.metadata.version("lbsc-fmi")
        except importlib.metadata.PackageNotFoundError:
            return "0+unknown"


__version__ = _build_version()

__all__ = [
    "BuildError",
    "ConfigError",
    "FmuError",
    "FmuFileError",
    "FmuStepError",
    "FmuVariableError",
    "LbscError",
    "NonFiniteOutputError",
    "SolverError",
    "__version__",
]
