"""How the native master reproduces a co-simulation engine's run of the exported loop.

Both engines lbsc-fmi exports to are Jacobi (every FMU steps in parallel; the plant runs step
k with the decision of step k-1), and each has one more documented difference from a plain
Jacobi master, measured and pinned in tests/test_engines.py:

* libcosim keeps time on an integer nanosecond grid and hands each FMU ``t_k+1 - t_k`` as a
  double, a few ulp off h (``clock="nanoseconds"``);
* FMPy's SSP runner sets every connector to 0 before its loop, so the plant's first step runs
  with every input 0 (``zero_first_inputs``).

``--engine-emulation libcosim|fmpy-ssp`` (simulate, compare, verify) runs the native master so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["EMULATIONS", "Emulation", "emulation_of"]


@dataclass(frozen=True)
class Emulation:
    """The run_episode keywords that reproduce ``engine``'s run."""

    engine: str
    clock: str = "exact"  # "nanoseconds": libcosim's integer clock
    zero_first_inputs: bool = False  # FMPy: step 0 with every plant input at 0

    def master_keywords(self) -> dict[str, Any]:
        return {
            "coupling": "jacobi",
            "clock": self.clock,
            "zero_first_inputs": self.zero_first_inputs,
        }


#: The engines the native master can emulate, by name.
EMULATIONS: dict[str, Emulation] = {
    "libcosim": Emulation("libcosim", clock="nanoseconds"),
    "fmpy-ssp": Emulation("fmpy-ssp", zero_first_inputs=True),
}


def emulation_of(engine: str | None) -> Emulation | None:
    """The emulation of ``engine`` (None or "native": none); ConfigError for another name."""
    from lbsc_fmi.errors import ConfigError

    if engine in (None, "native"):
        return None
    if engine not in EMULATIONS:
        raise ConfigError(f"engine emulation: {engine!r} is not one of {', '.join(EMULATIONS)}")
    return EMULATIONS[engine]
