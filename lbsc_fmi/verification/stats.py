"""Statistics of a campaign: Clopper-Pearson bounds and the verdict rule of the catalogue."""

from __future__ import annotations

from scipy.stats import beta

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.verification.results import Verdict

__all__ = ["clopper_pearson", "verdict"]


def clopper_pearson(violations: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact two-sided interval on a binomial proportion (violations out of n)."""
    if n < 0 or not 0 <= violations <= n:
        raise ConfigError(f"violations/n: need 0 <= violations <= n, got {violations}/{n}")
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence: must lie in (0, 1), got {confidence!r}")
    if n == 0:
        return 0.0, 1.0
    alpha = 1.0 - confidence
    lower = 0.0 if violations == 0 else float(beta.ppf(alpha / 2, violations, n - violations + 1))
    upper = (
        1.0 if violations == n else float(beta.ppf(1 - alpha / 2, violations + 1, n - violations))
    )
    return lower, upper


def verdict(
    violations: int, n: int, target: float, confidence: float, mode: str
) -> tuple[Verdict, str]:
    """(PASS | FAIL | INCONCLUSIVE, why) for one requirement."""
    if n == 0:
        return "INCONCLUSIVE", "no scenario inside the envelope where the requirement applies"
    lower, upper = clopper_pearson(violations, n, confidence)
    share = f"{violations} violation(s) in {n} in-envelope scenario(s)"
    if mode == "search":
        if violations:
            return "FAIL", f"{share}: the search found a counterexample inside the envelope"
        return (
            "PASS",
            f"{share}: no counterexample found by the hypothesis search (not an i.i.d. sample)",
        )
    bounds = f"{confidence:.0%} Clopper-Pearson interval [{lower:.4f}, {upper:.4f}]"
    if target == 0.0:
        if violations:
            return "FAIL", f"{share}; the requirement admits none"
        return "PASS", f"{share}; {bounds} on the violation probability"
    if lower > target:
        return "FAIL", f"{share}; {bounds} lies above the target {target:g}"
    if upper <= target:
        return "PASS", f"{share}; {bounds} lies below the target {target:g}"
    return (
        "INCONCLUSIVE",
        f"{share}; {bounds} contains the target {target:g}: more scenarios are needed",
    )
