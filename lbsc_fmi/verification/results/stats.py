"""Statistics of a campaign: Clopper-Pearson bounds, how many more scenarios a verdict needs,
and the verdict rule of the catalogue (:data:`lbsc_fmi.verification.results.outcomes.VERDICT_RULE`)."""

from __future__ import annotations

import math

from scipy.stats import beta, binom

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.verification.results.outcomes import Verdict

__all__ = ["clopper_pearson", "scenarios_to_pass", "verdict"]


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


def scenarios_to_pass(violations: int, target: float, confidence: float) -> int | None:
    """The smallest n with a Clopper-Pearson upper bound <= ``target`` for ``violations``
    violations in n scenarios (None: no n will do, target 0).

    The upper bound u of k violations in n solves P[Bin(n, u) <= k] = alpha / 2, and that
    probability falls as p or n grows, so u <= target exactly when
    P[Bin(n, target) <= k] <= alpha / 2. For k = 0 this is (1 - target)^n <= alpha / 2:
    n = ceil(ln(alpha / 2) / ln(1 - target)). For k > 0 the smallest such n is found by
    bisection on that (monotone) binomial tail.
    """
    if not 0.0 <= target < 1.0:
        raise ConfigError(f"target: must lie in [0, 1), got {target!r}")
    if target == 0.0:
        return None
    half = (1.0 - confidence) / 2

    def ok(n: int) -> bool:
        return n > violations and float(binom.cdf(violations, n, target)) <= half

    if violations == 0:
        n = max(1, math.ceil(math.log(half) / math.log1p(-target)))
        while n > 1 and ok(n - 1):  # guard the closed form against rounding
            n -= 1
        while not ok(n):
            n += 1
        return n
    lo, hi = violations, max(2 * violations + 1, 16)
    while not ok(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1:  # invariant: not ok(lo), ok(hi)
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def _more(violations: int, n: int, target: float, confidence: float) -> str:
    needed = scenarios_to_pass(violations, target, confidence)
    if needed is None:
        return "no number of scenarios can show a target of 0"
    kept = f", with these {violations} violation(s)" if violations else ""
    return (
        f"{needed - n} more violation-free in-envelope scenario(s) (n = {needed} in all{kept}) "
        "would make it PASS"
    )


def verdict(
    violations: int,
    n: int,
    target: float,
    confidence: float,
    mode: str,
    *,
    zero_tolerance: bool = False,
    not_applicable: int = 0,
    worst_margin: float | None = None,
    unit: str = "",
) -> tuple[Verdict, str]:
    """(PASS | FAIL | INCONCLUSIVE | N/A | NO COUNTEREXAMPLE, why) for one requirement."""
    if n == 0 and not_applicable:
        return Verdict.NA, (
            f"the requirement applies to no in-envelope run of this controller (its monitor "
            f"had nothing to judge in {not_applicable} scenario(s)); excluded from the "
            "overall verdict"
        )
    share = f"{violations} violation(s) in {n} in-envelope scenario(s)"
    if mode == "search":
        if violations:
            return Verdict.FAIL, f"{share}: the search found a counterexample inside the envelope"
        if n == 0:
            return Verdict.INCONCLUSIVE, "the search evaluated no scenario inside the envelope"
        closest = (
            ""
            if worst_margin is None
            else f"; closest margin {worst_margin:.4g}{' ' + unit if unit else ''}"
        )
        return Verdict.NO_COUNTEREXAMPLE, (
            f"no counterexample in {n} in-envelope example(s) searched{closest}"
            " (falsification, not an i.i.d. sample: no bound is claimed)"
        )
    if n == 0:
        return Verdict.INCONCLUSIVE, (
            "no scenario inside the envelope where the requirement applies; "
            + _more(0, 0, target, confidence)
        )
    lower, upper = clopper_pearson(violations, n, confidence)
    bounds = f"{confidence:.0%} Clopper-Pearson interval [{lower:.4f}, {upper:.4f}]"
    claim = f"the target {target:g}"
    if zero_tolerance:
        claim = f"the claimed bound {target:g}"
        if violations:
            return Verdict.FAIL, f"{share}; the requirement must hold in every run (zero tolerance)"
    if lower > target:
        return Verdict.FAIL, f"{share}; {bounds} lies above {claim}"
    if upper <= target:
        return Verdict.PASS, f"{share}; {bounds} lies at or below {claim}"
    return Verdict.INCONCLUSIVE, (
        f"{share}; {bounds} contains {claim}: " + _more(violations, n, target, confidence)
    )
