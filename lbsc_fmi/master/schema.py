"""The per-step record's layout for one problem: named column groups, built in one place.

Row k holds the time, the plant's true outputs (the binding's measurements), the exogenous
inputs, the controller's inputs, each barrier value and V as the controller computed them,
the slacks and the safety residual, per learned channel the GP mean, sigma and the true model
error, the QP status and the step's compute times. Every user of the record asks this schema
for a group by name (``schema.inputs`` is a slice, ``schema.qp_status`` an index).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding
    from lbsc_fmi.control.problem import ControlProblem

__all__ = ["TIMING_COLUMNS", "RecordSchema"]

#: Columns that hold measured compute times: they differ from run to run by nature.
TIMING_COLUMNS = ("step_time_us", "step_cpu_us", "qp_time_us")


@dataclass(frozen=True)
class RecordSchema:
    columns: tuple[str, ...]
    outputs: slice
    exogenous: slice
    inputs: slice
    barriers: slice
    clf: int
    slack_safety: int
    slack_stability: int
    safety_residual: int
    mu: slice  # strided: one column per learned channel
    sigma: slice
    error: slice
    qp_status: int
    step_time: int
    step_cpu: int
    qp_time: int
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    barrier_names: tuple[str, ...]
    channel_names: tuple[str, ...]

    @classmethod
    def of(cls, binding: ProblemBinding, problem: ControlProblem) -> RecordSchema:
        outputs = binding.measurement_names
        channels = tuple(problem.channel_names)
        barriers = tuple(b.name for b in problem.barriers)
        columns: list[str] = ["time"]

        def group(names: tuple[str, ...]) -> slice:
            start = len(columns)
            columns.extend(names)
            return slice(start, len(columns))

        def single(name: str) -> int:
            columns.append(name)
            return len(columns) - 1

        out_s, exo_s = group(outputs), group(binding.exogenous_names)
        in_s, bar_s = group(tuple(problem.input_names)), group(barriers)
        clf, s_safe, s_stab, resid = (
            single(problem.clf.name),
            single("slack_safety"),
            single("slack_stability"),
            single("safety_residual"),
        )
        per_channel = group(
            tuple(f"{kind}_{ch}" for ch in channels for kind in ("mu", "sigma", "error"))
        )
        first, stop = per_channel.start, per_channel.stop
        status, step_time, step_cpu, qp_time = (single(n) for n in ("qp_status", *TIMING_COLUMNS))
        return cls(
            columns=tuple(columns),
            outputs=out_s,
            exogenous=exo_s,
            inputs=in_s,
            barriers=bar_s,
            clf=clf,
            slack_safety=s_safe,
            slack_stability=s_stab,
            safety_residual=resid,
            mu=slice(first, stop, 3),
            sigma=slice(first + 1, stop, 3),
            error=slice(first + 2, stop, 3),
            qp_status=status,
            step_time=step_time,
            step_cpu=step_cpu,
            qp_time=qp_time,
            output_names=outputs,
            input_names=tuple(problem.input_names),
            barrier_names=barriers,
            channel_names=channels,
        )
