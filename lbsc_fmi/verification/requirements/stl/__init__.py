"""Signal Temporal Logic on a recorded run: formulas parsed by RTAMT into a typed tree
(:mod:`.syntax`), their robustness computed on the record's samples (:mod:`.robustness`)."""

from lbsc_fmi.verification.requirements.stl.robustness import Robustness
from lbsc_fmi.verification.requirements.stl.syntax import (
    StlError,
    parse_formula,
    signals_of,
)

__all__ = ["Robustness", "StlError", "parse_formula", "signals_of"]
