"""The typed seams: a run's :class:`RunSummary` (its ``to_dict`` is the JSON layout the
summary.json files, the reproduction report and a campaign's metrics have always had), the
paper's claims judged from it, the QP status codes and the verdict and status enums (plain
strings in JSON and in the result store, members again when read back)."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lbsc_fmi.binding import load_problem
from lbsc_fmi.cli import main
from lbsc_fmi.control.base import QpStatus
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.experiments import compare, format_phase_table, problem_report, simulate
from lbsc_fmi.master.status import RunStatus
from lbsc_fmi.master.summary import RunSummary
from lbsc_fmi.problems.ccc import binding, paper_scenario
from lbsc_fmi.problems.ccc.claims import paper_claims
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome, ScenarioStatus, ScenarioVerdict
from lbsc_fmi.verification.results.store import ResultStore

#: summary.json's keys, in their order (CCC: one safety quantity, the headway)
SUMMARY_KEYS = [
    "problem",
    "scenario",
    "controller",
    "coupling",
    "zero_first_inputs",
    "clock",
    "engine",
    "status",
    "reason",
    "failed_step",
    "steps",
    "steps_planned",
    "phases",
    "tracked",
    "reference",
    "mae",
    "min_headway",
    "max_headway",
    "safety_violation_steps",
    "gp_coverage",
    "qp_fallback_steps",
    "step_time_us",
    "step_cpu_us",
    "qp_time_us",
    "wall_time_s",
    "fmu",
]
PHASE_KEYS = [
    "name",
    "t_start",
    "t_end",
    "samples",
    "mae",
    "min_headway",
    "max_headway",
    "safety_violation_steps",
]


@pytest.fixture(scope="module")
def paper_runs():
    return compare(paper_scenario(), settings=RunSettings(core="compiled"))


def test_to_dict_is_the_summary_json_layout(paper_runs) -> None:
    for name, (result, summary) in paper_runs.items():
        assert isinstance(summary, RunSummary)
        d = summary.to_dict()
        assert list(d) == SUMMARY_KEYS, name
        assert [list(p) for p in d["phases"]] == [PHASE_KEYS] * 3
        assert list(d["fmu"]) == ["path", "sha256", "token", "fmi_version"]
        for key in ("step_time_us", "step_cpu_us", "qp_time_us"):
            assert list(d[key]) == ["median", "p99"]
        assert type(d["status"]) is str and d["status"] == "completed" and summary.completed
        assert d["controller"] == name and d["steps"] == result.trajectory.n == 5000
        # the values are the run's: the ranges over the steps of each phase and of the run
        traj = result.trajectory
        headway, t = traj["headway"], traj["time"]
        assert (d["min_headway"], d["max_headway"]) == (headway.min(), headway.max())
        for p in d["phases"]:
            inside = headway[(t >= p["t_start"]) & (t < p["t_end"])]
            assert (p["min_headway"], p["max_headway"]) == (inside.min(), inside.max())
        assert sum(p["samples"] for p in d["phases"]) == d["steps"]
        codes = traj["qp_status"]
        assert d["qp_fallback_steps"] == int(np.sum((codes == 1) | (codes == 2)))
        # JSON-ready as it is, and the same text from the attributes as from the dict
        assert json.loads(json.dumps(d, allow_nan=False)) == d
        assert summary.ranges["headway"].min == d["min_headway"]
        assert summary.phases[1].ranges["headway"].max == d["phases"][1]["max_headway"]


#: What this reproduction finds of each of the paper's claims on its scenario (README).
EXPECTED_CLAIMS = [
    ("LBSC keeps the headway inside [25, 100] m in every phase", True),
    ("LBSC-N violates the headway constraint in phases 2 and 3", False),
    ("LBSC's tracking MAE is well below CBF-CLF-QP's", True),
    ("LBSC's tracking MAE is well below GPAS's", False),
    ("In phase 1 LBSC converges to v_d faster than GPAS", False),
    ("LBSC's phase-2 MAE is much larger than its phase-1 MAE (safety wins the conflict)", True),
    ("The true model errors of cars 3 and 4 lie inside the GP's mu +- 3 sigma band", True),
    ("Real-time cost (paper: 2.45 ms per QP, 9.8 ms per step, 49 s per 100-s episode)", None),
    ("LBSC's wheel force is smoother than GPAS's", False),
]


def test_paper_claims_on_the_paper_scenario(paper_runs) -> None:
    summaries = {name: s for name, (_, s) in paper_runs.items()}
    runs = {name: r for name, (r, _) in paper_runs.items()}
    ccc = binding()
    assert ccc.claims is paper_claims
    claims = ccc.claims(summaries, runs)
    assert [(c["claim"], c["reproduced"]) for c in claims] == EXPECTED_CLAIMS
    # the evidence quotes the run's figures (the JSON layout's, read independently here)
    lbsc = summaries["lbsc-paper"].to_dict()
    headway = runs["lbsc-paper"].trajectory["headway"]
    assert claims[0]["evidence"] == (
        f"headway range {headway.min():.2f} .. {headway.max():.2f} m; "
        "violation steps per phase [0, 0, 0]"
    )
    lbsc_n = [p["safety_violation_steps"] for p in summaries["lbsc-n"].to_dict()["phases"]]
    assert lbsc_n[1] > 0 == lbsc_n[2]  # why LBSC-N's claim does not reproduce
    assert f"LBSC-N violation steps per phase {lbsc_n}" in claims[1]["evidence"]
    p1, p2 = (p["mae"] for p in lbsc["phases"][:2])
    assert claims[5]["evidence"] == (
        f"phase 1 {p1:.3f} m/s, phase 2 {p2:.3f} m/s (ratio {p2 / p1:.1f})"
    )
    cov = lbsc["gp_coverage"]
    assert claims[6]["evidence"] == "fraction of steps inside the band: " + ", ".join(
        f"{k} {v:.4f}" for k, v in cov.items()
    )
    # a claim that does not reproduce says why; one that does has nothing to explain
    assert all(bool(c["reason"]) == (c["reproduced"] is False) for c in claims)


def test_qp_status_codes_and_the_solvers_names() -> None:
    assert [(int(s), s.label) for s in QpStatus] == [
        (0, "optimal"),
        (1, "fallback"),
        (2, "invalid-data"),
        (3, "no-qp"),
    ]
    assert QpStatus.from_label("invalid-data") is QpStatus.INVALID_DATA
    assert QpStatus.from_label("solver-failed") is QpStatus.FALLBACK  # any other name
    assert float(QpStatus.NO_QP) == 3.0 and json.dumps(QpStatus.FALLBACK) == "1"


def test_statuses_are_plain_strings_in_json_and_members_read_back(tmp_path) -> None:
    assert (
        RunStatus("fmu-error") is RunStatus.FMU_ERROR and f"{RunStatus.NON_FINITE}" == "non-finite"
    )
    outcome = ScenarioOutcome(
        key="k",
        name="s",
        controller="lbsc",
        status="failed",  # type: ignore[arg-type]
        scenario={"name": "s"},
        margins={"SAF-H1": -0.5, "GP-COV": None},
        verdicts={"SAF-H1": "fail", "GP-COV": "n/a"},  # type: ignore[dict-item]
    )
    assert outcome.status is ScenarioStatus.FAILED
    assert outcome.verdicts == {"SAF-H1": ScenarioVerdict.FAIL, "GP-COV": ScenarioVerdict.NA}
    text = json.dumps(dataclasses.asdict(outcome))
    assert (
        '"status": "failed"' in text and '"verdicts": {"SAF-H1": "fail", "GP-COV": "n/a"}' in text
    )
    store = ResultStore(tmp_path / "results.sqlite", "c", {})
    assert store.put(outcome)
    (back,) = store.outcomes()
    store.close()
    assert back == outcome and back.status is ScenarioStatus.FAILED
    assert back.verdicts["SAF-H1"] is ScenarioVerdict.FAIL
    assert ResultStore.tally(tmp_path / "results.sqlite", "lbsc") == {"failed": 1}


# -- a problem without a set-point -----------------------------------------------------------

BYO = Path(__file__).parent / "data" / "byo"
#: the walkthrough's binding with ``changes``, in a file next to the walkthrough's own
DERIVED = """
import importlib.util
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    "berthing_walkthrough_{stem}", Path(__file__).with_name("problem.py")
)
_walkthrough = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_walkthrough)


