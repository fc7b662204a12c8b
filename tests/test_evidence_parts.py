"""Evidence a reviewer can open: when each monitor's worst margin is attained, which
counterexample comes first, what differs when an output directory holds another campaign,
a campaign file's base scenario that does not exist."""

from __future__ import annotations

import numpy as np
import pytest

from lbsc_fmi import ConfigError
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.problems.ccc import CccProblem, binding, paper_scenario
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign.options import load_campaign
from lbsc_fmi.verification.campaign.tracing import worst_first
from lbsc_fmi.verification.requirements.catalogue import load_catalogue
from lbsc_fmi.verification.requirements.monitors import margin, worst_time
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome
from lbsc_fmi.verification.results.store import ResultStore, describe_difference

CCC = binding()
REQ = {r.id: r for r in load_catalogue(None, CCC).requirement}
PAPER = paper_scenario()
H = PAPER.control_period


def _trajectory(n: int = 6, **columns) -> Trajectory:
    traj = Trajectory(RecordSchema.of(CCC, CccProblem(PAPER)).columns, n)
    traj.n = n
    traj.data[:] = 0.0
    traj.data[:, 0] = np.arange(n) * H
    for name, values in columns.items():
        traj.data[:, traj.index[name]] = values
    return traj


def _at(rid: str, traj: Trajectory) -> float | None:
    return worst_time(REQ[rid], traj, PAPER, CCC)


def test_worst_time_of_each_monitor_that_has_one():
    traj = _trajectory(p3=np.array([60, 40, 24.5, 30, 99, 101.5]) + 7.0, p4=7.0, h1=5.0)
    assert _at("SAF-H1", traj) == pytest.approx(2 * H)  # h = p3 - p4 - 25 smallest at step 2
    assert _at("SAF-H2", traj) == pytest.approx(5 * H)
    p = PAPER.plant
    assert _at("INP-BOUNDS", _trajectory(u4=[0, 0, 0, p.u_max + 5, 0, 0])) == pytest.approx(3 * H)
    budget = _trajectory(step_cpu_us=[100, 25_000, 50, 1, 1, 1])
    assert _at("RT-BUDGET", budget) == pytest.approx(H)
    vd = PAPER.design.desired_velocity
    jump = _trajectory(
        v4=vd + np.array([2, 2, 2.2237, 2, 2, 2]),
        u4=100.0,
        slack_stability=0.0,
        safety_residual=-1.0,
    )
    assert margin(REQ["STB-CLF"], jump, PAPER, CCC) < 0
    assert _at("STB-CLF", jump) == pytest.approx(H)  # V rises over the step from t = h
    # no instant: a count of steps, a fraction of steps
    assert _at("RT-SOLVED", _trajectory(qp_status=[0, 0, 1, 0, 2, 0])) is None
    assert _at("GP-COV", _trajectory(mu_car4=0.0, sigma_car4=1.0, error_car4=9.0)) is None
    assert _at("SAF-H1", _trajectory(n=0)) is None
    assert _at("STB-CLF", _trajectory(v4=vd, slack_stability=np.nan)) is None


def _outcome(key: str, margins: dict[str, float]) -> ScenarioOutcome:
    verdicts = {rid: "fail" if m < 0 else "pass" for rid, m in margins.items()}
    status = "failed" if "fail" in verdicts.values() else "passed"
    return ScenarioOutcome(key, key, "lbsc", status, {}, dict(margins), verdicts)  # type: ignore[arg-type]


def test_worst_first_orders_by_the_first_failing_requirement_then_its_margin():
    ids = ["SAF-H1", "SAF-H2", "STB-CLF"]
    outcomes = [
        _outcome("clf-only", {"SAF-H1": 1.0, "SAF-H2": 1.0, "STB-CLF": -9.0}),
        _outcome("h1-shallow", {"SAF-H1": -0.1, "SAF-H2": -5.0, "STB-CLF": 1.0}),
        _outcome("passes", {"SAF-H1": 1.0, "SAF-H2": 1.0, "STB-CLF": 1.0}),
        _outcome("h1-deep", {"SAF-H1": -2.0, "SAF-H2": 1.0, "STB-CLF": 1.0}),
        _outcome("h2", {"SAF-H1": 0.5, "SAF-H2": -0.2, "STB-CLF": 1.0}),
    ]
    order = [o.key for o in worst_first(outcomes, ids)]
    assert order == ["h1-deep", "h1-shallow", "h2", "clf-only", "passes"]


