"""The compiled core against the reference: the same closed-loop episodes, decision by decision.

The reference is the NumPy / pure-Python implementation (GP, QP, constraint assembly, ctypes
FMI ports); the compiled core is the C extension modules (lbsc_fmi.control.core). Where no
GP refit decides (the nominal CBF-CLF-QP, ACC's LBSC) they agree within 1e-9 relative
(inputs, states) and 1e-10 (GP mean and sigma). The paper scenario's LBSC refits its car-3
GP on nearly flat likelihoods, where the two L-BFGS-B runs (SciPy's, and its C translation
in the compiled core: the same algorithm, other rounding) can part after a few iterations,
as the reference does from itself on another CPU; there they agree within the reference
core's own CPU-to-CPU spread, the pinned tolerances of tests/test_paper_pinned.py. The
per-part agreement on random data is in tests/test_gp_compiled.py, test_qp_compiled.py,
test_step_kernels.py and test_fast_io.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from lbsc_fmi.binding import load_problem
from lbsc_fmi.binding.session import plant_session
from lbsc_fmi.control.core import compiled_available, missing_extensions, resolve_core
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master import TIMING_COLUMNS
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.settings import RunSettings

pytestmark = pytest.mark.numerics


def test_the_compiled_core_is_built():
    # the install builds it (pyproject.toml ext-modules); a missing module is a broken install
    assert missing_extensions() == []
    assert compiled_available()
    assert resolve_core(None) == "compiled"


def test_an_unknown_core_is_a_config_error():
    with pytest.raises(ConfigError, match="core: 'fast' is not one of compiled, reference"):
        resolve_core("fast")


def _close(a: np.ndarray, b: np.ndarray, rtol: float) -> np.ndarray:
    """Elementwise |a - b| <= rtol max(|a|, |b|) + rtol * 1e-3 * the column's scale (values
    that cross 0 have no relative precision of their own)."""
    scale = max(float(np.nanmax(np.abs(a), initial=0.0)), 1e-300)
    same_nan = np.isnan(a) & np.isnan(b)
    ok = np.abs(a - b) <= rtol * np.maximum(np.abs(a), np.abs(b)) + rtol * 1e-3 * scale
    return ok | same_nan


def _runs(problem: str, controller: str):
    binding = load_problem(problem)
    scenario = binding.load_scenario()
    out = {}
    with plant_session(2, problem=binding) as slave:
        for core in ("compiled", "reference"):
            run = run_episode(
                scenario,
                make_controller(controller, scenario, core=core),
                problem=binding,
                slave=slave,
                settings=RunSettings(binding.name, core=core),
            )
            assert run.completed, run.reason
            out[core] = run.trajectory
    return out


@pytest.mark.parametrize(("problem", "controller"), [("ccc", "lbsc"), ("ccc", "lbsc-paper")])
def test_paper_episodes_agree_within_the_references_own_spread(problem, controller):
    from test_paper_pinned import PINS

    runs = _runs(problem, controller)
    fast, ref = runs["compiled"], runs["reference"]
    assert fast.n == ref.n > 0 and fast.columns == ref.columns
    pinned = PINS["controllers"][controller]["columns"]
    for name in fast.columns:
        if name in TIMING_COLUMNS:
            continue
        gap = np.abs(fast[name] - ref[name])
        ok = (np.isnan(fast[name]) & np.isnan(ref[name])) | (gap <= pinned[name]["tolerance"])
        if not ok.all():
            k = int(np.argmin(ok))
            pytest.fail(
                f"{problem}/{controller}: column {name} differs first at row {k} by {gap[k]:.3g} "
                f"(tolerance {pinned[name]['tolerance']:.3g})"
            )
    assert np.array_equal(fast["qp_status"], ref["qp_status"])


@pytest.mark.parametrize(
    ("problem", "controller"),
    [("ccc", "cbf-clf-qp"), ("acc", "lbsc"), ("acc", "cbf-clf-qp")],
)
def test_compiled_and_reference_episodes_agree(problem, controller):
    runs = _runs(problem, controller)
    fast, ref = runs["compiled"], runs["reference"]
    assert fast.n == ref.n > 0
    assert fast.columns == ref.columns
    input_names = load_problem(problem).input_names
    for name in fast.columns:
        if name in TIMING_COLUMNS:
            continue
        a, b = fast[name], ref[name]
        if name in input_names:
            rtol = 1e-9
        elif name.startswith(("mu_", "sigma_")):
            rtol = 1e-10
        else:
            rtol = 1e-9
        ok = _close(a, b, rtol)
        if name.startswith("slack_") or name == "safety_residual":
            # a slack or residual is a difference of row terms: at 0 it has only the rows'
            # absolute rounding (measured: 1e-15..1e-13 where the cores' GPs differ by ulps)
            ok |= np.abs(a - b) <= rtol * max(1.0, float(np.nanmax(np.abs(b), initial=0.0)))
        if not ok.all():
            k = int(np.argmin(ok))
            pytest.fail(
                f"{problem}/{controller}: column {name} differs first at row {k} "
                f"(t = {ref['time'][k]:.2f} s): compiled {a[k]!r}, reference {b[k]!r}"
            )
    # the QP statuses are the same decisions, not merely close ones
    assert np.array_equal(fast["qp_status"], ref["qp_status"])


def test_a_campaign_gives_the_same_verdicts_and_margins_on_both_cores(tmp_path, monkeypatch):
    """The same statistical campaign (8 scenarios of the default space, 20 s each) with the
    compiled and the reference core: every scenario's verdicts equal, every margin within
    3e-3 of its scale, every requirement's verdict and counts equal. Timing margins
    (RT-BUDGET) are measurements and differ by nature. The margins' gap is the refits'
    rounding carried through the closed loop, whether the two runs are the cores or the
    reference on two CPUs; how far it carries depends on the path. Measured (2026-12-24): the
    reference's own spread under six CPU emulations (tests/data/make_paper_pins.py's) is
    3.2e-4 of the scale at most (scenario 5's INP-BOUNDS: 1113.79-1114.15 N), the compiled
    core's largest gap to any of them 4.0e-4 (1114.24 N); the tolerance, 3e-3, is about ten
    times that spread, as the paper pins' are. With every refit served at once
    (refits_per_step 0) the gap is 1.0e-7; the budget moves refits to other windows, and
    scenario 5's loop then carries their rounding further. Replayed open loop, its 1000
    steps refit at the same steps on both cores.
    """
    import lbsc_fmi.verification.campaign.run as campaign_module
    from lbsc_fmi.verification.campaign import CampaignOptions, run_campaign
    from lbsc_fmi.verification.campaign.executors import InlineExecutor

    monkeypatch.setattr(campaign_module, "make_executor", lambda *_: InlineExecutor())
    reports = {}
    for core in ("compiled", "reference"):
        options = CampaignOptions(
            settings=RunSettings(core=core),
            controller="lbsc",
            out=tmp_path / core,
            examples=8,
            duration=20.0,
            compare=False,
            progress=False,
            workers=1,
        )
        reports[core] = run_campaign(options)
    fast, ref = reports["compiled"], reports["reference"]
    timing = {"RT-BUDGET"}
    assert [s.key for s in fast.scenarios] == [s.key for s in ref.scenarios]
    for a, b in zip(fast.scenarios, ref.scenarios, strict=True):
        assert a.status == b.status
        assert {k: v for k, v in a.verdicts.items() if k not in timing} == {
            k: v for k, v in b.verdicts.items() if k not in timing
        }
        for rid, margin in a.margins.items():
            other = b.margins[rid]
            if rid in timing or margin is None or other is None:
                assert (margin is None) == (other is None)
                continue
            assert abs(margin - other) <= 3e-3 * max(1.0, abs(other)), (a.name, rid)
    for ra, rb in zip(fast.requirements, ref.requirements, strict=True):
        assert ra.id == rb.id
        if ra.id not in timing:
            assert (ra.verdict, ra.violations) == (rb.verdict, rb.violations), ra.id
