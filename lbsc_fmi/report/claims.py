"""The claims table of the reproduction report: one row per claim a problem checks (what is
claimed, whether this run reproduces it, the numbers, and for one that does not reproduce
the reason measured), and the one-line summary the report and the console both print."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["ClaimRow", "claim_rows", "claims_summary"]


@dataclass(frozen=True)
class ClaimRow:
    claim: str
    reproduced: bool | None  # None: measured, not judged (e.g. compute time)
    evidence: str
    reason: str = ""  # why it does not reproduce: the measured facts, what the source leaves open


def claim_rows(claims: Sequence[Mapping[str, Any]]) -> list[ClaimRow]:
    return [
        ClaimRow(
            claim=str(c.get("claim", "")),
            reproduced=c.get("reproduced") if isinstance(c.get("reproduced"), bool) else None,
            evidence=str(c.get("evidence", "")),
            reason=str(c.get("reason") or ""),
        )
        for c in claims
    ]


def claims_summary(claims: Sequence[Mapping[str, Any]]) -> str:
    """``k of n claims reproduced`` (n: the claims judged), with the rest counted."""
    rows = claim_rows(claims)
    judged = [r for r in rows if r.reproduced is not None]
    k = sum(1 for r in judged if r.reproduced)
    text = f"{k} of {len(judged)} claims reproduced"
    parts = []
    if len(judged) - k:
        parts.append(f"{len(judged) - k} not reproduced")
    measured = len(rows) - len(judged)
    if measured:
        parts.append(f"{measured} measured, not judged")
    return f"{text} ({'; '.join(parts)})" if parts else text
