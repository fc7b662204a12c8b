"""The exported loop in other co-simulation engines (libcosim, FMPy's SSP runner), recorded like a
native run: above both the master (whose record it fills) and the export (whose archive it
runs); neither of those two imports the other."""

from lbsc_fmi.engines.run import EngineObservation, record_observation, run_in_engine

__all__ = ["EngineObservation", "record_observation", "run_in_engine"]
