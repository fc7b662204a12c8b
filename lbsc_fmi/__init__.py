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

__version__ = "0.1.0"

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
