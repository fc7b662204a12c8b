"""The provenance side of ``report diff``: which fields of two campaigns' summary.json name
the evidence (the controller, problem, catalogue, code, FMU, engine, ...) and which are
context (machine, command, workers), and the differences between them."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["ProvenanceChange", "provenance_changes"]

# Provenance fields that name the evidence itself (shown first): which controller on which
# problem, catalogue, campaign and mode, run by which code, FMU, engine, core and coupling, with
# which packages and seeds; everything else that differs (machine, numerics platform, command,
# workers, scheduler, the number of examples) is context. The date always differs: left out.
_EVIDENCE = (
    "controller",
    "problem",  # and problem_source
    "campaign",
    "mode",
    "catalogue_sha256",
    "code_version",
    "code.",
    "fmu.",
    "coupling",
    "engine",  # and engine_emulation
    "core",
    "episode_duration_s",
    "packages.",
    "seeds.",
)
_IGNORED = ("date_utc",)
# what identifies the evidence but summary.json keeps beside the provenance, not in it
# (the controller always; the others also in the provenance of newer campaigns)
_TOP_LEVEL = ("controller", "mode", "coupling", "engine", "engine_emulation")
# what a campaign from before the provenance recorded it ran under
_ABSENT = {"coupling": "gauss-seidel", "engine": "native"}


@dataclass(frozen=True)
class ProvenanceChange:
    field: str  # dotted path in the provenance, e.g. "fmu.sha256", "packages.numpy"
    old: Any  # None: absent on that side
    new: Any
    evidence: bool  # code, FMU, coupling, engine, catalogue, packages, seeds (else: context)


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    if isinstance(value, list):  # seeds of parallel searches: compared as one value
        if value and all(isinstance(v, Mapping) for v in value):  # records (BLAS libraries):
            return {prefix[:-1]: json.dumps(sorted(json.dumps(v, sort_keys=True) for v in value))}
        return {prefix[:-1]: json.dumps(value)}
    return {prefix[:-1]: value}


def _identity(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The summary's provenance, flattened, with the controller (and mode, coupling, engine
    when the provenance does not record them) from the summary's top level."""
    recorded = summary.get("provenance") or {}
    flat = {**_ABSENT, **_flatten(recorded)}
    for key in _TOP_LEVEL:
        if key in summary and key not in recorded:
            flat[key] = summary[key]
    return flat


def provenance_changes(
    old: Mapping[str, Any], new: Mapping[str, Any]
) -> tuple[ProvenanceChange, ...]:
    """Differences between two summaries' identities (:func:`_identity`)."""
    a, b = _identity(old), _identity(new)
    changes = [
        ProvenanceChange(
            field=k,
            old=a.get(k),
            new=b.get(k),
            evidence=k.startswith(_EVIDENCE),
        )
        for k in sorted(a.keys() | b.keys())
        if k not in _IGNORED and a.get(k) != b.get(k)
    ]
    return tuple(sorted(changes, key=lambda c: not c.evidence))  # stable: evidence first
