"""The per-step record's layout for one problem, from the one column table (:data:`TABLE`).

Row k holds the time, the plant's true outputs (the binding's measurements), the exogenous
inputs, the controller's inputs, each barrier value and V as the controller computed them,
the slacks and the safety residual, per input the reference input u_ref and the decision's
departure from it (``intervention_<input>`` = u - u_ref), whether the stability slack was
traded against the input cost, per learned channel the GP mean, sigma and the true model
error, the QP status and the step's compute times. Every user of the record asks this schema
for a group by name (``schema.inputs`` is a slice, ``schema.qp_status`` an index).

:data:`TABLE` is the only place that says how a controller's
:class:`~lbsc_fmi.control.base.Decision` becomes columns; everything else derives from it: the
record's columns (:class:`RecordSchema`), the master's fill after a run
(:mod:`lbsc_fmi.master.cosim`), the exported controller FMU's diagnostic outputs
(:mod:`lbsc_fmi.export.runtime`), the engines' recorder (:mod:`lbsc_fmi.engines.run`) and
:data:`TIMING_COLUMNS`. A new decision field is a new row here (and a field of the Decision).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from lbsc_fmi.record.columns import (
    STEP_CPU,
    STEP_WALL,
    ColumnGroup,
    ColumnKind,
    Layout,
    ProblemNames,
    Table,
    lay_out,
)

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding
    from lbsc_fmi.control.problem import ControlProblem

__all__ = ["TABLE", "TIMING_COLUMNS", "RecordSchema", "diagnostics_layout"]


def _fixed(name: str) -> Callable[[ProblemNames], tuple[str, ...]]:
    return lambda _: (name,)


def _decided(
    key: str,
    name: str = "{}",
    source: str | None = None,
    *,
    scale: float | None = None,
    integer: bool = False,
    timing: bool = False,
) -> ColumnKind:
    """A kind the controller's step gives (``source``: its Decision field, default ``key``),
    so the exported controller outputs it too."""
    return ColumnKind(
        key, name, source or key, scale, exported=True, integer=integer, timing=timing
    )


def _single(
    name: str,
    key: str | None = None,
    *,
    source: str | None = None,
    scale: float | None = None,
    integer: bool = False,
    timing: bool = False,
) -> ColumnGroup:
    """One column of a fixed name that the controller's step gives."""
    kind = _decided(key or name, source=source, scale=scale, integer=integer, timing=timing)
    return ColumnGroup(_fixed(name), (kind,), scalar=True)


#: The record's columns, in order.
TABLE: tuple[ColumnGroup, ...] = (
    ColumnGroup(_fixed("time"), (ColumnKind("time"),), scalar=True),
    # the plant's side, as the master drove it: true outputs, exogenous and applied inputs
    ColumnGroup(lambda p: p.outputs, (ColumnKind("outputs"),)),
    ColumnGroup(lambda p: p.exogenous, (ColumnKind("exogenous"),)),
    ColumnGroup(lambda p: p.inputs, (ColumnKind("inputs"),)),
    # the controller's decision at t_k
    ColumnGroup(lambda p: p.barriers, (_decided("barriers", source="barrier_values"),)),
    ColumnGroup(lambda p: (p.clf,), (_decided("clf", source="clf_value"),), scalar=True),
    _single("slack_safety"),
    _single("slack_stability"),
    _single("safety_residual"),
    # the reference input (:mod:`lbsc_fmi.scenario.reference`) and how much u departs from it
    ColumnGroup(
        lambda p: p.inputs,
        (_decided("u_ref", "u_ref_{}"), _decided("intervention", "intervention_{}")),
    ),
    _single("stability_traded", integer=True),
    ColumnGroup(
        lambda p: p.channels,
        (
            _decided("mu", "mu_{}"),
            _decided("sigma", "sigma_{}"),
            ColumnKind("error", "error_{}"),  # the true model error: the master computes it
        ),
    ),
    _single("qp_status", integer=True),
    _single("step_time_us", "step_time", source=STEP_WALL, scale=1e6, timing=True),
    _single("step_cpu_us", "step_cpu", source=STEP_CPU, scale=1e6, timing=True),
    _single("qp_time_us", "qp_time", source="qp_time", scale=1e6, timing=True),
)


def diagnostics_layout(names: ProblemNames, table: Table | None = None) -> Layout:
    """The exported controller FMU's diagnostic outputs: the record's columns it computes, in
    record order."""
    return lay_out(TABLE if table is None else table, names, lambda kind: kind.exported)


#: Columns that hold measured compute times: they differ from run to run by nature. (Their
#: names are fixed, not formed from the problem's.)
TIMING_COLUMNS = lay_out(TABLE, ProblemNames((), "", ())).timing


@dataclass(frozen=True)
class RecordSchema:
    """The record's columns for one problem; ``schema.<key>`` is where a kind of
    :data:`TABLE` is (``schema.mu`` a strided slice, ``schema.clf`` an index)."""

    record: Layout
    diagnostics: Layout  # what the exported controller FMU outputs besides the inputs
    names: ProblemNames

    @classmethod
    def of(
        cls, binding: ProblemBinding, problem: ControlProblem, table: Table | None = None
    ) -> RecordSchema:
        table = TABLE if table is None else table
        names = ProblemNames.of(binding, problem)
        return cls(lay_out(table, names), diagnostics_layout(names, table), names)

    def __getattr__(self, key: str) -> int | slice:
        record = self.__dict__.get("record")  # not self.record: unpickling has no fields yet
        if record is None or key not in record.where:
            raise AttributeError(f"{type(self).__name__} has no column group {key!r}")
        where: int | slice = record.where[key]
        return where

    @property
    def columns(self) -> tuple[str, ...]:
        return self.record.names

    @property
    def output_names(self) -> tuple[str, ...]:
        return self.names.outputs

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.names.inputs

    @property
    def barrier_names(self) -> tuple[str, ...]:
        return self.names.barriers

    @property
    def channel_names(self) -> tuple[str, ...]:
        return self.names.channels
