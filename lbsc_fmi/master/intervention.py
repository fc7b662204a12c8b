"""How much a run's controller departed from the scenario's reference input u_ref, per
controlled input: part of the run summary (:mod:`lbsc_fmi.master.summary`, the JSON key
``intervention``; only for a scenario with an active ``reference_input``).

The figures of an input come from the record's ``intervention_<input>`` column (u - u_ref of
the decision at t_k; not the input column, which a Jacobi-coupled record holds one step late):

* ``active_fraction``: the share of the steps with ``|u - u_ref| > tolerance``, where
  ``tolerance = 1e-9 * (u_max - u_min)`` (:data:`ACTIVE_TOLERANCE` times the input's range;
  for an input without two finite bounds, times the largest |u_ref| of the run, at least 1);
* ``mean_abs`` and ``max_abs`` of |u - u_ref| over the steps, in the input's ``unit``;
* ``t_max``: the time of the (first) step with the largest |u - u_ref| (None: the filter
  never acted, no step is active).

The steps are those with a finite ``intervention_<input>`` (``steps``; ``active_steps`` of
them active)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.control.problem import ControlProblem
from lbsc_fmi.master.record import Trajectory

__all__ = [
    "ACTIVE_TOLERANCE",
    "InputIntervention",
    "Intervention",
    "input_intervention",
    "run_intervention",
]

#: A step counts as an intervention when |u - u_ref| exceeds this times the input's range.
ACTIVE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class InputIntervention:
    """How much one controlled input departed from its reference (module docstring)."""

    unit: str  # the input's unit ("" when the binding gives none)
    tolerance: float  # |u - u_ref| above this counts as an intervention
    steps: int  # the steps with a finite u - u_ref
    active_steps: int  # those with |u - u_ref| > tolerance
    active_fraction: float | None  # active_steps / steps (None: no step)
    mean_abs: float | None  # mean |u - u_ref| over the steps, in ``unit``
    max_abs: float | None  # the largest |u - u_ref|, in ``unit``
    t_max: float | None  # when it is attained [s] (None: no active step)

    def to_dict(self) -> dict[str, Any]:
        return {
            "unit": self.unit,
            "tolerance": self.tolerance,
            "steps": self.steps,
            "active_steps": self.active_steps,
            "active_fraction": self.active_fraction,
            "mean_abs": self.mean_abs,
            "max_abs": self.max_abs,
            "t_max": self.t_max,
        }


@dataclass(frozen=True)
class Intervention:
    """The controller against the scenario's reference input: per controlled input."""

    reference_input: str  # the reference's kind: problem, signal or fmu
    inputs: dict[str, InputIntervention]

    def to_dict(self) -> dict[str, Any]:
        return {
            "reference_input": self.reference_input,
            "inputs": {name: i.to_dict() for name, i in self.inputs.items()},
        }


def input_intervention(
    t: np.ndarray, change: np.ndarray, u_min: float, u_max: float, u_ref: np.ndarray, unit: str
) -> InputIntervention:
    """The figures of one input from its record: the times ``t``, ``change`` = u - u_ref per
    step, its bounds and ``u_ref`` (for the tolerance of an input without two finite bounds;
    the rule: module docstring)."""
    change = np.asarray(change, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[: len(change)]
    span = float(u_max) - float(u_min)
    if not (np.isfinite(span) and span > 0.0):
        refs = np.abs(np.asarray(u_ref, dtype=np.float64))
        refs = refs[np.isfinite(refs)]
        span = max(float(refs.max()) if refs.size else 0.0, 1.0)
    tolerance = ACTIVE_TOLERANCE * span
    ok = np.isfinite(change)
    size = np.abs(change[ok])
    if not size.size:
        return InputIntervention(unit, tolerance, 0, 0, None, None, None, None)
    active = int(np.sum(size > tolerance))
    k = int(np.argmax(size))
    return InputIntervention(
        unit=unit,
        tolerance=tolerance,
        steps=int(size.size),
        active_steps=active,
        active_fraction=active / size.size,
        mean_abs=float(np.mean(size)),
        max_abs=float(size[k]),
        t_max=float(t[ok][k]) if active else None,
    )


def run_intervention(
    binding: ProblemBinding, scenario: Any, control: ControlProblem, traj: Trajectory
) -> Intervention | None:
    """The departure from u_ref per controlled input (None: the scenario has no reference
    input, or the record has no ``intervention_<input>`` column: made before there was one)."""
    reference = getattr(scenario, "reference_input", None)
    if reference is None or not reference.active:
        return None
    units = {u.name: u.unit or "" for u in binding.inputs}
    inputs = {}
    for j, name in enumerate(control.input_names):
        column, ref = f"intervention_{name}", f"u_ref_{name}"
        if column not in traj.index:
            return None
        u_ref = traj[ref] if ref in traj.index else np.zeros(traj.n)
        inputs[name] = input_intervention(
            traj["time"],
            traj[column],
            float(control.u_min[j]),
            float(control.u_max[j]),
            u_ref,
            units.get(name, ""),
        )
    return Intervention(str(reference.kind), inputs)
