"""Verification, in three layers, each importing only the ones before it:

* :mod:`.requirements`: the catalogue (requirements and envelope assumptions), the monitors
  that measure a requirement's margin on one run, the envelope checks, ride comfort;
* :mod:`.results`: what a campaign found: scenario outcomes, the durable store, the
  statistics and verdicts, the controller comparison, provenance, kept traces, replay files;
* :mod:`.campaign`: running one: options and plan, tasks, executors, the statistical and
  search dispatch, evaluating one scenario, tracing worst cases, assembling the report.
"""
