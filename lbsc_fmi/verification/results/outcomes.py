"""What a verification campaign found, as plain frozen data: the contract between the campaign
engine, the report writers (HTML, summary.json, JUnit XML) and the replay command."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding
    from lbsc_fmi.scenario.base import ScenarioBase

__all__ = [
    "JUDGED",
    "VERDICT_RULE",
    "CampaignReport",
    "ControllerComparison",
    "Gate",
    "RequirementResult",
    "ScenarioOutcome",
    "ScenarioStatus",
    "ScenarioVerdict",
    "TracedCase",
    "Verdict",
]


class Verdict(StrEnum):
    """The verdict on one requirement over a campaign (:data:`VERDICT_RULE`)."""

    PASS = "PASS"
    FAIL = "FAIL"
    INCONCLUSIVE = "INCONCLUSIVE"
    NA = "N/A"
    NO_COUNTEREXAMPLE = "NO COUNTEREXAMPLE"


class ScenarioVerdict(StrEnum):
    """One requirement's verdict in one scenario."""

    PASS = "pass"
    FAIL = "fail"
    OUTSIDE = "outside"  # an assumption of the requirement is violated: not judged
    NA = "n/a"  # the monitor has nothing to judge for this controller


#: The scenario verdicts that judge a requirement (the others exclude the scenario from it).
JUDGED = frozenset({ScenarioVerdict.PASS, ScenarioVerdict.FAIL})


class ScenarioStatus(StrEnum):
    """One scenario's outcome over every requirement."""

    PASSED = "passed"
    FAILED = "failed"  # some requirement failed inside its envelope
    ERROR = "error"  # no verdict: the run or a monitor failed
    OUTSIDE_ENVELOPE = "outside_envelope"  # some requirement was not judged (outside)


#: The verdict rule, as printed in campaign.html, summary.json and README (one per mode).
VERDICT_RULE = {
    "statistical": (
        "k violations out of n in-envelope scenarios; two-sided Clopper-Pearson interval "
        "[lower, upper] at the catalogue's confidence on the violation probability p. "
        "FAIL when lower > target, or when k > 0 for a zero-tolerance requirement (one that "
        "must hold in every run: any in-envelope violation fails it). PASS only when "
        "upper <= target (for a zero-tolerance requirement, the bound on p it is claimed at). "
        "Otherwise INCONCLUSIVE, with the number of further violation-free in-envelope "
        "scenarios that would make it PASS. N/A when the requirement applies to no "
        "in-envelope run of this controller (excluded from the overall verdict)."
    ),
    "search": (
        "Falsification: the hypothesis search is not an i.i.d. sample, so it never shows a "
        "bound. FAIL when it finds an in-envelope counterexample; otherwise NO COUNTEREXAMPLE, "
        "with the n examples searched and the closest margin found (never PASS). N/A when "
        "the requirement applies to no in-envelope run."
    ),
}
VERDICT_RULE["paper"] = VERDICT_RULE["statistical"]


@dataclass(frozen=True)
class RequirementResult:
    """The verdict on one catalogue requirement over a campaign."""

    id: str
    title: str
    statement: str
    monitor: str
    verdict: Verdict
    n: int  # scenarios inside this requirement's envelope where the monitor applied
    violations: int
    confidence: float  # of the Clopper-Pearson interval, e.g. 0.95
    target: float  # the claimed bound on the violation probability
    lower_bound: float | None  # Clopper-Pearson bounds on the violation probability
    upper_bound: float | None
    worst_margin: float | None  # smallest robustness margin seen (negative: violated)
    margin_unit: str
    evidence: str  # one paragraph: why this verdict
    not_applicable: int = 0  # scenarios where this controller has nothing to check
    outside_envelope: int = 0  # scenarios excluded because an assumption was violated
    errors: int = 0  # scenarios that ended in an error (never counted as passes)
    zero_tolerance: bool = False  # any in-envelope violation fails it
    rationale: str | None = None  # why the target is what it is
    more_to_pass: int | None = None  # INCONCLUSIVE: violation-free scenarios that would PASS it
    formula: str | None = None  # an STL requirement's formula, as written


