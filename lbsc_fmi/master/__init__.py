"""The co-simulation master: one closed-loop episode of a plant FMU and a controller
(:mod:`.cosim`), the per-step record (:mod:`.record`, laid out by :mod:`lbsc_fmi.record`), the sensor
model, what really happened (:mod:`.truth`) and the run summary (:mod:`.summary`)."""

from __future__ import annotations

from lbsc_fmi.record.schema import TIMING_COLUMNS, RecordSchema

__all__ = ["TIMING_COLUMNS", "RecordSchema"]