def binding():
    return _walkthrough.binding().replace({changes})
"""


@pytest.fixture(scope="module")
def walkthrough(tmp_path_factory) -> Path:
    """A copy of the walkthrough with its ``Vessel.fmu`` built by pythonfmu, and two bindings
    derived from it: ``untracked.py`` (neither ``tracked`` nor ``reference``) and
    ``halfway.py`` (``tracked`` without ``reference``)."""
    root = tmp_path_factory.mktemp("untracked").resolve() / "harbour"
    shutil.copytree(BYO, root, ignore=shutil.ignore_patterns("*.fmu", "__pycache__"))
    built = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", "vessel.py", "-d", "."],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stdout + built.stderr
    for stem, changes in (
        ("untracked", "tracked=None, reference=None"),
        ("halfway", "reference=None"),
    ):
        (root / f"{stem}.py").write_text(DERIVED.format(stem=stem, changes=changes))
    return root


def test_tracked_and_reference_come_together(walkthrough) -> None:
    ccc = binding()
    assert ccc.tracked is not None and ccc.reference is not None and not ccc.problems()
    assert ccc.plotted_traces == (ccc.tracked, *ccc.safety_traces)
    msg = "tracked, reference: give both (the tracked signal and its set-point) or neither"
    assert ccc.replace(reference=None).problems() == [f"{msg}; tracked is given without reference"]
    assert ccc.replace(tracked=None).problems() == [f"{msg}; reference is given without tracked"]
    neither = ccc.replace(tracked=None, reference=None, claims=None)
    assert neither.problems() == [] and neither.plotted_traces == ccc.safety_traces
    assert "v4" not in neither.trace_lines(paper_scenario())
    with pytest.raises(ConfigError, match=r"halfway.py\): tracked, reference: give both"):
        load_problem(str(walkthrough / "halfway.py"))


def test_a_problem_without_a_set_point_simulates_without_an_mae(walkthrough, tmp_path) -> None:
    problem = load_problem(str(walkthrough / "untracked.py"))
    assert problem.tracked is None and problem.reference is None
    scenario = problem.load_scenario().replace(duration=4.0)
    _, summary = simulate(scenario, "lbsc", tmp_path / "sim", problem=problem)
    d = json.loads((tmp_path / "sim" / "summary.json").read_text())
    assert summary.completed and d["steps"] == 200
    # the JSON layout keeps its keys, null
    assert d["tracked"] is None and d["reference"] is None and d["mae"] is None
    assert all(p["mae"] is None for p in d["phases"])
    assert d["min_Vessel.pos_m"] is not None  # the safety ranges as ever
    # the reproduction report: no tracked plot, no MAE chart or column
    found = problem_report(tmp_path / "report", problem=problem, scenario=scenario)
    page = Path(found["files"]["html"]).read_text(encoding="utf-8")
    assert "MAE" not in page and "against its reference" not in page
    assert "Position against its bounds" in page
    table = format_phase_table(found["summaries"])
    assert "MAE" not in table and "min Vessel.pos_m" in table


def test_a_campaign_without_a_set_point_reports_no_mae(walkthrough, tmp_path, capsys) -> None:
    out = tmp_path / "verify"
    code = main(
        ["verify", "--problem", str(walkthrough / "untracked.py"), "--controller", "lbsc",
         "--examples", "2", "--duration", "4", "--workers", "1", "--no-progress",
         "--accept-inconclusive", "--out", str(out)]
    )  # fmt: skip
    printed = capsys.readouterr().out
    assert code == 0, printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenarios"]["errors"] == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Controller comparison" in page and "MAE" not in page
