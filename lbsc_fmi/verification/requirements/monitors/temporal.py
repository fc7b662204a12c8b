"""Signal Temporal Logic: ``monitor = "stl"`` with ``formula = "..."`` over the run's named
signals; the margin is the formula's robustness at t = 0 (see
:mod:`lbsc_fmi.verification.requirements.stl` for the semantics).

The signals a formula may read: every column of the record but the time and the measured
compute times (the plant's true outputs by their FMU names, the exogenous and the controller's
inputs, each barrier and V as the controller computed them, the slacks, the GP's mu, sigma and
the true model error per channel, the QP status), and ``true_<barrier>`` and ``true_<V>``:
each barrier and the CLF on the true state (what the barrier and CLF monitors judge).

A formula that looks further ahead than the run lasts does not apply to it (margin None).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.master.truth import clf_values
from lbsc_fmi.record.schema import TIMING_COLUMNS, RecordSchema
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements.monitors.base import MonitorContext, MonitorKind
from lbsc_fmi.verification.requirements.stl import (
    Robustness,
    StlError,
    parse_formula,
    signals_of,
)
from lbsc_fmi.verification.requirements.stl.syntax import Node

__all__ = ["KINDS", "StlParams", "robustness", "signal_names"]


@dataclass(frozen=True)
class StlParams:
    formula: str = spec(
        doc="an STL formula (RTAMT's syntax) over the run's signals; bounds in seconds"
    )


_NAMES: dict[int, tuple[ProblemBinding, tuple[str, ...], float]] = {}


def _problem_names(binding: ProblemBinding) -> tuple[tuple[str, ...], float]:
    """The signals and the record's period of the problem's own scenario (its control
    problem names the barriers, the CLF and the channels)."""
    known = _NAMES.get(id(binding))
    if known is None or known[0] is not binding:
        scenario = binding.load_scenario()
        problem = binding.control_problem(scenario)
        columns = RecordSchema.of(binding, problem).columns
        recorded = [c for c in columns if c != "time" and c not in TIMING_COLUMNS]
        truth = [f"true_{b.name}" for b in problem.barriers] + [f"true_{problem.clf.name}"]
        known = (binding, tuple(dict.fromkeys(recorded + truth)), scenario.control_period)
        _NAMES[id(binding)] = known
    return known[1], known[2]


def signal_names(binding: ProblemBinding) -> tuple[str, ...]:
    """The signals a formula of this problem may read."""
    return _problem_names(binding)[0]


def _tree(p: StlParams, binding: ProblemBinding) -> Node:
    return parse_formula(p.formula, signal_names(binding))


def _validate(p: StlParams, binding: ProblemBinding) -> list[str]:
    """Syntax and signals; the bounds against the period of the problem's own scenario (a
    scenario with another period is checked when it runs)."""
    try:
        tree = _tree(p, binding)
        Robustness(tree, {}, _problem_names(binding)[1], 0).ahead()
    except StlError as exc:
        return [f"formula: {exc}"]
    return []


def robustness(p: StlParams, ctx: MonitorContext) -> Robustness:
    """The formula's robustness on the run (``.signal(tree)``: over time)."""
    tree = _tree(p, ctx.binding)
    traj = ctx.trajectory
    signals: dict[str, np.ndarray] = {}
    for name in signals_of(tree):
        if name in traj.index:
            signals[name] = traj[name]
        elif name.startswith("true_") and name[5:] in ctx.barriers:
            signals[name] = ctx.barriers[name[5:]]
        else:  # true_<V>
            signals[name] = clf_values(ctx.binding, ctx.problem, traj)
    return Robustness(tree, signals, ctx.scenario.control_period, traj.n)


def _decided(p: StlParams, ctx: MonitorContext) -> Robustness | None:
    """The robustness, or None where the formula looks further ahead than the run lasts."""
    rob = robustness(p, ctx)
    return rob if rob.ahead() < rob.n else None


def _stl(p: StlParams, ctx: MonitorContext) -> float | None:
    rob = _decided(p, ctx)
    if rob is None:
        return None
    if math.isnan(rob.at_start):  # never a margin: a NaN compares as no violation
        raise StlError(
            f"{ctx.requirement}: the robustness at t = 0 is undefined (NaN): the formula "
            "subtracts two infinities (iff, xor or arithmetic on empty windows)"
        )
    return rob.at_start


def _stl_time(p: StlParams, ctx: MonitorContext) -> float | None:
    rob = _decided(p, ctx)
    return None if rob is None else float(ctx.trajectory["time"][rob.decided_at()])


KINDS = (
    MonitorKind(
        "stl",
        StlParams,
        _stl,
        "robustness of an STL formula at t = 0 (RTAMT's discrete-time semantics)",
        _stl_time,
        traced=True,
        validate=_validate,
    ),
)
