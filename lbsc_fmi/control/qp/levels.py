"""The priority levels: how the costs are cut into levels, and why that is accurate.

Priority levels. The costs in J = 1/2 (u - u_ref)^T H (u - u_ref) + sum_j K_j s_j(u)^2 are
ranked by their curvature in the scaled input (see :mod:`.problem`): group j has curvature
between ``2 K_j min_i |a_ji D|^2`` and ``2 K_j max_i |a_ji D|^2``, the input cost between the
extreme eigenvalues of ``D H D`` (the reference input u_ref moves the input cost's minimum,
not its curvature: the levels do not depend on it). Sorted by their largest curvature, the
costs are cut into levels top down: a cut goes where the ratio r = (sum of the largest
curvatures below) / (smallest curvature above) still fits, with the cuts made so far, in the
budget ``0.99 rel_accuracy``. Each level is then solved in
turn (lexicographically, :mod:`.lexicographic`; :mod:`.scalar` for scalar input): its
weighted slack cost is minimized (with the true relative weights of its groups) subject to not
letting the levels above exceed their optimal slacks by more than ``stage_tol`` (of the slack
plus the row's magnitude). The level holding the input cost is the last one solved: H is
positive definite, so it fixes u.

Why this is the weighted optimum to within ``rel_accuracy``. Take one cut, upper cost F with
lexicographic optimum F*, lower cost R. By duality, R(u) + lam g(u) >= R_L for the multiplier
lam of the upper level's constraint g(u) = s(u) - s* <= 0, and F(u) - F* >= K g(u)^2 (from
first-order optimality of the upper level), so the weighted optimum is at least
F* + R_L - lam^2 / (4 K). For scalar u, lam = |R'(u_L)| / |a| for the binding row a, and
|R'|^2 <= 2 L R for the smoothness L of R (sum of the largest curvatures below the cut; it
needs min R = 0 over all u, which the input cost 1/2 (u - u_ref)^T H (u - u_ref) has for any
u_ref, as the slack terms do), so the lexicographic objective exceeds the weighted optimum by
at most the fraction r / (1 - r), r = L / (2 K a^2). Across cuts the factors 1 / (1 - r) multiply, so cuts whose r
add up to 0.99 rel_accuracy keep the total excess below ``rel_accuracy`` (default 1e-7). For
the paper's weights the safety/stability cut has r = (a_c / a_s)^2 * 1e-10, i.e. it is made
unless the CLF row is 30 times steeper than the CBF rows (|v - v_d| > ~30 m/s), and then
the two form one weighted level, as the weighted problem demands. For m > 1 the same rule is
used; the bound then also needs the binding rows of a level to be well separated (a
heuristic there, not a proof).

So the input cost is ranked like any other cost, on the common curvature scale: for the
paper's weights it lands last (1e20 * |a D|^2 dwarfs |D^2/M^2| ~ 9) and the QP behaves as a
strict safety > stability > effort priority (Remark 3), while for equal weights (LBSC-N) the
two slacks form one level traded 1:1, and small weights compete with the input cost as the
weighted problem says: the groups sharing the input cost's level are the result's
``traded`` (CBF-CLF-Helper's ACC weights, H = 2/m^2 and a stability weight 0.01, put the CLF
slack there; the paper's do not). Ranking it "always last" instead would be wrong by an
unbounded factor for small K. :meth:`PriorityQP.from_priorities` gives declared strict levels instead, with the
input cost always last.
"""

from __future__ import annotations

import math
from operator import itemgetter

from lbsc_fmi import numerics


def level_structure(
    log_hi: list[float],
    log_lo: list[float],
    log_h_hi: float,
    log_h_lo: float,
    priorities: tuple[int, ...] | None,
    rel_accuracy: float,
) -> list[list[int]]:
    """Levels of cost indices (group j >= 0, input cost -1), most important first, by the
    level rule on log-curvatures: the groups' largest and smallest (-inf: a group that does
    not depend on u, which is left out: its slack is fixed) and the input cost's (the extreme
    eigenvalues of D H D). ``priorities`` (one per group) replaces the rule by declared strict
    levels, the input cost last."""
    groups = [j for j, lh in enumerate(log_hi) if lh > -math.inf]
    if priorities is not None:
        ranks = sorted({priorities[j] for j in groups})
        return [[j for j in groups if priorities[j] == r] for r in ranks] + [[-1]]
    # (log largest curvature, log smallest curvature, index), sorted by the largest; a stable
    # sort keeps ties in index order, the input cost last
    costs = [(log_hi[j], log_lo[j], j) for j in groups]
    costs.append((log_h_hi, log_h_lo, -1))
    costs.sort(key=itemgetter(0), reverse=True)
    n = len(costs)
    # suffix[i]: log of the sum of the largest curvatures of costs[i:] (i >= 1)
    suffix = [0.0] * n
    x = -math.inf
    for i in range(n - 1, 0, -1):
        y = costs[i][0]
        x = y if x == -math.inf else max(x, y) + numerics.log1p(numerics.exp(-abs(x - y)))
        suffix[i] = x
    # Cut greedily, top down, while the cuts' error fractions r = (sum of the largest
    # curvatures below) / (smallest curvature above) add up to at most the budget.
    budget = 0.99 * rel_accuracy
    used = 0.0
    _, low, j0 = costs[0]
    levels = [[j0]]
    for i in range(1, n):
        _, lo_i, j = costs[i]
        d = suffix[i] - low
        r = numerics.exp(d) if d < 0.0 else math.inf
        if used + r <= budget:
            used += r
            levels.append([j])
            low = lo_i
        else:
            levels[-1].append(j)
            low = min(low, lo_i)
    return levels
