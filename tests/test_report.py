"""The reports: valid, escaped, self-contained HTML; summary.json and JUnit XML agreeing with it;
plots that survive NaN and keep spikes; ticks that cover the data."""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import html5lib
import numpy as np
import pytest

from lbsc_fmi.binding.analysis import AnalysisSection
from lbsc_fmi.master.status import RunStatus
from lbsc_fmi.master.summary import FmuRecord, PhaseSummary, Quantiles, Range, RunSummary
from lbsc_fmi.problems.ccc import binding, paper_scenario
from lbsc_fmi.report import (
    PaperRun,
    campaign_summary,
    junit_xml,
    overall_verdict,
    render_campaign_report,
    render_paper_report,
    write_campaign_report,
    write_paper_report,
)
from lbsc_fmi.report.campaign import relative_href
from lbsc_fmi.report.downsample import minmax_columns
from lbsc_fmi.report.layout import report_layout
from lbsc_fmi.report.svg import Band, HLine, Series, Span, bar_chart, line_plot
from lbsc_fmi.report.ticks import format_ticks, nice_ticks
from lbsc_fmi.verification.results.outcomes import (
    CampaignReport,
    ControllerComparison,
    RequirementResult,
    ScenarioOutcome,
    TracedCase,
)

EVIL = "<script>alert(1)</script>"
AMP_EVIDENCE = "3 of 200 runs had headway < 25 m & the upper bound 4.2 % > target 1 %."
PHASES = [
    {"name": "phase 1", "start": 0.0, "end": 20.0},
    {"name": "phase 2", "start": 20.0, "end": 70.0},
    {"name": "phase 3", "start": 70.0, "end": 100.0},
]
PAPER = paper_scenario()  # c_delta = 3
LAYOUT = report_layout(binding(), PAPER)  # headway [25, 100] m, u4 +-4855.95 N


# ---------------------------------------------------------------- fake data (realistic shapes)