def test_a_store_of_another_campaign_says_what_differs(tmp_path):
    stored = {"problem": "ccc", "mode": "search", "controller": "lbsc", "seed": 0, "examples": 20}
    ResultStore(tmp_path / "r.sqlite", "aaaa", stored).close()
    requested = {**stored, "mode": "statistical", "examples": 30}
    with pytest.raises(ConfigError) as err:
        ResultStore(tmp_path / "r.sqlite", "bbbb", requested)
    text = str(err.value)
    assert "mode: stored 'search', requested 'statistical'" in text
    assert "examples: stored 20, requested 30" in text and "seed" not in text
    assert "--fresh" in text
    # the described settings agree: what else enters the campaign
    same = describe_difference(stored, stored)
    assert "agree" in same and "--duration" in same and "--catalogue" in same
    assert "problem: stored (not recorded)" in describe_difference(
        {"mode": "x"}, {"problem": "ccc", "mode": "x"}
    )


def test_a_campaign_base_that_does_not_exist_names_the_key_and_the_file(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text('schema = "lbsc-fmi/campaign/1"\nname = "x"\nbase = "nowhere/base.toml"\n')
    with pytest.raises(ConfigError) as err:
        load_campaign(path, CCC)
    text = str(err.value)
    assert str(path) in text and "base:" in text and "nowhere/base.toml" in text
    assert "does not exist" in text


def test_a_csv_signal_that_does_not_exist_names_the_key_and_the_file(tmp_path):
    from lbsc_fmi.scenario.signals import read_csv_signal

    with pytest.raises(ConfigError) as err:
        read_csv_signal(
            {"kind": "csv", "file": "gone.csv", "column": "x"}, tmp_path, "s.toml: exogenous.lead"
        )
    text = str(err.value)
    assert "s.toml: exogenous.lead.file" in text and "gone.csv" in text


def test_the_report_and_the_command_line_put_the_same_counterexample_first(monkeypatch):
    from types import SimpleNamespace

    from lbsc_fmi.cli_checks import failing_worst_first
    from lbsc_fmi.verification.campaign import tracing

    catalogue = load_catalogue(None, CCC)
    ids = [r.id for r in catalogue.requirement]
    monkeypatch.setattr(
        tracing,
        "trace",
        lambda o, cat, reason, b, v=2, e="native", **kept: SimpleNamespace(
            outcome=o, reason=reason
        ),
    )
    outcomes = [
        _outcome("h2", {"SAF-H1": 0.5, "SAF-H2": -0.2}),
        _outcome("h1-shallow", {"SAF-H1": -0.1, "SAF-H2": 1.0}),
        _outcome("h1-deep", {"SAF-H1": -2.0, "SAF-H2": 1.0}),
    ]
    outcomes = [
        ScenarioOutcome(**{**o.__dict__, "replay_command": f"lbsc-fmi replay {o.key}"})
        for o in outcomes
    ]
    report = SimpleNamespace(scenarios=outcomes, requirements=[SimpleNamespace(id=i) for i in ids])
    suggested = failing_worst_first(report)
    assert [o.key for o in suggested] == ["h1-deep", "h1-shallow", "h2"]
    # statistical: no search counterexamples, the worst failing scenario is case 1
    traced = tracing.traced_cases(catalogue, outcomes, [], CCC, RunSettings())
    assert traced[0].outcome.key == suggested[0].key
    assert traced[0].reason.startswith("counterexample")
    # search: its counterexamples, the worst first
    traced = tracing.traced_cases(catalogue, [], outcomes, CCC, RunSettings())
    assert [t.outcome.key for t in traced] == ["h1-deep", "h1-shallow", "h2"]
