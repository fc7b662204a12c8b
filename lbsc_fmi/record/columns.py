"""The vocabulary of the record's one column table (:data:`lbsc_fmi.record.schema.TABLE`).

A :class:`ColumnGroup` is a run of columns named from the problem (one per barrier, per
learned channel, ...); each :class:`ColumnKind` in it says how a column's name is formed from
its label, where a step's value comes from (a field of the controller's
:class:`~lbsc_fmi.control.base.Decision` or the step's measured wall-clock or CPU time, times a
scale; or the master fills it), whether it is integer-typed, whether the exported controller
FMU outputs it and whether it is a measured compute time. A group with several kinds
interleaves them per label: per channel ``mu_<ch>, sigma_<ch>, error_<ch>``.

:func:`lay_out` turns a table into column names and, per kind, the index or (strided) slice
that holds its columns: the record keeps every kind, the exported controller's diagnostic
outputs the exported ones, in the same order. :func:`fill` writes a run's decisions into the
record column by column; :func:`values_at` gives one step's values, as the exported controller
outputs them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from operator import attrgetter
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.base import Decision

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding
    from lbsc_fmi.control.problem import ControlProblem

__all__ = [
    "STEP_CPU",
    "STEP_WALL",
    "ColumnGroup",
    "ColumnKind",
    "Layout",
    "ProblemNames",
    "Table",
    "fill",
    "lay_out",
    "values_at",
]

FloatArray = NDArray[np.float64]

#: The step's measured times (s) a column can hold, besides the fields of the Decision: the
#: wall-clock and the CPU time of the controller's step.
STEP_WALL, STEP_CPU = "step_wall", "step_cpu"
_SOURCES = frozenset(
    {STEP_WALL, STEP_CPU, "intervention", *(f.name for f in dataclasses.fields(Decision))}
)


@dataclass(frozen=True)
class ProblemNames:
    """The names the record's column names are formed from. The controller's side (barriers,
    the CLF, the channels) is all the exported controller's diagnostics need."""

    barriers: tuple[str, ...]
    clf: str
    channels: tuple[str, ...]
    outputs: tuple[str, ...] = ()  # the binding's measurements
    exogenous: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()

    @classmethod
    def of(cls, binding: ProblemBinding, problem: ControlProblem) -> ProblemNames:
        return cls(
            barriers=tuple(b.name for b in problem.barriers),
            clf=problem.clf.name,
            channels=tuple(problem.channel_names),
            outputs=tuple(binding.measurement_names),
            exogenous=tuple(binding.exogenous_names),
            inputs=tuple(problem.input_names),
        )


@dataclass(frozen=True)
class ColumnKind:
    """One kind of column of a group: one column per label of the group."""

    key: str  # what the record schema calls these columns: ``schema.mu``
    name: str = "{}"  # a column's name from its label (``str.format``)
    # a Decision field, STEP_WALL or STEP_CPU (a number, or one per label); None: the master
    # fills the column (the time, the plant's side, the true model error)
    source: str | None = None
    scale: float | None = None  # the value times this (s -> µs: 1e6)
    exported: bool = False  # the exported controller FMU outputs it as a diagnostic
    integer: bool = False  # an Integer FMU variable (a float in the record)
    timing: bool = False  # a measured compute time: differs from run to run by nature

    def __post_init__(self) -> None:
        if self.source is not None and self.source not in _SOURCES:
            raise ValueError(f"column kind {self.key!r}: no Decision field {self.source!r}")
        if self.exported and self.source is None:
            raise ValueError(f"column kind {self.key!r}: exported, so it needs a source")


@dataclass(frozen=True)
class ColumnGroup:
    labels: Callable[[ProblemNames], tuple[str, ...]]
    kinds: tuple[ColumnKind, ...]  # interleaved per label, in this order
    scalar: bool = False  # exactly one label: the schema holds an index, not a slice


Table = Sequence[ColumnGroup]


@dataclass(frozen=True)
class Layout:
    """Column names and where each kind's columns are, for one problem."""

    names: tuple[str, ...]
    where: Mapping[str, int | slice]  # kind key -> index (scalar group) or slice
    kinds: tuple[ColumnKind, ...]  # the kinds laid out, in table order

    @cached_property
    def decided(self) -> tuple[tuple[str, float | None, int | slice], ...]:
        """Per kind the controller's step gives: its source, scale and where it goes."""
        return tuple(
            (k.source, k.scale, self.where[k.key]) for k in self.kinds if k.source is not None
        )

    @cached_property
    def integer(self) -> tuple[str, ...]:
        """The integer-typed columns, in column order."""
        return self._names_of(lambda k: k.integer)

    @cached_property
    def timing(self) -> tuple[str, ...]:
        """The measured compute times, in column order."""
        return self._names_of(lambda k: k.timing)

    def _names_of(self, which: Callable[[ColumnKind], bool]) -> tuple[str, ...]:
        chosen = [False] * len(self.names)
        for kind in self.kinds:
            if which(kind):
                at = self.where[kind.key]
                for j in range(len(self.names))[at] if isinstance(at, slice) else (at,):
                    chosen[j] = True
        return tuple(n for n, c in zip(self.names, chosen, strict=True) if c)


def lay_out(
    table: Table, names: ProblemNames, keep: Callable[[ColumnKind], bool] = lambda _: True
) -> Layout:
    """The columns of ``table``'s kinds that ``keep`` accepts, in table order."""
    columns: list[str] = []
    where: dict[str, int | slice] = {}
    kept: list[ColumnKind] = []
    for group in table:
        kinds = [k for k in group.kinds if keep(k)]
        if not kinds:
            continue
        labels = group.labels(names)
        if group.scalar and len(labels) != 1:
            raise ValueError(f"a scalar column group has one label, got {labels}")
        start, width = len(columns), len(kinds)
        columns.extend(kind.name.format(label) for label in labels for kind in kinds)
        for j, kind in enumerate(kinds):
            if kind.key in where:
                raise ValueError(f"column kind {kind.key!r} occurs twice in the table")
            if group.scalar:
                where[kind.key] = start + j
            elif width == 1:
                where[kind.key] = slice(start, len(columns))
            else:
                where[kind.key] = slice(start + j, len(columns), width)
            kept.append(kind)
    return Layout(tuple(columns), where, tuple(kept))


def fill(
    data: FloatArray,
    layout: Layout,
    decisions: Sequence[Decision],
    walls: Sequence[float],
    cpus: Sequence[float],
) -> None:
    """Row k of ``data``'s decided columns from ``decisions[k]`` and step k's measured
    times (s), column by column (a pass in C per column, no Python call per step)."""
    measured = {STEP_WALL: walls, STEP_CPU: cpus}
    for source, scale, where in layout.decided:
        values: Any = (
            measured[source] if source in measured else [*map(attrgetter(source), decisions)]
        )
        data[:, where] = values if scale is None else np.multiply(values, scale)


def values_at(layout: Layout, decision: Decision, wall: float, cpu: float) -> FloatArray:
    """One step's decided columns, in ``layout``'s order (the row :func:`fill` writes)."""
    out = np.empty(len(layout.names))
    measured = {STEP_WALL: wall, STEP_CPU: cpu}
    for source, scale, where in layout.decided:
        value = measured[source] if source in measured else getattr(decision, source)
        out[where] = value if scale is None else np.multiply(value, scale)
    return out