def _columns(
    n: int = 5000, seed: int = 0, *, car3_predicts: bool = True, k: int = 0
) -> dict[str, list]:
    """One episode's columns; ``k`` makes controllers differ (lag, noise, offset)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    v1 = np.interp(t, [0, 4, 20, 25, 40, 44, 70, 100], [18, 20, 20, 30, 30, 20, 20, 20])
    lagged = np.interp(t - 1.5 - k, t, v1, left=18.0)
    v4 = lagged + 0.3 * k * np.sin(t / 6) + rng.normal(0, 0.05, n)
    headway = 60 + 22 * np.sin(t / 9) - 4 * k * np.sin(t / 5) + rng.normal(0, 0.2, n)
    headway[n // 2] = 24.0  # a one-sample dip below the bound
    u4 = np.clip(900 * np.sin(t / 3 + k) + rng.normal(0, 60 + 120 * k, n), -4855.95, 4855.95)
    cols: dict[str, np.ndarray] = {
        "time": t,
        "v1": v1,
        "v4": v4,
        "headway": headway,
        "u4": u4,
        "V": 0.5 * (v4 - 20.0) ** 2,
        "f_roll": np.interp(
            t,
            [0, 10, 10.001, 45, 45.001, 75, 75.001, 100],
            [0.015, 0.015, 0.025, 0.025, 0.035, 0.035, 0.02, 0.02],
        ),
        "g_dtheta": np.where(t >= 70, 2.5 * np.sin(0.5 * t), 0.0),
    }
    for ch, scale in (("car4", 0.4), ("car3", 0.3)):
        smooth = scale * np.sin(t / 4) + 0.1 * np.sin(t / 1.3)
        err = smooth + rng.normal(0, 0.03, n)
        mu = np.convolve(smooth, np.ones(25) / 25, mode="same")
        sigma = 0.04 + 0.03 * np.abs(np.sin(t / 7))
        mu[:30] = np.nan  # no prediction before the window is full
        sigma[:30] = np.nan
        if ch == "car3" and not car3_predicts:
            mu[:] = np.nan
        cols[f"mu_{ch}"], cols[f"sigma_{ch}"], cols[f"error_{ch}"] = mu, sigma, err
    cols["headway"][n // 5 : n // 5 + 40] = np.nan  # a gap in the record
    return {k: v.tolist() for k, v in cols.items()}


def _requirements() -> tuple[RequirementResult, ...]:
    def req(rid: str, title: str, verdict: str, violations: int, evidence: str, **kw: object):
        base = dict(
            id=rid,
            title=title,
            statement=f"The statement of {rid}.",
            monitor=f"mon_{rid}",
            verdict=verdict,
            n=200,
            violations=violations,
            confidence=0.95,
            target=0.01,
            lower_bound=0.0,
            upper_bound=0.0148,
            worst_margin=1.2,
            margin_unit="m",
            evidence=evidence,
        )
        base.update(kw)
        return RequirementResult(**base)  # type: ignore[arg-type]

    return (
        req(
            "SAF-H1",
            "Minimum headway",
            "FAIL",
            3,
            AMP_EVIDENCE,
            lower_bound=0.0031,
            upper_bound=0.042,
            worst_margin=-1.0,
            outside_envelope=7,
            errors=1,
        ),
        req(
            "SAF-H2", "Maximum headway", "PASS", 0, "No violation in 200 runs.", upper_bound=0.0083
        ),
        req(
            "STB-CLF",
            "CLF decay",
            "INCONCLUSIVE",
            0,
            "Too few runs for the target.",
            n=50,
            upper_bound=0.058,
            worst_margin=0.02,
            margin_unit="m²/s³",
        ),
        req(
            "INP-U",
            "Input bounds",
            "PASS",
            0,
            "u4 stayed inside its bounds.",
            worst_margin=12.5,
            margin_unit="N",
        ),
        req(
            "RT-QP",
            "QP within 20 ms",
            "PASS",
            0,
            "p99 QP time 0.3 ms.",
            margin_unit="ms",
            worst_margin=19.1,
            not_applicable=4,
        ),
        req(
            "GP-COV",
            "GP band coverage",
            "INCONCLUSIVE",
            0,
            "No GP (nan margin).",
            n=0,
            lower_bound=None,
            upper_bound=None,
            worst_margin=float("nan"),
            margin_unit="",
            not_applicable=200,
        ),
    )


def _outcome(i: int, status: str, **kw: object) -> ScenarioOutcome:
    ids = [r.id for r in _requirements()]
    margins: dict[str, float | None] = {rid: 1.0 + 0.1 * i for rid in ids}
    margins["GP-COV"] = None
    verdicts = {rid: "pass" for rid in ids}
    verdicts["GP-COV"] = "n/a"
    if status == "failed":
        margins["SAF-H1"] = -0.2 - 0.1 * i
        verdicts["SAF-H1"] = "fail"
    base: dict[str, object] = dict(
        key=f"k{i:04d}",
        name=f"random-{i}",
        controller="LBSC",
        status=status,
        scenario={"name": f"random-{i}", "phases": PHASES, "plant": {"M": 1650.0}},
        margins=margins,
        verdicts=verdicts,
        index=i,
        wall_time=0.5,
        replay_file=f"counterexamples/random-{i}.toml",
        replay_command=f"lbsc-fmi replay counterexamples/random-{i}.toml --controller LBSC",
        metrics={"mae": {"phase 1": 0.1, "phase 2": 1.4}, "min_headway": 25.3},
    )
    base.update(kw)
    return ScenarioOutcome(**base)  # type: ignore[arg-type]


def _outcomes() -> tuple[ScenarioOutcome, ...]:
    out = [_outcome(i, "passed") for i in range(40)]
    out[3] = _outcome(3, "failed", name=EVIL)
    out[7] = _outcome(7, "failed")
    out[9] = _outcome(9, "failed", replay_file="https://evil.example/x.toml")
    out[11] = _outcome(
        11,
        "error",
        error="FmuStepError: step failed\x1b[31m\x00\nTraceback ...",
        margins={},
        verdicts={},
    )
    out[12] = _outcome(
        12,
        "outside_envelope",
        envelope_violations=("ENV-BRAKE: lead brakes at 9 m/s2 > 2.94 m/s2",),
    )
    return tuple(out)


def _report(traced: int = 3, n: int = 5000) -> CampaignReport:
    outcomes = _outcomes()
    cases = [
        TracedCase(outcomes[3], _columns(n, 1), PAPER, "counterexample (shrunk)"),
        TracedCase(
            outcomes[9],
            _columns(n, 2, car3_predicts=False),
            PAPER,
            "counterexample with an external replay file",
        ),
        TracedCase(outcomes[20], _columns(n, 3), PAPER, "worst margin of SAF-H2"),
    ][:traced]
    return CampaignReport(
        title="LBSC safety campaign & friends <v1>",
        mode="statistical",
        controller="LBSC",
        requirements=_requirements(),
        scenarios=outcomes,
        traced=tuple(cases),
        binding=binding(),
        base=PAPER,
        comparison=(
            ControllerComparison("LBSC", 200, 0.015, 0.6, 0.42),
            ControllerComparison("LBSC-N", 200, 0.31, 4.2, 0.35),
            ControllerComparison("CBF-CLF-QP", 200, None, None, float("nan"), errors=2),
        ),
        provenance={
            "code": {"version": "0.1.0", "git": "54b0723", "dirty": True},
            "fmu": {"sha256": "ab" * 32, "fmi_version": 2},
            "packages": {"numpy": "2.4", "fmpy": "0.3.20"},
            "seeds": [0, 1, 2],
            "scenario files": [{"path": "a.toml", "sha256": "cd" * 8}],
            "inf": float("inf"),
        },
        notes=("Shrinking took 12 s.", "A note with <b>markup</b>."),
    )


def _paper_runs(n: int = 5000) -> dict[str, PaperRun]:
    runs = {}
    for k, name in enumerate(["LBSC", "LBSC-N", "CBF-CLF-QP", "GPAS"]):
        cols = _columns(n, 10 + k, k=k)
        phases = tuple(
            PhaseSummary(
                name=p["name"],
                t_start=p["start"],
                t_end=p["end"],
                samples=n // 3,
                mae=[0.1, 1.5, 0.3][j] * (1 + k),
                ranges={"headway": Range(25.0 + k - 2 * (k == 1), 95.0)},
                safety_violation_steps=12 * (k == 1),
            )
            for j, p in enumerate(PHASES)
        )
        summary = RunSummary(
            problem="ccc",
            scenario="paper",
            controller=name,
            coupling="gauss-seidel",
            zero_first_inputs=False,
            clock="exact",
            engine="native",
            status=RunStatus.COMPLETED,
            reason=None,
            failed_step=None,
            steps=n,
            steps_planned=n,
            phases=phases,
            tracked="v4",
            reference=30.0,
            mae=None,
            ranges={"headway": Range(24.1, 95.0)},
            safety_violation_steps=12 * (k == 1),
            gp_coverage={"car4": 0.995, "car3": None if k == 2 else 0.99},
            qp_fallback_steps=0,
            step_time_us=Quantiles(310.0 + k, 900.0),
            step_cpu_us=Quantiles(300.0 + k, 880.0),
            qp_time_us=Quantiles(40.0, float("nan")),
            wall_time_s=1.5,
            fmu=FmuRecord("plant.fmu", "ab" * 32, "token", "3.0"),
        )
        runs[name] = PaperRun(name, cols, summary)
    return runs


PAPER_CLAIMS = [
    {
        "claim": "LBSC keeps the headway in [25, 100] m in every phase",
        "reproduced": True,
        "evidence": "0 violation steps",
    },
    {
        "claim": "LBSC-N violates it in phases 2 & 3",
        "reproduced": False,
        "evidence": "violations only in phase 2 (< expected)",
    },
    {"claim": "GP band covers the true error", "reproduced": None, "evidence": EVIL},
]


# ---------------------------------------------------------------- helpers


def _parse(text: str) -> ET.Element:
    """Strict HTML5 parse: any parse error raises."""
    parser = html5lib.HTMLParser(strict=True, namespaceHTMLElements=False)
    return parser.parse(text)


def _text(el: ET.Element) -> str:
    return " ".join("".join(el.itertext()).split())


def _local(tag: object) -> str:
    return tag.split("}")[-1] if isinstance(tag, str) else ""


@pytest.fixture(scope="module")
def campaign() -> CampaignReport:
    return _report()


@pytest.fixture(scope="module")
def campaign_html(campaign: CampaignReport) -> str:
    return render_campaign_report(campaign)


@pytest.fixture(scope="module")
def campaign_dom(campaign_html: str) -> ET.Element:
    return _parse(campaign_html)


@pytest.fixture(scope="module")
def paper_html() -> str:
    return render_paper_report(
        _paper_runs(),
        layout=LAYOUT,
        claims=PAPER_CLAIMS,
        provenance={"code": {"git": "54b0723"}, "seed": 0},
    )


@pytest.fixture(scope="module")
def paper_dom(paper_html: str) -> ET.Element:
    return _parse(paper_html)


# ---------------------------------------------------------------- HTML validity and content


def test_campaign_report_is_valid_html(campaign_dom: ET.Element) -> None:
    assert campaign_dom.find(".//h1") is not None
    assert campaign_dom.findall(".//{http://www.w3.org/2000/svg}svg")


def test_paper_report_is_valid_html(paper_dom: ET.Element) -> None:
    svgs = paper_dom.findall(".//{http://www.w3.org/2000/svg}svg")
    assert len(svgs) >= 9  # Fig. 2 (3), Fig. 3 (2), Fig. 4 (4)


def test_strict_parser_rejects_broken_html() -> None:
    with pytest.raises(html5lib.html5parser.ParseError):
        _parse("<!DOCTYPE html><html><body><p>x</div></body></html>")


def test_every_requirement_row_shows_its_verdict(
    campaign: CampaignReport, campaign_dom: ET.Element
) -> None:
    table = next(t for t in campaign_dom.iter("table") if "requirements" in t.get("class", ""))
    rows, evidence = {}, {}
    trs = list(table.iter("tr"))
    for tr, following in zip(trs, [*trs[1:], None], strict=True):
        cells = [c for c in tr if c.tag in ("th", "td")]
        if cells and tr.get("id", "").startswith("req-"):
            rows[_text(cells[0])] = [_text(c) for c in cells]
            assert following is not None and "evidence-row" in following.get("class", "")
            evidence[_text(cells[0])] = _text(following)
    for req in campaign.requirements:
        assert req.id in rows, req.id
        assert rows[req.id][2] == req.verdict
        assert rows[req.id][3] == f"{req.violations} / {req.n}"
        assert req.evidence in evidence[req.id]
    overall = next(e for e in campaign_dom.iter() if e.get("id") == "overall-verdict")
    assert "Overall verdict: FAIL" in _text(overall)


def test_user_text_is_escaped(campaign_html: str, campaign_dom: ET.Element) -> None:
    assert EVIL not in campaign_html
    assert "<b>markup</b>" not in campaign_html
    assert "<v1>" not in campaign_html and "&lt;v1&gt;" in campaign_html
    text = _text(campaign_dom)
    assert EVIL in text
    assert AMP_EVIDENCE in text
    assert "A note with <b>markup</b>." in text
    assert not [e for e in campaign_dom.iter() if _local(e.tag) == "script"]
    names = [_text(e) for e in campaign_dom.iter() if "scenario-name" in e.get("class", "")]
    assert EVIL in names


def test_paper_text_is_escaped(paper_html: str, paper_dom: ET.Element) -> None:
    assert EVIL not in paper_html
    assert EVIL in _text(paper_dom)
    assert not [e for e in paper_dom.iter() if _local(e.tag) == "script"]


_SCHEME = re.compile(r"^\s*([a-zA-Z][a-zA-Z0-9+.-]*:|//)")


@pytest.mark.parametrize("which", ["campaign", "paper"])
def test_no_external_reference(which: str, request: pytest.FixtureRequest) -> None:
    dom: ET.Element = request.getfixturevalue(f"{which}_dom")
    html: str = request.getfixturevalue(f"{which}_html")
    links = []
    for el in dom.iter():
        for attr, value in el.attrib.items():
            if _local(attr) in ("src", "href", "action", "srcset", "data", "poster"):
                links.append(value)
                assert not _SCHEME.match(value), (attr, value)
    for css in re.findall(r"url\(\s*['\"]?([^)'\"]*)", html):
        assert css.startswith("#"), css  # only in-document references (SVG patterns)
    assert "@import" not in html
    if which == "campaign":
        assert "counterexamples/random-3.toml" in links  # relative replay link is kept
        assert "https://evil.example/x.toml" in _text(dom)  # shown, but not linked


def test_relative_href() -> None:
    assert relative_href("cx/a b.toml") == "cx/a%20b.toml"
    assert relative_href("../x.toml") == "../x.toml"
    for bad in (
        "https://x.org/a",
        "//x.org/a",
        "/etc/passwd",
        "javascript:alert(1)",
        "C:\\x.toml",
        "",
        None,
    ):
        assert relative_href(bad) is None, bad


def test_all_nan_gp_channel_is_skipped_with_note(campaign_dom: ET.Element) -> None:
    case2 = next(e for e in campaign_dom.iter() if e.get("id") == "case-2")
    assert "GP channel car3: the GP mean is NaN throughout" in _text(case2)
    titles = [_text(t) for t in case2.iter("{http://www.w3.org/2000/svg}title")]
    assert any("car 4" in t for t in titles)
    assert not any("car 3" in t for t in titles)


def test_outcomes_list_has_every_scenario(
    campaign: CampaignReport, campaign_dom: ET.Element
) -> None:
    table = next(t for t in campaign_dom.iter("table") if "outcomes" in t.get("class", ""))
    body_rows = [tr for tr in table.iter("tr") if tr.find("td") is not None]
    assert len(body_rows) == len(campaign.scenarios)
    assert "failed" in _text(body_rows[0])  # failures first


# ---------------------------------------------------------------- the three files agree


def test_summary_and_junit_agree_with_html(campaign: CampaignReport, tmp_path: Path) -> None:
    paths = write_campaign_report(campaign, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "junit.xml",
        "report.html",
        "summary.json",
    ]

    def no_nan(token: str) -> None:
        raise AssertionError(f"non-standard JSON constant {token}")

    summary = json.loads(paths["summary"].read_text(), parse_constant=no_nan)
    suite = ET.parse(paths["junit"]).getroot()
    dom = _parse(paths["html"].read_text())

    html_verdicts = {}
    for tr in dom.iter("tr"):
        cells = [c for c in tr if c.tag in ("th", "td")]
        if tr.get("id", "").startswith("req-"):
            html_verdicts[_text(cells[0])] = _text(cells[2])
    json_verdicts = {r["id"]: r["verdict"] for r in summary["requirements"]}
    junit_verdicts = {}
    for case in suite.iter("testcase"):
        rid = case.get("name", "").split(":")[0]
        failure = case.find("failure")  # its type: FAIL or INCONCLUSIVE (not accepted)
        kind = (
            failure.get("type")
            if failure is not None
            else ("N/A" if case.find("skipped") is not None else "PASS")
        )
        junit_verdicts[rid] = kind
        assert case.get("classname") == "requirements"
    expected = {r.id: r.verdict for r in campaign.requirements}
    assert html_verdicts == json_verdicts == junit_verdicts == expected

    verdicts = list(expected.values())
    assert suite.tag == "testsuite"
    assert suite.get("name") == "lbsc-fmi verification: LBSC"
    assert int(suite.get("tests", "-1")) == len(verdicts)
    assert int(suite.get("failures", "-1")) == verdicts.count("FAIL") + verdicts.count(
        "INCONCLUSIVE"
    )
    assert int(suite.get("skipped", "-1")) == verdicts.count("N/A")
    assert summary["verdict"] == "FAIL"
    assert summary["scenarios"] == campaign.counts()
    failure = next(c for c in suite.iter("testcase") if c.find("failure") is not None)
    assert failure.find("failure").get("message") == AMP_EVIDENCE  # type: ignore[union-attr]
    assert [c["name"] for c in summary["counterexamples"]] == [EVIL, "random-7", "random-9"]
    gp = next(r for r in summary["requirements"] if r["id"] == "GP-COV")
    assert gp["worst_margin"] is None and gp["upper_bound"] is None
    assert summary["provenance"]["inf"] is None


def test_junit_survives_control_characters(campaign: CampaignReport) -> None:
    req = campaign.requirements[0]
    bad = RequirementResult(**{**req.__dict__, "evidence": "bell \x07 & <tag> \x1b[0m"})
    report = CampaignReport(**{**campaign.__dict__, "requirements": (bad,)})
    root = ET.fromstring(junit_xml(report).encode())
    assert "& <tag>" in root.find(".//failure").get("message", "")  # type: ignore[union-attr]
    _parse(render_campaign_report(report))


def test_overall_verdict() -> None:
    reqs = _requirements()
    assert overall_verdict(reqs) == "FAIL"
    assert overall_verdict([r for r in reqs if r.verdict != "FAIL"]) == "INCONCLUSIVE"
    assert overall_verdict([r for r in reqs if r.verdict == "PASS"]) == "PASS"
    assert overall_verdict([]) == "INCONCLUSIVE"


def test_empty_traced_and_no_comparison_render() -> None:
    report = CampaignReport(
        title="empty", mode="search", controller="LBSC", requirements=(), scenarios=()
    )
    dom = _parse(render_campaign_report(report))
    assert "No traced cases" in _text(dom)
    assert "No requirement was evaluated" in _text(dom)
    assert campaign_summary(report)["verdict"] == "INCONCLUSIVE"


def test_paper_report_files(tmp_path: Path) -> None:
    runs = _paper_runs(n=800)
    paths = write_paper_report(
        runs, tmp_path, layout=LAYOUT, claims=PAPER_CLAIMS, provenance={"seed": 0}
    )
    summary = json.loads(paths["summary"].read_text())
    assert list(summary["controllers"]) == list(runs)
    assert summary["controllers"]["LBSC"]["qp_time_us"]["p99"] is None
    assert summary["claims"][2]["reproduced"] is None
    dom = _parse(paths["html"].read_text())
    phase_table = next(t for t in dom.iter("table") if "phases" in t.get("class", ""))
    rows = [[_text(c) for c in tr] for tr in phase_table.iter("tr") if tr.find("td") is not None]
    assert len(rows) == 4 * (3 + 1)  # three phases and the whole episode each
    assert ["GPAS", "phase 2", "20\u201370", "6.00", "28.0", "95.0", "0"] in rows
    assert ["LBSC-N", "phase 3", "70\u2013100", "0.600", "24.0", "95.0", "12"] in rows
    assert ["LBSC-N", "whole episode", "0\u2013100", "\u2014", "24.1", "95.0", "12"] in rows


def test_paper_report_without_gp_run() -> None:
    runs = {k: v for k, v in _paper_runs(n=300).items() if k == "GPAS"}
    runs["GPAS"].columns["mu_car4"] = [math.nan] * 300
    runs["GPAS"].columns["mu_car3"] = [math.nan] * 300
    dom = _parse(render_paper_report(runs, layout=LAYOUT, gp_controller="LBSC"))
    assert "No run of LBSC" in _text(dom)


# ---------------------------------------------------------------- SVG plotting


def _svg(text: str) -> ET.Element:
    """Inline SVG is also well-formed XML (no namespace needed inline)."""
    return ET.fromstring(text)


def _polyline_points(root: ET.Element) -> list[np.ndarray]:
    out = []
    for pl in root.iter("polyline"):
        pts = [tuple(map(float, p.split(","))) for p in pl.get("points", "").split()]
        out.append(np.array(pts))
    return out


def test_downsampling_keeps_a_single_sample_spike() -> None:
    n = 5000
    t = np.arange(n) * 0.02
    y = np.sin(t / 7) + np.random.default_rng(0).normal(0, 0.01, n)
    y[2345] = 8.0
    y[4000] = -8.0
    px = np.linspace(0, 700, n)
    rx, ry = minmax_columns(px, y * -20.0)
    assert len(rx) < 1500
    assert ry.min() == pytest.approx(-160.0) and ry.max() == pytest.approx(160.0)

    svg = line_plot([Series("y", t, y)], title="spike", x_label="t [s]", y_label="y")
    (pts,) = _polyline_points(_svg(svg))
    assert len(pts) < 1500
    frame = [r for r in _svg(svg).iter("rect") if r.get("fill") == "none"][-1]
    top = float(frame.get("y", "nan"))
    height = float(frame.get("height", "nan"))
    # y ticks run from -10 to 10 with the 2 % headroom: the spikes sit one tenth inside.
    assert pts[:, 1].min() == pytest.approx(top + 0.1 * height, abs=0.2)
    assert pts[:, 1].max() == pytest.approx(top + 0.9 * height, abs=0.2)
    assert len(svg) < 40_000


def test_nan_breaks_the_line_and_never_crashes() -> None:
    y = np.sin(np.arange(1000) / 50.0)
    y[300:320] = np.nan
    y[600] = np.nan
    y[800:] = np.nan
    y[900] = 0.5  # an isolated sample: a dot
    x = np.arange(1000.0)
    svg = line_plot(
        [Series("y", x, y.tolist())],
        title="t",
        x_label="x",
        y_label="y",
        bands=[Band("b", x, y - 0.1, y + 0.1)],
    )
    root = _svg(svg)
    assert len(_polyline_points(root)) == 3
    assert len(list(root.iter("circle"))) == 1
    assert len(list(root.iter("polygon"))) == 3  # the isolated sample has no band area

    empty = line_plot(
        [Series("nothing", x, [math.nan] * 1000)],
        title="t",
        x_label="x",
        y_label="y",
        hlines=[HLine(25.0, "min 25")],
    )
    assert "no finite data" in empty
    _svg(empty)
    _svg(line_plot([], title="none", x_label="x", y_label="y"))
    _svg(
        line_plot(
            [Series("inf", [0, 1, 2], [math.inf, 1.0, -math.inf])],
            title="t",
            x_label="x",
            y_label="y",
        )
    )


def test_svg_text_is_escaped_and_self_contained() -> None:
    svg = line_plot(
        [Series(EVIL, [0, 1], [0, 1])],
        title="a & b < c",
        x_label="x'\"",
        y_label=EVIL,
        hlines=[HLine(0.5, "<b>")],
        spans=[Span(0, 1, "<i>phase</i>")],
    ) + bar_chart(["<g1>", "g2"], [], title="&", y_label="y")
    assert "<script>" not in svg and "<b>" not in svg and "<i>" not in svg
    for part in svg.split("</svg>")[:-1]:
        root = _svg(part + "</svg>")
        assert root.get("width") == "100%" and root.get("viewBox")
        assert not [e for e in root.iter() if "href" in "".join(e.attrib)]
    texts = " ".join(t.text or "" for t in _svg(svg.split("</svg>")[0] + "</svg>").iter("text"))
    assert EVIL in texts and "<i>phase</i>" in texts


def test_bar_chart_values_and_missing() -> None:
    from lbsc_fmi.report.svg import BarSeries

    svg = bar_chart(
        ["phase 1", "phase 2"],
        [BarSeries("A", [0.1, 2.5]), BarSeries("B", [None, 1.0])],
        title="MAE",
        y_label="MAE [m/s]",
    )
    root = _svg(svg)
    bars = [r for r in root.iter("rect") if (r.get("fill") or "").startswith("url(#")]
    assert len(bars) == 3 + 2  # three bars and two legend swatches
    texts = [t.text for t in root.iter("text")]
    assert "n/a" in texts and "2.50" in texts


@pytest.mark.parametrize(
    ("lo", "hi"),
    [
        (0, 99.98),
        (24.3, 100),
        (-4855.95, 4855.95),
        (0, 0.0123),
        (5, 5),
        (0, 0),
        (-1e-7, 3e-7),
        (1e9, 1.0000001e9),
        (17.9, 30.2),
        (0.1, 0.35),
    ],
)
def test_nice_ticks_cover_the_range(lo: float, hi: float) -> None:
    ticks = nice_ticks(lo, hi)
    assert ticks[0] <= lo and ticks[-1] >= hi
    assert 2 <= len(ticks) <= 12
    steps = np.diff(ticks)
    assert np.allclose(steps, steps[0], rtol=1e-6)
    mantissa = steps[0] / 10 ** math.floor(math.log10(steps[0]))
    assert any(math.isclose(mantissa, m, rel_tol=1e-6) for m in (1, 2, 2.5, 5, 10))
    labels = format_ticks(ticks)
    assert len(set(labels)) == len(labels)  # distinguishable


def test_nice_ticks_random_ranges() -> None:
    rng = np.random.default_rng(1)
    for _ in range(300):
        a, b = sorted(rng.normal(0, 10 ** rng.uniform(-3, 5), 2))
        ticks = nice_ticks(a, b)
        assert ticks[0] <= a and ticks[-1] >= b and len(ticks) <= 12


# ---------------------------------------------------------------- size


def test_report_sizes(campaign_html: str, paper_html: str) -> None:
    svgs = re.findall(r"<svg.*?</svg>", campaign_html, flags=re.S)
    # headway and its zoom around the violation, v4, u4, V, two GP channels; one skipped
    assert len(svgs) == 3 * 7 - 1
    assert max(len(s) for s in svgs) < 100_000
    assert len(campaign_html) < 1_500_000
    assert len(paper_html) < 1_500_000


# ---------------------------------------------------------------- the problem's linear analysis


def _analysis_sections() -> list[AnalysisSection]:
    w = np.linspace(-3.0, 2.0, 200)
    svg = line_plot(
        [Series("car 2 / car 1", w, 1.0 / np.sqrt(1.0 + (10.0**w) ** 2))],
        title="|G(j\u03c9)| at v* = 20 m/s",
        x_label="log10 \u03c9 [rad/s]",
        y_label="|G|",
        hlines=[HLine(1.0, "|G| = 1")],
    )
    bad = '<svg xmlns="http://www.w3.org/2000/svg"><script>alert(1)</script></svg>'
    outside = '<svg xmlns="http://www.w3.org/2000/svg"><a href="https://evil.example/">x</a></svg>'
    return [
        AnalysisSection(
            title="String stability " + EVIL,
            text="First paragraph with " + EVIL + ".\n\nSecond & last paragraph.",
            table_header=("v* [m/s]", "Car", "Peak |G|"),
            table_rows=(("20", "car 2", "1.000000"), ("30", EVIL, "0.98")),
            figures=(svg, bad, outside),
        ),
        AnalysisSection("Eigenvalues", "Only text.", (), ()),
    ]


def _analysis_section(dom: ET.Element) -> ET.Element:
    return next(e for e in dom.iter("section") if e.get("id") == "analysis")


def test_analysis_section_renders_valid_and_self_contained() -> None:
    runs = _paper_runs(n=300)
    html = render_paper_report(runs, layout=LAYOUT, analysis=_analysis_sections())
    dom = _parse(html)  # strict: any parse error raises
    section = _analysis_section(dom)
    assert _text(section.find("h2")) == "Linear analysis (python-control)"
    nav = next(e for e in dom.iter("nav"))
    assert "Linear analysis (python-control)" in _text(nav)
    titles = [_text(h) for h in section.iter("h3")]
    assert titles == ["String stability " + EVIL, "Eigenvalues"]
    paragraphs = [_text(p) for p in section.iter("p") if "note" not in p.get("class", "")]
    assert "First paragraph with " + EVIL + "." in paragraphs
    assert "Second & last paragraph." in paragraphs and "Only text." in paragraphs
    table = next(section.iter("table"))
    assert [_text(th) for th in table.iter("th")] == ["v* [m/s]", "Car", "Peak |G|"]
    rows = [[_text(td) for td in tr.iter("td")] for tr in table.iter("tr")][1:]
    assert rows == [["20", "car 2", "1.000000"], ["30", EVIL, "0.98"]]
    assert len(list(section.iter("table"))) == 1  # a section without rows has no table
    svgs = section.findall(".//{http://www.w3.org/2000/svg}svg")
    assert len(svgs) == 1  # the script and the external link were left out, with a note
    notes = [_text(p) for p in section.iter("p") if "note" in p.get("class", "")]
    assert len(notes) == 2 and "<script> element" in notes[0] and "evil.example" in notes[1]
    assert not [e for e in dom.iter() if _local(e.tag) == "script"]
    assert not [e for e in section.iter() if _local(e.tag) == "a"]
    assert EVIL not in html and "alert(1)</script>" not in html


def test_report_without_analysis_has_no_section(paper_dom: ET.Element) -> None:
    assert not [e for e in paper_dom.iter("section") if e.get("id") == "analysis"]
    assert "Linear analysis" not in _text(next(paper_dom.iter("nav")))


def test_analysis_in_summary_json(tmp_path: Path) -> None:
    paths = write_paper_report(
        _paper_runs(n=200), tmp_path, layout=LAYOUT, analysis=_analysis_sections()
    )
    summary = json.loads(paths["summary"].read_text())
    assert [a["title"] for a in summary["analysis"]] == ["String stability " + EVIL, "Eigenvalues"]
    assert summary["analysis"][0]["table_rows"][1] == ["30", EVIL, "0.98"]
    assert "figures" not in summary["analysis"][0]
    assert _analysis_section(_parse(paths["html"].read_text())) is not None


def test_ccc_linear_analysis_renders() -> None:
    """The CCC binding's own sections (python-control on the FMU) in the report."""
    ccc = binding()
    assert ccc.analysis is not None
    sections = list(ccc.analysis(ccc, paper_scenario()))
    dom = _parse(render_paper_report(_paper_runs(n=200), layout=LAYOUT, analysis=sections))
    section = _analysis_section(dom)
    assert len(list(section.iter("h3"))) == 3
    # the Bode curves of the four v* coincide (to a pixel): one panel, not four copies
    assert len(section.findall(".//{http://www.w3.org/2000/svg}svg")) == 1
    assert not [p for p in section.iter("p") if "note" in p.get("class", "")]
    assert "String stable" in _text(section)
