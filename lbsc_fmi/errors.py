"""The exception hierarchy: one root, each subclass also inherits the matching builtin."""

from __future__ import annotations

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
]


class LbscError(Exception):
    """Root of every error raised by lbsc-fmi."""


class ConfigError(LbscError, ValueError):
    """A scenario, catalogue, campaign or parameter value is invalid; the message names it."""


class BuildError(LbscError, RuntimeError):
    """The plant FMU could not be built from its C sources."""


class FmuError(LbscError, RuntimeError):
    """Base of the problems with loading or running an FMU."""


class FmuFileError(FmuError):
    """The file is not a loadable FMU (not a zip, no or broken modelDescription.xml,
    no binary for this platform, unsupported FMI version)."""


class FmuVariableError(FmuError, LookupError):
    """A variable the caller asked for is not in the FMU."""


class FmuStepError(FmuError):
    """An FMI call during simulation returned Discard, Error or Fatal."""


class NonFiniteOutputError(FmuError, ArithmeticError):
    """The FMU returned NaN or an infinite value."""


class SolverError(LbscError, ArithmeticError):
    """A numerical solver (QP, GP factorization) failed."""
