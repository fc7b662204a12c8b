"""STB-CLF (monitor ``clf_decay``) on hand-made records: a positive stability slack on a free
step is unexplained only where the controller did not trade it against the input cost
(``stability_traded``); where it did, only the decay up to the slack is judged; a controller
without a CLF row makes no claim."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.problems.ccc import CccProblem, binding, paper_scenario
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.verification.requirements import monitors
from lbsc_fmi.verification.requirements.catalogue import load_catalogue

CCC = binding()
STB = next(r for r in load_catalogue(None, CCC).requirement if r.id == "STB-CLF")
PAPER = paper_scenario()
H, C = PAPER.control_period, PAPER.design.clf_rate
VD = PAPER.design.desired_velocity
TOL, SLACK_TOL = STB.params.tolerance, STB.params.slack_tolerance
N = 6
#: v4 - v_d whose V = e^2/2 decays exactly at the CLF's rate
DECAYING = 2.0 * np.exp(-0.5 * C * H * np.arange(N))
#: V jumps up by about 0.5 over step 1 -> 2
JUMP = np.array([2, 2, 2.2237, 2, 2, 2])


def _trajectory(*, traded: bool = True, **columns: object) -> Trajectory:
    """A CCC record of N steps, zero but for ``columns``; ``traded``: with a
    ``stability_traded`` column (False: a record of an older version, without it)."""
    names = list(RecordSchema.of(CCC, CccProblem(PAPER)).columns)
    if traded and "stability_traded" not in names:
        names.append("stability_traded")
    elif not traded and "stability_traded" in names:
        names.remove("stability_traded")
    traj = Trajectory(names, N)
    traj.n = N
    traj.data[:] = 0.0
    traj.data[:, 0] = np.arange(N) * H
    for name, values in columns.items():
        traj.data[:, traj.index[name]] = values
    return traj


def _free(errors: np.ndarray, slack: object, **columns: object) -> Trajectory:
    """Every step free: the input inside its bounds, the barrier row inactive."""
    return _trajectory(
        v4=VD + errors, u4=100.0, slack_stability=slack, safety_residual=-1.0, **columns
    )


def margin(traj: Trajectory, scenario: ScenarioBase = PAPER) -> float | None:
    return monitors.margin(STB, traj, scenario, CCC)


def worst_time(traj: Trajectory, scenario: ScenarioBase = PAPER) -> float | None:
    return monitors.worst_time(STB, traj, scenario, CCC)


def test_a_positive_slack_on_a_free_step_not_traded_fails() -> None:
    # V decays exactly: only the second clause can fail, by h * (eta - slack_tolerance)
    traj = _free(DECAYING, 30.0, stability_traded=0.0)
    assert margin(traj) == pytest.approx(-H * (30.0 - SLACK_TOL))
    # a record without the column (an older version's) counts as not traded
    assert margin(_free(DECAYING, 30.0, traded=False)) == pytest.approx(-H * (30.0 - SLACK_TOL))
    # so does a non-finite entry
    assert margin(_free(DECAYING, 30.0, stability_traded=np.nan)) < 0.0
    # a slack within its tolerance is zero
    assert margin(_free(DECAYING, 0.5 * SLACK_TOL, stability_traded=0.0)) == pytest.approx(
        TOL + 0.5 * H * SLACK_TOL, abs=1e-9
    )


def test_a_traded_slack_is_judged_by_the_decay_up_to_it() -> None:
    # the decay holds up to the slack: passes, with the decay's margin
    traj = _free(DECAYING, 30.0, stability_traded=1.0)
    assert margin(traj) == pytest.approx(H * 30.0 + TOL, abs=1e-9)
    # V jumps by ~0.5 over step 1 while h * eta explains 30 h (0.6): still passes
    assert margin(_free(JUMP, 30.0, stability_traded=1.0)) >= 0.0
    # ... but not with a slack that explains less than the jump: the decay fails at step 1
    small = _free(JUMP, 1.0, stability_traded=1.0)
    found = margin(small)
    assert found is not None and found < -0.4
    assert worst_time(small) == pytest.approx(H)


def test_only_the_steps_traded_are_excused() -> None:
    # traded on every step but step 3: the slack there is unexplained, and it is the worst
    traded = np.ones(N)
    traded[3] = 0.0
    traj = _free(DECAYING, 30.0, stability_traded=traded)
    assert margin(traj) == pytest.approx(-H * (30.0 - SLACK_TOL))
    assert worst_time(traj) == pytest.approx(3 * H)


def test_a_controller_without_a_clf_row_makes_no_claim() -> None:
    design = dataclasses.replace(PAPER.design, clf_row=False)
    no_clf = PAPER.replace(design=design)
    for traj in (_free(DECAYING, 30.0, stability_traded=0.0), _free(JUMP, 0.0)):
        assert margin(traj, no_clf) is None
        assert worst_time(traj, no_clf) is None
    # the same records with the CLF row: judged (and failed)
    assert margin(_free(JUMP, 0.0)) < 0.0


def test_no_step_under_the_premise_makes_no_claim() -> None:
    """A learning controller whose band covers the true error on no step claims nothing
    (not an infinite margin)."""
    traj = _free(DECAYING, 0.0, stability_traded=0.0, mu_car4=0.0, sigma_car4=0.1, error_car4=5.0)
    assert margin(traj) is None
