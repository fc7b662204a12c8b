"""Problems written once, symbolically (SymPy): f, g, the barriers, the CLF, the learned
channels' features and the measured-to-state map as expressions; every Lie derivative and
Jacobian derived, and the C of the problem's rows generated for the compiled core and the
native controller FMU (README, "Writing a problem symbolically")."""

from lbsc_fmi.symbolic.model import SymbolicBarrier, SymbolicChannel, SymbolicClf, SymbolicModel
from lbsc_fmi.symbolic.problem import SymbolicProblem

__all__ = ["SymbolicBarrier", "SymbolicChannel", "SymbolicClf", "SymbolicModel", "SymbolicProblem"]