@dataclass(frozen=True)
class ScenarioOutcome:
    """One evaluated scenario: margins and verdicts per requirement, or why it is excluded."""

    key: str  # content hash of the scenario data (and controller)
    name: str
    controller: str
    status: ScenarioStatus
    scenario: dict[str, Any]  # the scenario as plain data (scenario_to_dict)
    margins: dict[str, float | None]  # requirement id -> margin (None: not applicable)
    verdicts: dict[str, ScenarioVerdict]  # requirement id -> its verdict here
    envelope_violations: tuple[str, ...] = ()  # "ASSUMPTION-ID: what was violated"
    error: str | None = None
    metrics: dict[str, Any] = field(default_factory=dict)  # MAE per phase, safety ranges, ...
    replay_file: str | None = None  # path (relative to the report) of the scenario file
    replay_command: str | None = None
    index: int | None = None  # position in a statistical campaign
    wall_time: float = 0.0

    def __post_init__(self) -> None:
        # plain strings (an outcome read back from the store) become the members
        object.__setattr__(self, "status", ScenarioStatus(self.status))
        verdicts = {rid: ScenarioVerdict(v) for rid, v in self.verdicts.items()}
        object.__setattr__(self, "verdicts", verdicts)


@dataclass(frozen=True)
class TracedCase:
    """A scenario re-run for its plots: the outcome and the recorded trajectory columns."""

    outcome: ScenarioOutcome
    columns: dict[str, list[float]]  # see verification.campaign.tracing.trace_arrays
    scenario: ScenarioBase | None  # the case's scenario (its plots' bounds); None: unknown
    reason: str  # "counterexample (shrunk)", "worst margin of SAF-H1", ...


@dataclass(frozen=True)
class ControllerComparison:
    """One controller over the same scenarios (the report's comparison table)."""

    controller: str
    scenarios: int
    failure_rate: float | None  # fraction of in-envelope scenarios violating any safety requirement
    mean_violation: float | None  # mean depth of barrier violation over violating scenarios
    mae: float | None  # mean over scenarios of the episode's tracking MAE
    errors: int = 0


@dataclass(frozen=True)
class Gate:
    """How the CI gate reads the verdicts (``lbsc-fmi verify``'s exit code, summary.json's
    ``exit_code`` and junit.xml): FAIL exits 1, INCONCLUSIVE / NO COUNTEREXAMPLE 3, PASS 0.
    ``accept_inconclusive``: those exit 0 (junit: ``<skipped>``). ``fail_on_violation``: any
    in-envelope violation exits 1, even one within its requirement's target."""

    accept_inconclusive: bool = False
    fail_on_violation: bool = False


@dataclass(frozen=True)
class CampaignReport:
    title: str
    mode: Literal["search", "statistical", "paper"]
    controller: str
    requirements: tuple[RequirementResult, ...]
    scenarios: tuple[ScenarioOutcome, ...]
    traced: tuple[TracedCase, ...] = ()  # counterexamples and worst cases, with plots
    comparison: tuple[ControllerComparison, ...] = ()
    provenance: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    binding: ProblemBinding | None = None  # the problem (what the report plots, and how)
    base: ScenarioBase | None = None  # the campaign's base scenario (the plots' bounds)
    coupling: str = "gauss-seidel"  # the master's coupling of every run in the campaign
    engine: str = "native"  # what ran every episode (lbsc_fmi.settings.ENGINE_NAMES)
    emulation: str | None = None  # with the native master: the engine it emulated
    gate: Gate = Gate()  # how the exit code reads the verdicts

    def counts(self) -> dict[str, int]:
        statuses = [s.status for s in self.scenarios]
        return {
            "total": len(statuses),
            "passed": statuses.count(ScenarioStatus.PASSED),
            "failed": statuses.count(ScenarioStatus.FAILED),
            "errors": statuses.count(ScenarioStatus.ERROR),
            "outside_envelope": statuses.count(ScenarioStatus.OUTSIDE_ENVELOPE),
        }

    @property
    def verdict_rule(self) -> str:
        return VERDICT_RULE.get(self.mode, VERDICT_RULE["statistical"])

    @property
    def in_envelope_violations(self) -> tuple[tuple[str, int, int], ...]:
        """(requirement id, violations, n) for each requirement violated inside its envelope."""
        return tuple((r.id, r.violations, r.n) for r in self.requirements if r.violations)
