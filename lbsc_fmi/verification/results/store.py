"""Durable campaign results: one SQLite row per finished scenario, committed as it completes.

A campaign killed at any moment (even ``kill -9``) loses at most the scenarios in flight; on
restart it skips every key already stored, so nothing is lost or counted twice.
"""

from __future__ import annotations

import json
import sqlite3
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome

__all__ = ["ResultStore", "describe_difference", "outcome_from_dict"]

# what else enters the campaign id (CampaignPlan.identity), and the options that change it
_NOT_DESCRIBED = (
    "the scenario space, base scenario, catalogue, comparison or FMI version "
    "(--campaign, --duration, --catalogue, --no-compare, --fmi-version)"
)


def describe_difference(stored: dict[str, Any] | None, requested: dict[str, Any]) -> str:
    """Which settings differ, stored against requested (``mode: stored 'search', requested
    'statistical'``); when the described ones agree, what else may differ."""
    if stored is None:
        return f"this store does not record its settings; requested {_brief(requested)}"
    old, new = {**_UNSTATED, **stored}, {**_UNSTATED, **requested}
    keys = [*new, *(k for k in old if k not in new)]
    differ = [
        f"{k}: stored {_value(old, k)}, requested {_value(new, k)}"
        for k in keys
        if old.get(k, _MISSING) != new.get(k, _MISSING)
    ]
    if differ:
        return "; ".join(differ)
    return f"{', '.join(requested)} agree ({_brief(requested)}): {_NOT_DESCRIBED} differ"


_MISSING = object()
# what a description without the key means (CampaignPlan.description states it only then)
_UNSTATED = {"engine": "native", "core": "reference"}


def _value(description: dict[str, Any], key: str) -> str:
    return repr(description[key]) if key in description else "(not recorded)"


def _brief(description: dict[str, Any]) -> str:
    return ", ".join(f"{k} {v!r}" for k, v in description.items())


def outcome_from_dict(data: dict[str, Any]) -> ScenarioOutcome:
    data = dict(data)
    data["envelope_violations"] = tuple(data.get("envelope_violations", ()))
    return ScenarioOutcome(**data)


def _parse(text: str) -> dict[str, Any] | None:
    try:
        value = json.loads(text)
    except ValueError:
        return None
    return value if isinstance(value, dict) else None


class ResultStore:
    def __init__(self, path: str | Path, campaign_id: str, description: dict[str, Any]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=60.0)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        with self._db:
            self._db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self._db.execute(
                "CREATE TABLE IF NOT EXISTS outcomes (key TEXT PRIMARY KEY, controller TEXT, idx INTEGER,"
                " status TEXT, outcome TEXT, stored REAL)"
            )
            row = self._db.execute("SELECT value FROM meta WHERE key = 'campaign_id'").fetchone()
            if row is None:
                self._db.execute("INSERT INTO meta VALUES ('campaign_id', ?)", (campaign_id,))
                self._db.execute(
                    "INSERT INTO meta VALUES ('description', ?)", (json.dumps(description),)
                )
            elif row[0] != campaign_id:
                old = self._db.execute(
                    "SELECT value FROM meta WHERE key = 'description'"
                ).fetchone()
                stored = _parse(old[0]) if old else None
                raise ConfigError(
                    f"{self.path}: holds results of a different campaign "
                    f"({describe_difference(stored, description)}); "
                    "choose another --out directory or pass --fresh to discard them"
                )

    def put(self, outcome: ScenarioOutcome) -> bool:
        """Store one outcome; False if its key was already stored (then nothing changes)."""
        with self._db:
            cur = self._db.execute(
                "INSERT OR IGNORE INTO outcomes VALUES (?, ?, ?, ?, ?, ?)",
                (
                    outcome.key,
                    outcome.controller,
                    outcome.index,
                    outcome.status,
                    json.dumps(asdict(outcome)),
                    time.time(),
                ),
            )
        return cur.rowcount == 1

    def keys(self) -> set[str]:
        return {k for (k,) in self._db.execute("SELECT key FROM outcomes")}

    def outcomes(self, controller: str | None = None) -> list[ScenarioOutcome]:
        query = "SELECT outcome FROM outcomes"
        args: tuple[Any, ...] = ()
        if controller is not None:
            query += " WHERE controller = ?"
            args = (controller,)
        query += " ORDER BY idx, stored"
        return [outcome_from_dict(json.loads(text)) for (text,) in self._db.execute(query, args)]

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM outcomes").fetchone()[0])

    @staticmethod
    def tally(path: str | Path, controller: str) -> dict[str, int]:
        """The stored outcomes of ``controller`` by status, read on a connection of its own
        (a progress thread watching the workers' writes)."""
        db = sqlite3.connect(Path(path), timeout=60.0)
        try:
            rows = db.execute(
                "SELECT status, COUNT(*) FROM outcomes WHERE controller = ? GROUP BY status",
                (controller,),
            ).fetchall()
        finally:
            db.close()
        return {str(status): int(n) for status, n in rows}

    def close(self) -> None:
        self._db.close()
