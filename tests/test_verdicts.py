"""Verdicts that mean what they say, and the CI gate: N/A, zero tolerance, the exit codes,
JUnit kinds, and `verify`'s progress lines when stderr is a file."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import tomli_w

from lbsc_fmi.problems.ccc import binding
from lbsc_fmi.report.junit import junit_xml
from lbsc_fmi.report.summary import campaign_summary, exit_code, overall_verdict, verdict_line
from lbsc_fmi.verification.campaign.dispatch import phases
from lbsc_fmi.verification.campaign.progress import Progress
from lbsc_fmi.verification.requirements.catalogue import catalogue_from_dict, load_catalogue
from lbsc_fmi.verification.results.outcomes import CampaignReport, Gate, ScenarioOutcome
from lbsc_fmi.verification.results.verdicts import requirement_results

CCC = binding()
QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"
CLI = [sys.executable, "-m", "lbsc_fmi.cli"]


def _outcome(i: int, verdicts: dict[str, str], margins: dict[str, float | None]) -> ScenarioOutcome:
    failed = "fail" in verdicts.values()
    return ScenarioOutcome(
        key=f"k{i}",
        name=f"random-{i}",
        controller="cbf-clf-qp",
        status="failed" if failed else "passed",
        scenario={},
        margins=margins,
        verdicts=verdicts,
    )


def _catalogue(**targets: float):
    """SAF-H1 (the catalogue's 1e-3 unless given), INP-BOUNDS (zero tolerance, 2 %) and
    GP-COV of the CCC catalogue."""
    data = tomllib.loads(CCC.catalogue.read_text())
    keep = {"SAF-H1", "INP-BOUNDS", "GP-COV"}
    data["requirement"] = [r for r in data["requirement"] if r["id"] in keep]
    for r in data["requirement"]:
        r["target"] = targets.get(r["id"].replace("-", "_"), r["target"])
    return catalogue_from_dict(data, CCC)


def _report(n: int, saf_fail: int = 0, mode: str = "statistical", **targets: float):
    outcomes = [
        _outcome(
            i,
            {"SAF-H1": "fail" if i < saf_fail else "pass", "INP-BOUNDS": "pass", "GP-COV": "n/a"},
            {"SAF-H1": -0.1 if i < saf_fail else 0.5, "INP-BOUNDS": 10.0, "GP-COV": None},
        )
        for i in range(n)
    ]
    reqs = requirement_results(_catalogue(**targets), outcomes, mode)
    return CampaignReport(
        title="t", mode=mode, controller="cbf-clf-qp", requirements=reqs, scenarios=tuple(outcomes)
    )


def _gated(report: CampaignReport, accept: bool = False, strict: bool = False) -> CampaignReport:
    return dataclasses.replace(
        report, gate=Gate(accept_inconclusive=accept, fail_on_violation=strict)
    )


def _junit(
    report: CampaignReport, accept: bool = False, strict: bool = False
) -> dict[str, tuple[str, str]]:
    suite = ET.fromstring(junit_xml(_gated(report, accept, strict)).encode())
    out = {}
    for case in suite.iter("testcase"):
        rid = case.get("name", "").split(":")[0]
        child = case.find("failure")
        child = child if child is not None else case.find("skipped")
        out[rid] = ("passed", "") if child is None else (child.tag, child.get("message", ""))
    return out


def test_a_two_scenario_campaign_passes_nothing():
    report = _report(2)
    verdicts = {r.id: r.verdict for r in report.requirements}
    assert verdicts == {"SAF-H1": "INCONCLUSIVE", "INP-BOUNDS": "INCONCLUSIVE", "GP-COV": "N/A"}
    inp = next(r for r in report.requirements if r.id == "INP-BOUNDS")
    assert inp.zero_tolerance and inp.more_to_pass == 183 - 2 and "181 more" in inp.evidence
    assert exit_code(report) == 3 and exit_code(_gated(report, accept=True)) == 0


def test_na_is_shown_skipped_and_left_out_of_the_overall_verdict():
    report = _report(200, SAF_H1=0.02)  # 200 clean runs show p <= 2 %
    gp = next(r for r in report.requirements if r.id == "GP-COV")
    assert gp.verdict == "N/A" and gp.n == 0 and gp.not_applicable == 200
    assert overall_verdict(report.requirements) == "PASS" and exit_code(report) == 0
    kinds = _junit(report)
    assert kinds["GP-COV"][0] == "skipped" and "applies to no in-envelope run" in kinds["GP-COV"][1]
    assert kinds["SAF-H1"] == kinds["INP-BOUNDS"] == ("passed", "")
    summary = campaign_summary(report)
    assert summary["verdict"] == "PASS" and summary["exit_code"] == 0
    assert "Clopper-Pearson" in summary["verdict_rule"] and summary["in_envelope_violations"] == []
    assert "1 not applicable (N/A)" in verdict_line(report)


def test_inconclusive_exits_3_and_is_a_junit_failure_unless_accepted():
    report = _report(50, SAF_H1=0.02)
    assert overall_verdict(report.requirements) == "INCONCLUSIVE" and exit_code(report) == 3
    kind, message = _junit(report)["SAF-H1"]
    assert kind == "failure" and "133 more violation-free" in message
    kind, message = _junit(report, accept=True)["SAF-H1"]
    assert kind == "skipped" and message.startswith("INCONCLUSIVE (accepted):")
    assert exit_code(_gated(report, accept=True)) == 0


def test_the_exit_code_follows_the_verdicts_and_violations_within_a_target_are_listed():
    """3 violations in 285 against a 2 % target: INCONCLUSIVE, so exit 3 (0 accepted), not 1;
    listed at the top of verdict_line, in summary.json and in the JUnit case's system-out.
    --fail-on-violation makes them exit 1 and a JUnit failure. A PASS with violations (the
    certification campaign's STB-CLF: 40 in 3889 against 2 %) exits 0 and still lists them."""
    report = _report(285, saf_fail=3, SAF_H1=0.02)  # [0.2 %, 3.0 %] contains 2 %: INCONCLUSIVE
    saf = next(r for r in report.requirements if r.id == "SAF-H1")
    assert saf.verdict == "INCONCLUSIVE" and saf.more_to_pass and saf.more_to_pass > 0
    assert exit_code(report) == 3 and exit_code(_gated(report, accept=True)) == 0
    assert exit_code(_gated(report, strict=True)) == 1
    assert exit_code(_gated(report, accept=True, strict=True)) == 1
    assert verdict_line(report).startswith(
        "In-envelope violations found: SAF-H1 3 of 285 (INCONCLUSIVE, within its target 0.02)"
    )
    summary = campaign_summary(report)
    assert summary["in_envelope_violations"] == [
        {"requirement": "SAF-H1", "violations": 3, "n": 285, "verdict": "INCONCLUSIVE",
         "target": 0.02, "zero_tolerance": False}
    ]  # fmt: skip
    assert summary["exit_code"] == 3 and summary["gate"]["fail_on_violation"] is False
    assert campaign_summary(_gated(report, strict=True))["exit_code"] == 1
    assert _junit(report)["SAF-H1"][0] == "failure"  # INCONCLUSIVE, not accepted
    assert _junit(report, accept=True)["SAF-H1"][0] == "skipped"
    kind, message = _junit(report, accept=True, strict=True)["SAF-H1"]
    assert kind == "failure" and "--fail-on-violation" in message
    passing = _report(3889, saf_fail=40, SAF_H1=0.02)
    assert next(r for r in passing.requirements if r.id == "SAF-H1").verdict == "PASS"
    assert exit_code(passing) == 0 and exit_code(_gated(passing, strict=True)) == 1
    suite = ET.fromstring(junit_xml(passing).encode())
    case = next(c for c in suite.iter("testcase") if c.get("name", "").startswith("SAF-H1"))
    assert case.find("failure") is None and "40 in-envelope violation(s)" in case.findtext(
        "system-out", ""
    )


def test_the_catalogues_safety_target_needs_the_certification_campaign():
    """SAF-H1's catalogue target is 1e-3: the default campaign's 200 clean scenarios are
    INCONCLUSIVE on it, naming the 3688 it needs (what campaigns/certify.toml is sized for);
    3688 clean ones PASS; a violation in 285 (lower bound 2.2e-3 > 1e-3) FAILs."""
    small = next(r for r in _report(200).requirements if r.id == "SAF-H1")
    assert small.target == 0.001 and small.verdict == "INCONCLUSIVE"
    assert small.more_to_pass == 3688 - 200 and "n = 3688 in all" in small.evidence
    certified = next(r for r in _report(3688).requirements if r.id == "SAF-H1")
    assert certified.verdict == "PASS" and certified.upper_bound <= 0.001
    assert next(r for r in _report(3687).requirements if r.id == "SAF-H1").verdict != "PASS"
    failed = next(r for r in _report(285, saf_fail=3).requirements if r.id == "SAF-H1")
    assert failed.verdict == "FAIL" and failed.lower_bound > 0.001


def test_search_mode_never_passes():
    report = _report(40, mode="search")
    verdicts = {r.id: r.verdict for r in report.requirements}
    assert verdicts == {"SAF-H1": "NO COUNTEREXAMPLE", "INP-BOUNDS": "NO COUNTEREXAMPLE",
                        "GP-COV": "N/A"}  # fmt: skip
    saf = next(r for r in report.requirements if r.id == "SAF-H1")
    assert "40 in-envelope" in saf.evidence and "closest margin 0.5 m" in saf.evidence
    assert saf.upper_bound is None
    assert overall_verdict(report.requirements) == "NO COUNTEREXAMPLE" and exit_code(report) == 3
    assert _junit(report)["SAF-H1"][0] == "failure"
    assert exit_code(_report(40, saf_fail=1, mode="search")) == 1


def test_the_html_report_leads_with_the_violations_and_states_the_rule():
    from lbsc_fmi.report.html import render_campaign_report

    html = render_campaign_report(_report(285, saf_fail=3))
    banner = html.index('id="in-envelope-violations"')
    assert banner < html.index('id="requirements"') and "SAF-H1</a>: 3 of 285" in html
    assert "Verdict rule:" in html and "zero tolerance: any violation fails" in html
    assert ">N/A<" in html and "Why this target:" in html
    assert 'id="in-envelope-violations"' not in render_campaign_report(_report(200))


def test_phases_put_the_controller_under_verification_first():
    from lbsc_fmi.verification.campaign.tasks import EvaluationTask

    tasks = [
        EvaluationTask(key=f"{c}{i}", index=i, controller=c, scenario={}, catalogue={})
        for i in range(3)
        for c in ("gpas", "cbf-clf-qp", "lbsc")
        if not (c == "gpas" and i == 2)
    ]
    got = [(name, len(group)) for name, group in phases(tasks, "verify cbf-clf-qp")]
    assert got == [("verify cbf-clf-qp", 3), ("compare gpas", 2), ("compare lbsc", 3)]


def test_progress_log_lines_when_not_a_terminal(tmp_path):
    path = tmp_path / "log"
    with path.open("w") as stream:
        bar = Progress(40, "verify lbsc", stream=stream, log_every=0.05)
        assert bar.log and bar.enabled
        for i in range(40):
            bar.update("failed" if i == 3 else "passed")
        time.sleep(0.2)  # the ticker writes while nothing finishes
        bar.close()
    lines = path.read_text().splitlines()
    assert lines[0] == "verify lbsc: started, 40 to evaluate"
    assert sum("(100%)" in ln for ln in lines) >= 1 and len(lines) >= 21  # every 5 %
    assert "40/40 (100%), 1 failing, 0 errors so far" in lines[-1]
    assert all("\r" not in ln for ln in lines)


def _write_generous_catalogue(path: Path) -> Path:
    """INP-BOUNDS and RT-SOLVED at a generous claimed bound (p <= 50 %: 6 clean runs show
    it at 95 %) and GP-COV (N/A for cbf-clf-qp): the requirements a nominal controller meets."""
    data = tomllib.loads(CCC.catalogue.read_text())
    keep = {"INP-BOUNDS", "RT-SOLVED", "GP-COV"}
    data["requirement"] = [r for r in data["requirement"] if r["id"] in keep]
    for r in data["requirement"]:
        r["target"] = 0.5
        r["rationale"] = "a test target, generous so that six scenarios can show it"
    path.write_text(tomli_w.dumps(data))
    load_catalogue(path, CCC)
    return path


def _verify(out: Path, examples: int, *extra: str, stderr=subprocess.PIPE):
    args = [*CLI, "verify", "--controller", "cbf-clf-qp", "--examples", str(examples)]
    args += ["--workers", "2", "--campaign", str(QUICK), "--out", str(out), *extra]
    return subprocess.run(args, stdout=subprocess.PIPE, stderr=stderr, text=True, timeout=600)


@pytest.mark.slow
def test_nominal_controller_exits_0_only_when_its_applicable_requirements_pass(tmp_path):
    catalogue = _write_generous_catalogue(tmp_path / "requirements.toml")
    run = _verify(tmp_path / "six", 6, "--catalogue", str(catalogue), "--no-compare")
    assert run.returncode == 0, run.stdout + run.stderr
    summary = json.loads((tmp_path / "six" / "summary.json").read_text())
    verdicts = {r["id"]: r["verdict"] for r in summary["requirements"]}
    assert verdicts == {"INP-BOUNDS": "PASS", "RT-SOLVED": "PASS", "GP-COV": "N/A"}
    assert summary["verdict"] == "PASS"
    # three scenarios cannot show p <= 50 %: INCONCLUSIVE, exit 3, a JUnit failure
    run = _verify(tmp_path / "three", 3, "--catalogue", str(catalogue), "--no-compare")
    assert run.returncode == 3, run.stdout + run.stderr
    assert "overall verdict: INCONCLUSIVE; exit 3" in run.stdout
    suite = ET.parse(tmp_path / "three" / "junit.xml").getroot()
    kinds = {c.get("name", "").split(":")[0]: c[0].tag for c in suite.iter("testcase")}
    assert kinds == {"INP-BOUNDS": "failure", "RT-SOLVED": "failure", "GP-COV": "skipped"}
    again = _verify(
        tmp_path / "three",
        3,
        "--catalogue",
        str(catalogue),
        "--no-compare",
        "--accept-inconclusive",
    )
    assert again.returncode == 0, again.stdout + again.stderr
    suite = ET.parse(tmp_path / "three" / "junit.xml").getroot()
    assert suite.get("failures") == "0" and suite.get("skipped") == "3"


def test_verify_with_stderr_to_a_file_writes_progress_lines_while_it_runs(tmp_path):
    log = tmp_path / "log"
    args = [*CLI, "verify", "--controller", "cbf-clf-qp", "--examples", "2", "--workers", "2"]
    args += ["--campaign", str(QUICK), "--out", str(tmp_path / "out")]
    with log.open("w") as stderr:
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=stderr, text=True)
        seen_while_running = False
        while proc.poll() is None:
            if "verify cbf-clf-qp: started" in log.read_text():
                seen_while_running = True
            time.sleep(0.1)
        stdout = proc.stdout.read() if proc.stdout else ""
    assert proc.returncode in (1, 3), stdout + log.read_text()
    text = log.read_text()
    assert seen_while_running, text
    assert "verify cbf-clf-qp: 2/2 (100%)" in text and "\r" not in text
    # one phase per controller, each with its own count (the quick campaign compares lbsc)
    assert "compare lbsc: 2/2 (100%)" in text and "4/4" not in text
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "PASS" not in {r["verdict"] for r in summary["requirements"]}
