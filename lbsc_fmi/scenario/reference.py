"""The reference input u_ref a scenario gives the controllers' QP, as scenario data.

Every QP controller minimizes ``1/2 (u - u_ref)' H (u - u_ref)`` plus its slacks' cost: with
u_ref = 0 (``kind = "none"``, the default) that is the paper's min-norm input; with the user's
own command as u_ref it is a safety filter that changes that command only as much as the
rows require. u_ref comes from one of

* ``problem``: a function of the measurements the problem declares, by ``name`` (ACC:
  ``rolling_resistance``, the nominal F_r(v) of CBF-CLF-Helper's demo);
* ``signal``: per controlled input a :class:`~lbsc_fmi.scenario.signals.Signal` of time
  (constant, segments, sine, table, or a CSV file's column), held over each control period;
* ``fmu``: a nominal controller FMU in the loop (co-simulation, FMI 2.0 or 3.0): its inputs
  set from the measurements by name (``inputs``: FMU input -> measurement), its outputs the
  reference of each controlled input (``outputs``: controlled input -> FMU output),
  ``parameters`` its start values. ``path`` is relative to the scenario file.

How the master steps the nominal FMU: :mod:`lbsc_fmi.binding.reference`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from lbsc_fmi.scenario.signals import Signal
from lbsc_fmi.schema import spec

__all__ = ["REFERENCE_KINDS", "ReferenceInput"]

ReferenceKind = Literal["none", "problem", "signal", "fmu"]
REFERENCE_KINDS: tuple[str, ...] = ("none", "problem", "signal", "fmu")


@dataclass(frozen=True)
class ReferenceInput:
    """Where u_ref comes from (module docstring); which keys apply depends on ``kind``."""

    kind: ReferenceKind = "none"
    name: str | None = spec(None, doc="kind problem: the function the problem declares")
    signals: dict[str, Signal] = dataclasses.field(default_factory=dict)
    path: str | None = spec(None, doc="kind fmu: the nominal controller FMU")
    inputs: dict[str, str] = dataclasses.field(default_factory=dict)
    outputs: dict[str, str] = dataclasses.field(default_factory=dict)
    parameters: dict[str, float] = dataclasses.field(default_factory=dict)

    @property
    def active(self) -> bool:
        return self.kind != "none"

    def problems(self) -> list[str]:
        """What is wrong regardless of the problem (names are checked by the binding)."""
        keys = {
            "name": self.name is not None,
            "signals": bool(self.signals),
            "path": self.path is not None,
            "inputs": bool(self.inputs),
            "outputs": bool(self.outputs),
            "parameters": bool(self.parameters),
        }
        wanted = {
            "none": (),
            "problem": ("name",),
            "signal": ("signals",),
            "fmu": ("path", "outputs"),
        }[self.kind]
        allowed = {"fmu": {"path", "inputs", "outputs", "parameters"}}.get(self.kind, set(wanted))
        out = [f"{key} is required for kind {self.kind!r}" for key in wanted if not keys[key]]
        out += [
            f"{key} does not apply to kind {self.kind!r}"
            for key, given in keys.items()
            if given and key not in allowed
        ]
        return out
