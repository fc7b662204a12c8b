"""The LBSC quadratic program with soft constraint groups, solved in a numerically sound way.

The paper's QP (eq. 16/25) is

    minimize  1/2 u^T H u + K_eps eps^2 + K_eta eta^2
    s.t.      A_s u + b_s <= eps,   A_c u + b_c <= eta,   u_min <= u <= u_max,

with H = M^-2, K_eps = 1e30, K_eta = 1e20. Handed to a QP solver literally it is hopeless in
double precision (SPEC item 4): quadprog reports "constraints are inconsistent" on feasible
problems (tests/test_qp.py keeps such a case). This package solves the general problem

    minimize  J(u) = 1/2 (u - u_ref)^T H (u - u_ref) + sum_j K_j s_j(u)^2,
              s_j(u) = max(0, max_i (A_j u + b_j)_i)
    s.t.      u_min <= u <= u_max

for any number of inputs m and of soft groups j (each group's rows share one slack, which at
the optimum equals s_j(u)), with quadprog (Goldfarb-Idnani) underneath. ``u_ref`` is a
reference input given per solve (0 if none; the paper's QP): the QP is then a safety filter
of the user's own command u_ref (CBF-CLF-Helper's ACC demo: u_ref = the rolling resistance).
It changes only the input cost's linear term in the scaled input (:mod:`.config`), so the
per-step solve keeps its data, and u_ref = 0 gives the results of the QP without it.

In short: the costs are ranked by their curvature and cut into priority levels such that
solving the levels one after the other (lexicographically) gives the weighted optimum to
within ``rel_accuracy``; a fast path tries all soft rows hard first; scalar input is solved in
closed form; failures are reported in the result with a defined fallback input, never raised;
the result says which groups' slacks were traded against the input cost (``traded``).
Structure: :class:`PriorityQP` composes parts that each hold their state explicitly: the
problem data in the scaled input (:class:`~.config.ScaledQP`, an immutable value replaced when
a solve brings a new H), one level solver per input size (the closed form
:class:`~.scalar.ScalarClosedForm` for m = 1, :class:`~.lexicographic.QuadprogLevels` for any m,
used for m = 1 with ``scalar_exact=False`` and when the closed form's sums overflow), and the
result builder (:class:`~.outcome.Outcomes`). The modules, one concern each:

- :mod:`.solver`: :class:`PriorityQP`, its constructors and the dispatch of a solve, with the
  fast path;
- :mod:`.config`: the argument checks and :class:`~.config.ScaledQP`;
- :mod:`.problem`: one solve's data in the scaled input (the scaling), and per-layout buffers;
- :mod:`.levels`: the priority levels, and why they give the weighted optimum;
- :mod:`.lexicographic`: the level-by-level solve on quadprog stages;
- :mod:`.stage`: every quadprog call (fast path, one stage), and the proximal term's measures;
- :mod:`.polish`: the active-set polish of a slack stage;
- :mod:`.scalar`: the closed-form solve for scalar input;
- :mod:`.compiled`: the same m = 1 solve as one C call (extension ``_cscalar``, from
  ``_cscalar.c``; ``PriorityQP(..., core="compiled")``, bit-identical to :mod:`.scalar`);
- :mod:`.outcome`: the slacks and objective of the result, failure handling and fallbacks;
- :mod:`.result`: :class:`QPResult` and the statuses.

Its timing: :mod:`lbsc_fmi.bench.qp`.
"""

from lbsc_fmi.control.qp.result import STATUS_FAILED, STATUS_INVALID, STATUS_OPTIMAL, QPResult
from lbsc_fmi.control.qp.solver import PriorityQP

__all__ = [
    "STATUS_FAILED",
    "STATUS_INVALID",
    "STATUS_OPTIMAL",
    "PriorityQP",
    "QPResult",
]
