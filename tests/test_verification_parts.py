"""Catalogue, statistics, envelope and monitors, each against hand-made inputs."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from scipy.stats import binomtest

from lbsc_fmi import ConfigError
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.problems.ccc import CccProblem, binding, paper_scenario
from lbsc_fmi.problems.ccc.generator import CccGenerator, ScenarioSpace, draw_scenario
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.scenario import Fault, Sensors
from lbsc_fmi.scenario.draw import HypothesisDraw, NumpyDraw
from lbsc_fmi.scenario.draw import sample_scenario as _sample
from lbsc_fmi.verification.requirements import monitors
from lbsc_fmi.verification.requirements.catalogue import catalogue_from_dict, load_catalogue
from lbsc_fmi.verification.requirements.envelope import EnvelopeContext, check_kinds
from lbsc_fmi.verification.results.stats import clopper_pearson, scenarios_to_pass, verdict

CCC = binding()
CATALOGUE = load_catalogue(None, CCC)
REQ = {r.id: r for r in CATALOGUE.requirement}
ENV = {a.id: a for a in CATALOGUE.assumption}
PAPER = paper_scenario()


def sample_scenario(space, base, seed, index):
    return _sample(CccGenerator(), space, base, seed, index)


def violation(assumption, scenario):
    """What the assumption finds violated (initial outputs from the FMU)."""
    check = check_kinds(CCC)[assumption.check]
    return check.check(assumption.params, EnvelopeContext(CCC, scenario))


def margin(requirement, trajectory, scenario):
    return monitors.margin(requirement, trajectory, scenario, CCC)


def _catalogue_data() -> dict:
    return tomllib.loads(CCC.catalogue.read_text())


# -- catalogue -------------------------------------------------------------------------------


def test_catalogue_has_the_required_requirements():
    monitors = {r.monitor for r in CATALOGUE.requirement}
    assert {
        "barrier",
        "clf_decay",
        "input_bounds",
        "qp_solved",
        "step_budget",
        "gp_coverage",
    } <= monitors
    assert len({r.id for r in CATALOGUE.requirement}) == len(CATALOGUE.requirement)


def _req(data: dict, rid: str) -> dict:
    return next(r for r in data["requirement"] if r["id"] == rid)


def _idx(rid: str) -> int:
    return [r.id for r in CATALOGUE.requirement].index(rid)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: _req(d, "STB-CLF").pop("tolerance"),
            rf"requirement\[{_idx('STB-CLF')}\] \(STB-CLF\): tolerance is required for monitor 'clf_decay'",
        ),
        (
            lambda d: _req(d, "SAF-H1").update(monitor="barier"),
            r"requirement\[0\] \(SAF-H1\): monitor 'barier' is not one of .*did you mean 'barrier'",
        ),
        (
            lambda d: _req(d, "SAF-H1").pop("barrier"),
            r"requirement\[0\] \(SAF-H1\): barrier is required for monitor 'barrier'",
        ),
        (
            lambda d: d["assumption"][1].update(check="initial_safe_sets"),
            r"assumption\[1\] \(ENV-INIT\)\.check: 'initial_safe_sets' is not a check "
            r".*did you mean 'initial_safe_set'",
        ),
        (
            lambda d: _req(d, "SAF-H2").update(assumptions=["ENV-NOPE"]),
            r"requirement\[1\] \(SAF-H2\): unknown assumption 'ENV-NOPE'",
        ),
        (
            lambda d: _req(d, "SAF-H2").update(id="SAF-H1"),
            r"requirement\[1\] \(SAF-H1\): duplicate id",
        ),
        (
            lambda d: d["assumption"][0].update(limit=1.5),
            r"assumption\[0\] \(ENV-LEAD\)\.limit: 1\.5 is above the maximum 1",
        ),
        (
            lambda d: _req(d, "INP-BOUNDS").update(targt=0.1),
            rf"requirement\[{_idx('INP-BOUNDS')}\] \(INP-BOUNDS\)\.targt: unknown key \(did you mean 'target'\?\)",
        ),
        (
            lambda d: _req(d, "GP-COV").update(remeasure=2),
            rf"requirement\[{_idx('GP-COV')}\] \(GP-COV\): remeasure does not apply to monitor 'gp_coverage'",
        ),
        (
            lambda d: _req(d, "RT-BUDGET").update(remeasure=-1),
            rf"requirement\[{_idx('RT-BUDGET')}\] \(RT-BUDGET\)\.remeasure: -1 is below the minimum 0",
        ),
        (lambda d: d.update(schema="other"), r"schema 'other' is not supported"),
    ],
)
def test_malformed_entries_are_named(edit, message):
    data = _catalogue_data()
    edit(data)
    with pytest.raises(ConfigError, match=message):
        catalogue_from_dict(data, CCC)


# -- statistics ------------------------------------------------------------------------------


@pytest.mark.parametrize(("k", "n"), [(0, 10), (1, 10), (5, 10), (10, 10), (3, 200), (0, 200)])
def test_clopper_pearson_matches_scipy(k, n):
    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    lo, hi = clopper_pearson(k, n, 0.95)
    assert lo == pytest.approx(ref.low, abs=1e-12) and hi == pytest.approx(ref.high, abs=1e-12)


def test_clopper_pearson_closed_form_for_zero_violations():
    # with k = 0 the upper bound solves (1 - p)^n = alpha/2
    assert clopper_pearson(0, 200, 0.95)[1] == pytest.approx(1 - 0.025 ** (1 / 200), rel=1e-12)


def test_verdict_rule():
    assert verdict(0, 200, 0.02, 0.95, "statistical")[0] == "PASS"
    assert verdict(1, 200, 0.02, 0.95, "statistical")[0] == "INCONCLUSIVE"
    assert verdict(20, 200, 0.02, 0.95, "statistical")[0] == "FAIL"
    assert verdict(0, 10, 0.02, 0.95, "statistical")[0] == "INCONCLUSIVE"
    assert verdict(0, 0, 0.02, 0.95, "statistical")[0] == "INCONCLUSIVE"
    # zero tolerance: one violation in 500 fails, although [lower, upper] contains 1 %
    assert verdict(1, 500, 0.01, 0.95, "statistical")[0] == "INCONCLUSIVE"
    assert verdict(1, 500, 0.01, 0.95, "statistical", zero_tolerance=True)[0] == "FAIL"
    # ... and PASSes only when the claimed bound is shown: not with 2 or 20 clean runs
    for n in (2, 20, 367):
        assert verdict(0, n, 0.01, 0.95, "statistical", zero_tolerance=True)[0] == "INCONCLUSIVE"
    assert verdict(0, 368, 0.01, 0.95, "statistical", zero_tolerance=True)[0] == "PASS"
    # applies to no in-envelope run: N/A (in either mode)
    assert verdict(0, 0, 0.02, 0.95, "statistical", not_applicable=5)[0] == "N/A"
    assert verdict(0, 0, 0.02, 0.95, "search", not_applicable=5)[0] == "N/A"
    # search is falsification: FAIL or NO COUNTEREXAMPLE, never PASS
    assert verdict(1, 30, 0.02, 0.95, "search")[0] == "FAIL"
    label, why = verdict(0, 30, 0.02, 0.95, "search", worst_margin=0.25, unit="m")
    assert label == "NO COUNTEREXAMPLE" and "30" in why and "closest margin 0.25 m" in why
    assert all(verdict(0, n, 1e-3, 0.95, "search")[0] != "PASS" for n in (1, 10_000))


def test_inconclusive_says_how_many_more_scenarios_would_pass():
    label, why = verdict(0, 100, 0.02, 0.95, "statistical")
    assert label == "INCONCLUSIVE" and "83 more violation-free" in why and "n = 183" in why
    label, why = verdict(3, 285, 0.02, 0.95, "statistical")
    assert label == "INCONCLUSIVE" and f"{scenarios_to_pass(3, 0.02, 0.95) - 285} more" in why


@pytest.mark.parametrize("k", [0, 1, 2, 3, 7, 20])
@pytest.mark.parametrize("target", [0.5, 0.1, 0.02, 0.01, 0.001])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_scenarios_to_pass_is_the_smallest_n_against_scipy(k, target, confidence):
    n = scenarios_to_pass(k, target, confidence)
    assert n is not None and n > k

    def upper(m: int) -> float:
        return binomtest(k, m).proportion_ci(confidence_level=confidence, method="exact").high

    assert upper(n) <= target < upper(n - 1)
    if k == 0:  # closed form: (1 - target)^n <= alpha / 2
        alpha = 1 - confidence
        assert n == math.ceil(math.log(alpha / 2) / math.log(1 - target) - 1e-9)


def test_scenarios_to_pass_of_a_zero_target_is_none():
    assert scenarios_to_pass(0, 0.0, 0.95) is None


def test_a_zero_target_is_refused_with_the_way_out():
    data = _catalogue_data()
    _req(data, "INP-BOUNDS")["target"] = 0.0
    with pytest.raises(ConfigError, match=r"INP-BOUNDS.*target"):
        catalogue_from_dict(data, CCC)


def test_every_must_hold_requirement_is_zero_tolerance_with_a_rationale():
    for name in ("ccc", "acc"):
        catalogue = load_catalogue(None, load_problem(name))
        by_id = {r.id: r for r in catalogue.requirement}
        for rid in ("INP-BOUNDS", "RT-SOLVED", "RT-BUDGET"):
            assert by_id[rid].zero_tolerance and 0 < by_id[rid].target <= 0.02
        assert all(r.rationale for r in catalogue.requirement)


# -- envelope ----------------------------------------------------------------------------------


def test_paper_scenario_is_inside_every_assumption():
    for a in CATALOGUE.assumption:
        assert violation(a, PAPER) is None, a.id


def test_envelope_violations_are_named():
    hard_brake = PAPER.replace(
        lead=(
            PAPER.lead[0],
            PAPER.lead[1],
            PAPER.lead[2].__class__(
                kind="brake", start=40.0, target_velocity=20.0, acceleration=3.2
            ),
            PAPER.lead[3],
        )
    )
    assert "96% of its force bound at t=43.10 s (limit 90%)" in violation(
        ENV["ENV-LEAD"], hard_brake
    )
    close = PAPER.replace(plant=PAPER.plant.replace(p0_4=100.0))  # headway 20 m < 25 m
    assert "h1(0) = -5 < 0" in violation(ENV["ENV-INIT"], close)
    closing = PAPER.replace(plant=PAPER.plant.replace(v0_4=40.0))  # psi_h1 = -22 + 0.5*35 < 0
    assert "psi_h1(0)" in violation(ENV["ENV-INIT"], closing)
    heavy = PAPER.replace(plant=PAPER.plant.replace(M=2000.0))
    assert "M = 2000 is 1.21 x Table I" in violation(ENV["ENV-PLANT"], heavy)
    noisy = PAPER.replace(
        sensors=Sensors(
            velocity_noise=0.5, faults=(Fault(kind="dropout", start=3.0, duration=2.0),)
        )
    )
    found = violation(ENV["ENV-SENSOR"], noisy)
    assert "velocity_noise 0.5 > 0.1" in found and "link dropout of 2 s" in found


# -- monitors ------------------------------------------------------------------------------------


def _trajectory(n: int = 6, **columns) -> Trajectory:
    traj = Trajectory(RecordSchema.of(CCC, CccProblem(PAPER)).columns, n)
    traj.n = n
    traj.data[:] = 0.0
    traj.data[:, 0] = np.arange(n) * PAPER.control_period
    for name, values in columns.items():
        traj.data[:, traj.index[name]] = values
    return traj


def test_barrier_monitors_read_the_true_state():
    """The barriers' own h on the true positions (the recorded h columns, what the
    controller computed from its measurements, do not count)."""
    traj = _trajectory(p3=np.array([60, 40, 24.5, 30, 99, 101.5]) + 7.0, p4=7.0, h1=5.0)
    assert margin(REQ["SAF-H1"], traj, PAPER) == pytest.approx(-0.5)
    assert margin(REQ["SAF-H2"], traj, PAPER) == pytest.approx(-1.5)
    ok = _trajectory(p3=[60, 40, 25.0, 30, 99, 100.0], h1=-3.0)
    assert margin(REQ["SAF-H1"], ok, PAPER) == 0.0 and margin(REQ["SAF-H2"], ok, PAPER) == 0.0


def test_clf_monitor_exact_decay_and_slack_explanation():
    h, c, vd = PAPER.control_period, PAPER.design.clf_rate, PAPER.design.desired_velocity
    e0 = 2.0
    errors = e0 * np.exp(-0.5 * c * h * np.arange(6))  # V = e^2/2 decays exactly at rate c
    free = _trajectory(v4=vd + errors, u4=100.0, slack_stability=0.0, safety_residual=-1.0)
    tol = REQ["STB-CLF"].params.tolerance
    assert margin(REQ["STB-CLF"], free, PAPER) == pytest.approx(tol, abs=1e-9)
    # V jumps up by 0.5 on a free step with zero slack: violated by 0.5 - tol
    jump = _trajectory(
        v4=vd + np.array([2, 2, 2.2237, 2, 2, 2]),
        u4=100.0,
        slack_stability=0.0,
        safety_residual=-1.0,
    )
    assert margin(REQ["STB-CLF"], jump, PAPER) < -0.4
    # the same jump explained by the recorded slack (h * eta >= the increase) passes the decay part,
    # but the slack is only allowed where a barrier is active
    explained = _trajectory(
        v4=vd + np.array([2, 2, 2.2237, 2, 2, 2]),
        u4=100.0,
        slack_stability=30.0,
        safety_residual=0.0,
    )
    assert margin(REQ["STB-CLF"], explained, PAPER) >= 0.0
    unexplained = _trajectory(
        v4=vd + np.array([2, 2, 2.2237, 2, 2, 2]),
        u4=100.0,
        slack_stability=30.0,
        safety_residual=-1.0,
    )
    assert margin(REQ["STB-CLF"], unexplained, PAPER) < 0.0
    # an MPC records no slack: not applicable
    assert margin(REQ["STB-CLF"], _trajectory(v4=vd, slack_stability=np.nan), PAPER) is None


def test_input_bound_qp_and_budget_monitors():
    p = PAPER.plant
    assert margin(REQ["INP-BOUNDS"], _trajectory(u4=[0, p.u_max, p.u_min, 1, 2, 3]), PAPER) == 0.0
    assert margin(
        REQ["INP-BOUNDS"], _trajectory(u4=[0, p.u_max + 5, 0, 0, 0, 0]), PAPER
    ) == pytest.approx(-5)
    assert margin(REQ["RT-SOLVED"], _trajectory(qp_status=[0, 0, 1, 0, 2, 0]), PAPER) == -2.0
    assert margin(REQ["RT-SOLVED"], _trajectory(qp_status=3.0), PAPER) is None
    assert margin(
        REQ["RT-BUDGET"],
        _trajectory(step_cpu_us=[100, 25_000, 50, 1, 1, 1], step_time_us=90_000.0),
        PAPER,
    ) == pytest.approx(-5.0)


def test_gp_coverage_monitor():
    traj = _trajectory(n=10, mu_car4=0.0, sigma_car4=1.0, error_car4=[0, 1, 2, 2.9, 3.5, 0, 0, 0, 0, 0],
                       mu_car3=np.nan, sigma_car3=np.nan)  # fmt: skip
    # car 4: 9 of 10 inside the 3-sigma band; car 3 not learned
    delta = REQ["GP-COV"].params.delta
    assert margin(REQ["GP-COV"], traj, PAPER) == pytest.approx(0.9 - (1 - delta))
    none = _trajectory(mu_car4=np.nan, mu_car3=np.nan)
    assert margin(REQ["GP-COV"], none, PAPER) is None


# -- strategies ----------------------------------------------------------------------------------


def test_statistical_draws_are_reproducible_and_distinct():
    space = ScenarioSpace()
    a, b = sample_scenario(space, PAPER, 7, 3), sample_scenario(space, PAPER, 7, 3)
    assert a == b
    assert sample_scenario(space, PAPER, 7, 4) != a and sample_scenario(space, PAPER, 8, 3) != a


def test_drawn_scenarios_are_physical_and_start_safe():
    space = ScenarioSpace()
    inside = 0
    for i in range(60):
        sc = sample_scenario(space, PAPER, 11, i)
        assert sc.plant.p0_3 - sc.plant.p0_4 >= space.headway[0]
        inside += violation(ENV["ENV-LEAD"], sc) is None
    assert 0 < inside < 60  # most are inside, the hardest ramps are outside on purpose


def test_hypothesis_and_numpy_draw_the_same_generator():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    seen = []

    @settings(max_examples=15, deadline=None, database=None)
    @given(st.data())
    def check(data):
        try:
            sc = draw_scenario(HypothesisDraw(data.draw), ScenarioSpace(duration=20.0), PAPER, "h")
        except Exception as exc:  # InfeasibleDraw: rejected in the real strategy
            assert type(exc).__name__ == "InfeasibleDraw"
            return
        seen.append(sc)
        assert sc.duration == 20.0 and math.isfinite(sc.plant.M)

    check()
    assert seen
    rng_sc = draw_scenario(
        NumpyDraw(np.random.default_rng(0)), ScenarioSpace(duration=20.0), PAPER, "n"
    )
    assert type(rng_sc) is type(seen[0])
