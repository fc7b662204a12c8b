"""What changed between two campaign outputs: ``lbsc-fmi report diff OLD_DIR NEW_DIR``.

Pure first: two summary.json contents -> a :class:`CampaignDiff` (verdict changes per
requirement, the shift of each requirement's worst margin and upper bound, counterexamples new
and vanished by scenario key, provenance differences); then its console text and its
self-contained HTML page."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.report.diff_provenance import ProvenanceChange, provenance_changes
from lbsc_fmi.verification.results.outcomes import Verdict

__all__ = [
    "CHANGE_RULE",
    "CampaignDiff",
    "CounterexampleRef",
    "ProvenanceChange",
    "RequirementChange",
    "diff_campaigns",
    "diff_summaries",
    "format_diff",
    "load_summary",
    "render_diff",
    "write_diff",
]

#: The rule by which a requirement's change is called worse or better (also in the report).
CHANGE_RULE = (
    "A change of verdict between PASS, INCONCLUSIVE or NO COUNTEREXAMPLE, and FAIL decides: "
    "towards FAIL is worse, away from it better. Otherwise (the same verdict, or one of equal "
    "strength) the change is worse when in-envelope violations appear (0 before, more than 0 "
    "now) or their rate k/n grows, or when the worst margin goes from 0 or above to below 0; "
    "better when they vanish or their rate falls, or the worst margin goes from below 0 to 0 or "
    "above; worse wins when both happen. A change to or from N/A is only changed; same means "
    "none of these (the margins may still move)."
)
# worse/better between verdicts; N/A (nothing to judge) is only "changed"
_RANK: dict[str, int] = {
    Verdict.PASS: 0,
    Verdict.NO_COUNTEREXAMPLE: 1,
    Verdict.INCONCLUSIVE: 1,
    Verdict.FAIL: 2,
}


@dataclass(frozen=True)
class RequirementChange:
    """One requirement in either campaign; ``None`` on a side where it does not appear."""

    id: str
    title: str
    margin_unit: str
    old_verdict: str | None
    new_verdict: str | None
    old_worst_margin: float | None
    new_worst_margin: float | None
    old_upper_bound: float | None
    new_upper_bound: float | None
    old_violations: int | None
    new_violations: int | None
    old_n: int | None
    new_n: int | None

    @property
    def status(self) -> str:
        """The requirement's change (:data:`CHANGE_RULE`): added, removed, worse, better,
        changed (to or from N/A, or between verdicts of equal strength with no violation or
        margin signal) or same (the margins may still move)."""
        if self.old_verdict is None:
            return "added"
        if self.new_verdict is None:
            return "removed"
        old, new = _RANK.get(self.old_verdict), _RANK.get(self.new_verdict)
        if old is None or new is None:
            return "same" if self.old_verdict == self.new_verdict else "changed"
        if old != new:
            return "worse" if new > old else "better"
        worse, better = self._signals()
        if worse:
            return "worse"
        if better:
            return "better"
        return "same" if self.old_verdict == self.new_verdict else "changed"

    def _signals(self) -> tuple[list[str], list[str]]:
        """Why the violations and the worst margin make it worse, and why better."""
        worse: list[str] = []
        better: list[str] = []
        k0, k1 = self.old_violations, self.new_violations
        if k0 is not None and k1 is not None:
            counts = (
                f"in-envelope violations {k0}/{_scalar(self.old_n)} -> {k1}/{_scalar(self.new_n)}"
            )
            r0, r1 = _rate(k0, self.old_n), _rate(k1, self.new_n)
            if k0 == 0 and k1 > 0:
                worse.append(counts.replace("violations", "violations appear:", 1))
            elif k0 > 0 and k1 == 0:
                better.append(counts.replace("violations", "violations vanish:", 1))
            elif r0 is not None and r1 is not None and r1 > r0:
                worse.append(counts.replace("violations", "violation rate grows:", 1))
            elif r0 is not None and r1 is not None and r1 < r0:
                better.append(counts.replace("violations", "violation rate falls:", 1))
        m0, m1 = self.old_worst_margin, self.new_worst_margin
        if m0 is not None and m1 is not None:
            margins = f"worst margin {_fmt(m0)} -> {_fmt(m1, self.margin_unit)}"
            if m0 >= 0 > m1:
                worse.append(margins + " (now below 0)")
            elif m0 < 0 <= m1:
                better.append(margins + " (now 0 or above)")
        return worse, better

    @property
    def reasons(self) -> tuple[str, ...]:
        """What made the status worse or better beyond the verdict (empty otherwise)."""
        old, new = _RANK.get(self.old_verdict or ""), _RANK.get(self.new_verdict or "")
        if old is None or new is None or old != new:
            return ()
        worse, better = self._signals()
        return tuple(worse or better) if self.status in ("worse", "better") else ()

    @property
    def verdict_changed(self) -> bool:
        return self.status != "same"

    @property
    def margin_shift(self) -> float | None:
        """New worst margin minus old (negative: closer to, or deeper into, a violation)."""
        return _shift(self.old_worst_margin, self.new_worst_margin)

    @property
    def upper_bound_shift(self) -> float | None:
        """New upper bound on the violation probability minus old."""
        return _shift(self.old_upper_bound, self.new_upper_bound)


@dataclass(frozen=True)
class CounterexampleRef:
    key: str
    name: str
    failed_requirements: tuple[str, ...]
    replay_command: str | None


@dataclass(frozen=True)
class CampaignDiff:
    old_label: str
    new_label: str
    old_title: str
    new_title: str
    old_verdict: str | None
    new_verdict: str | None
    old_counts: dict[str, int]
    new_counts: dict[str, int]
    requirements: tuple[RequirementChange, ...]
    new_counterexamples: tuple[CounterexampleRef, ...]
    vanished_counterexamples: tuple[CounterexampleRef, ...]
    kept_counterexamples: int  # the same scenario key failing in both
    provenance: tuple[ProvenanceChange, ...]

    @property
    def verdict_changes(self) -> tuple[RequirementChange, ...]:
        return tuple(r for r in self.requirements if r.verdict_changed)

    @property
    def regressions(self) -> tuple[RequirementChange, ...]:
        return tuple(r for r in self.requirements if r.status == "worse")


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _count(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _shift(old: float | None, new: float | None) -> float | None:
    return None if old is None or new is None else new - old


def _rate(k: int, n: int | None) -> float | None:
    return k / n if n else None


def _scalar(value: int | None) -> str:
    return "?" if value is None else str(value)


def _requirements(summary: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    return {str(r["id"]): r for r in summary.get("requirements") or [] if "id" in r}


def _counterexamples(summary: Mapping[str, Any]) -> dict[str, CounterexampleRef]:
    out: dict[str, CounterexampleRef] = {}
    for c in summary.get("counterexamples") or []:
        key = str(c.get("key") or c.get("name"))
        out[key] = CounterexampleRef(
            key=key,
            name=str(c.get("name", key)),
            failed_requirements=tuple(c.get("failed_requirements") or ()),
            replay_command=c.get("replay_command"),
        )
    return out


def diff_summaries(
    old: Mapping[str, Any],
    new: Mapping[str, Any],
    *,
    old_label: str = "old",
    new_label: str = "new",
) -> CampaignDiff:
    """Compare two summary.json contents (``campaign_summary``); pure."""
    old_req, new_req = _requirements(old), _requirements(new)
    ids = list(old_req) + [i for i in new_req if i not in old_req]
    requirements = []
    for rid in ids:
        o, n = old_req.get(rid, {}), new_req.get(rid, {})
        requirements.append(
            RequirementChange(
                id=rid,
                title=str(n.get("title") or o.get("title") or ""),
                margin_unit=str(n.get("margin_unit") or o.get("margin_unit") or ""),
                old_verdict=o.get("verdict"),
                new_verdict=n.get("verdict"),
                old_worst_margin=_number(o.get("worst_margin")),
                new_worst_margin=_number(n.get("worst_margin")),
                old_upper_bound=_number(o.get("upper_bound")),
                new_upper_bound=_number(n.get("upper_bound")),
                old_violations=_count(o.get("violations")),
                new_violations=_count(n.get("violations")),
                old_n=_count(o.get("n")),
                new_n=_count(n.get("n")),
            )
        )
    old_cx, new_cx = _counterexamples(old), _counterexamples(new)
    return CampaignDiff(
        old_label=old_label,
        new_label=new_label,
        old_title=str(old.get("title", "")),
        new_title=str(new.get("title", "")),
        old_verdict=old.get("verdict"),
        new_verdict=new.get("verdict"),
        old_counts=dict(old.get("scenarios") or {}),
        new_counts=dict(new.get("scenarios") or {}),
        requirements=tuple(requirements),
        new_counterexamples=tuple(c for k, c in new_cx.items() if k not in old_cx),
        vanished_counterexamples=tuple(c for k, c in old_cx.items() if k not in new_cx),
        kept_counterexamples=len(old_cx.keys() & new_cx.keys()),
        provenance=provenance_changes(old, new),
    )


def load_summary(directory: str | Path) -> dict[str, Any]:
    """A campaign output directory's summary.json (ConfigError naming what is missing)."""
    path = Path(directory) / "summary.json"
    if not path.is_file():
        raise ConfigError(f"{directory}: no summary.json (not a campaign output directory)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not readable JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a summary (a JSON object expected)")
    return data


