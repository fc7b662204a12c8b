"""Monitors: a recorded trajectory -> a signed robustness margin per requirement.

``margin >= 0`` holds, ``margin < 0`` is a violation; ``None`` means the requirement does not
apply to this run (e.g. no stability slack to explain CLF departures for an MPC, no CLF row
in a pure safety filter, nothing learned to cover): its verdict in that scenario is N/A.
Every monitor reads the plant's TRUE outputs, never the measurements, and judges them by the
problem's own barriers, CLF and input bounds.

Each monitor is registered once (:data:`MONITORS`), as a :class:`MonitorKind`: its name, the
frozen dataclass of its parameters (the catalogue loads a requirement's monitor-specific keys
into it, see :mod:`lbsc_fmi.verification.requirements.catalogue`) and its function. They come
by family: :mod:`.safety` (barriers), :mod:`.stability` (the CLF), :mod:`.inputs` (input
bounds), :mod:`.timing` (the QP solved, CPU time per step), :mod:`.learning` (GP coverage)
and :mod:`.comfort` (jerk, acceleration, input jumps), :mod:`.temporal` (STL formulas);
:mod:`.registry` collects them.
"""

from lbsc_fmi.verification.requirements.monitors.base import (
    Judged,
    MonitorContext,
    MonitorKind,
    NoParams,
)
from lbsc_fmi.verification.requirements.monitors.registry import MONITORS, margin, worst_time

__all__ = [
    "MONITORS",
    "Judged",
    "MonitorContext",
    "MonitorKind",
    "NoParams",
    "margin",
    "worst_time",
]
