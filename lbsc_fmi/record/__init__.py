"""The per-step record's columns, from one table: the master fills them after a run, the
exported controller FMU outputs the ones the controller computes (so neither imports the
other to agree on them)."""

from lbsc_fmi.record.schema import TABLE, TIMING_COLUMNS, RecordSchema, diagnostics_layout

__all__ = ["TABLE", "TIMING_COLUMNS", "RecordSchema", "diagnostics_layout"]