def diff_campaigns(old_dir: str | Path, new_dir: str | Path) -> CampaignDiff:
    return diff_summaries(
        load_summary(old_dir), load_summary(new_dir), old_label=str(old_dir), new_label=str(new_dir)
    )


def _fmt(value: float | None, unit: str = "") -> str:
    return "n/a" if value is None else f"{value:.4g}{' ' + unit if unit else ''}"


def _signed(value: float | None, unit: str = "") -> str:
    return "n/a" if value is None else f"{value:+.4g}{' ' + unit if unit else ''}"


def _value(value: Any) -> str:
    return "(absent)" if value is None else str(value)


def format_diff(diff: CampaignDiff) -> str:
    """The console summary."""
    lines = [
        f"old: {diff.old_label} ({diff.old_title}): {diff.old_verdict}",
        f"new: {diff.new_label} ({diff.new_title}): {diff.new_verdict}",
        "",
        f"{'requirement':<12} {'old':<13} {'new':<13} {'change':<8} "
        f"{'worst margin old -> new (shift)':<40} {'upper bound old -> new':<24}",
    ]
    for r in diff.requirements:
        margin = (
            f"{_fmt(r.old_worst_margin)} -> {_fmt(r.new_worst_margin, r.margin_unit)}"
            f" ({_signed(r.margin_shift)})"
        )
        upper = f"{_fmt(r.old_upper_bound)} -> {_fmt(r.new_upper_bound)}"
        lines.append(
            f"{r.id:<12} {r.old_verdict or '-':<13} {r.new_verdict or '-':<13} "
            f"{r.status:<8} {margin:<40} {upper:<24}"
        )
        lines.extend(f"{'':<12} {r.status}: {why}" for why in r.reasons)
    lines.append("")
    lines.append(f"worse / better: {CHANGE_RULE}")
    lines.append("")
    lines.append(
        f"counterexamples: {len(diff.new_counterexamples)} new, "
        f"{len(diff.vanished_counterexamples)} vanished, {diff.kept_counterexamples} in both"
    )
    for tag, items in (
        ("new", diff.new_counterexamples),
        ("vanished", diff.vanished_counterexamples),
    ):
        for c in items:
            failed = ", ".join(c.failed_requirements) or "-"
            lines.append(f"  {tag:<8} {c.key} {c.name} ({failed})")
    lines.append("")
    if diff.provenance:
        lines.append("provenance differences:")
        for p in diff.provenance:
            mark = "" if p.evidence else " (context)"
            lines.append(f"  {p.field}{mark}: {_value(p.old)} -> {_value(p.new)}")
    else:
        lines.append("provenance: identical (but for the date)")
    return "\n".join(lines)


def render_diff(diff: CampaignDiff) -> str:
    """The self-contained HTML page (templates/diff.html)."""
    from lbsc_fmi.report.html import _environment

    return (
        _environment()
        .get_template("diff.html")
        .render(
            diff=diff, evidence=[p for p in diff.provenance if p.evidence], change_rule=CHANGE_RULE
        )
    )


def write_diff(diff: CampaignDiff, out_dir: str | Path) -> dict[str, Path]:
    """Write ``diff.html`` and ``diff.txt`` (the console summary) into ``out_dir``."""
    out = Path(out_dir)
    paths = {"html": out / "diff.html", "text": out / "diff.txt"}
    atomic_write_text(paths["text"], format_diff(diff) + "\n")
    atomic_write_text(paths["html"], render_diff(diff))
    return paths
