"""The campaign report's traced cases and a replayed case's page, as a reviewer reads them: each
violated requirement marked on the plot of the signal it judges (at its worst instant where it
is known), a two-sided bound far from the samples left off the axis, a controller without a GP
said to have none, data numbers rounded (summary.json keeps every digit), the worst case of
every requirement violated in its envelope listed, and the case's scenario printed."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from quick_campaign import quick_campaign
from test_report import PAPER

from lbsc_fmi.problems.ccc import binding
from lbsc_fmi.report.figures import NO_GP
from lbsc_fmi.report.html import _scalar
from lbsc_fmi.report.judged import GP_PLOTS, judged_column
from lbsc_fmi.report.layout import ReportLayout, case_layout, report_layout
from lbsc_fmi.report.safety import safety_figures
from lbsc_fmi.report.traced import learns
from lbsc_fmi.report.worst_cases import MAX_TRACED, worst_cases
from lbsc_fmi.verification.requirements.catalogue import load_catalogue
from lbsc_fmi.verification.results.outcomes import (
    CampaignReport,
    ScenarioOutcome,
    ScenarioVerdict,
)

CCC = binding()
CATALOGUE = load_catalogue(None, CCC)
MARK = re.compile(r'<g class="requirement-mark" data-requirement="([^"]+)" data-margin="([^"]+)"')


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[CampaignReport, str, Path]:
    """A real small campaign of cbf-clf-qp (it violates the CLF decay and the comfort
    requirements) and its report."""
    out = tmp_path_factory.mktemp("pages") / "c"
    report, html = quick_campaign(out)
    return report, html, out


def _articles(html: str) -> dict[str, str]:
    """Case key -> its article in a campaign report."""
    out = {}
    for article in re.findall(r'<article class="case".*?</article>', html, flags=re.S):
        out[re.search(r"key <code>(\w+)</code>", article).group(1)] = article  # type: ignore[union-attr]
    return out


def _marked(page: str) -> dict[str, list[tuple[str, float, str]]]:
    """Requirement id -> (title of the plot, margin, the mark's tag) of each mark on a page."""
    out: dict[str, list[tuple[str, float, str]]] = {}
    for svg in re.findall(r"<svg.*?</svg>", page, flags=re.S):
        title = re.search(r"<title>(.*?)</title>", svg, re.S).group(1)  # type: ignore[union-attr]
        for tag in re.findall(r'<g class="requirement-mark"[^>]*>', svg):
            ids, margin = MARK.match(tag).groups()  # type: ignore[union-attr]
            for rid in ids.split():
                out.setdefault(rid, []).append((title, float(margin), tag))
    return out


def _expected(outcome: ScenarioOutcome, layout: ReportLayout | None) -> dict[str, str]:
    """Requirement id -> the title of the plot its violation is marked on."""
    assert layout is not None
    titles = {spec.column: spec.title for spec in layout.traced}
    out = {}
    for req in CATALOGUE.requirement:
        if outcome.verdicts.get(req.id) != ScenarioVerdict.FAIL:
            continue
        column = judged_column(req, layout)
        if column is not None and column != GP_PLOTS:  # cbf-clf-qp: no GP plot
            out[req.id] = titles[column]
    return out


def test_each_violation_is_marked_on_the_plot_it_judges(campaign) -> None:
    report, html, _ = campaign
    articles = _articles(html)
    seen: set[str] = set()
    for case in report.traced:
        layout = case_layout(CCC, case)
        marked = _marked(articles[case.outcome.key])
        expected = _expected(case.outcome, layout)
        assert set(marked) == set(expected), case.outcome.name
        for rid, title in expected.items():
            assert [t for t, _m, _tag in marked[rid]] == [title], rid  # that plot, once
            assert marked[rid][0][1] == pytest.approx(case.outcome.margins[rid], rel=1e-5)
        seen |= set(expected)
    # beyond the barriers: the CLF's decay on V, the wheel force's jumps on u4
    assert {"STB-CLF", "COMF-CHATTER"} <= seen, seen


def test_the_replayed_case_marks_each_violation_at_its_instant(campaign, tmp_path: Path) -> None:
    report, _, out = campaign
    case = next(c for c in report.traced if c.outcome.verdicts.get("STB-CLF") == "fail")
    replay = subprocess.run(
        [sys.executable, "-m", "lbsc_fmi.cli", "replay", str(out / case.outcome.replay_file),
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    times = dict(
        re.findall(r"^\s+(\S+)\s+fail\s+margin \S+ \S+ at t = (\S+) s", replay.stdout, re.M)
    )
    assert "STB-CLF" in times, replay.stdout
    page = (tmp_path / "case.html").read_text()
    marked = _marked(page)
    expected = _expected(case.outcome, case_layout(CCC, case))
    assert set(marked) == set(expected)
    for rid in expected:
        (_title, _margin, tag), *_ = marked[rid]
        found = re.search(r'data-time="([^"]+)"', tag)
        assert found and float(found.group(1)) == pytest.approx(float(times[rid]), abs=1e-3), rid
    # the scenario's parameters are on the page itself, not in a collapsed section
    assert "<details" not in page
    data = re.search(r'<section class="case-data" id="scenario-data">.*?</section>', page, re.S)
    assert (
        data
        and "plant \u203a M" in data.group(0)
        and "design \u203a GP \u203a window" in data.group(0)
    )


def test_a_far_bound_is_left_off_so_a_shallow_violation_shows() -> None:
    t = np.arange(5000) * 0.02
    near = 25.0 + 10 * np.exp(-t / 5) - 0.35 * np.exp(-(((t - 26.3) / 2) ** 2))  # dips to -0.35
    bounds = {"min": 25.0, "max": 100.0}

    def ticks(y: np.ndarray) -> tuple[list[float], str]:
        fig = safety_figures("Headway", {"run": {"time": t, "headway": y}}, "headway",
                             "headway [m]", bounds, zoom=False)[0]  # fmt: skip
        labels = re.findall(r'<g class="y-tick"><text [^>]*>([^<]*)</text>', fig.svg or "")
        return [float(v.replace("\u2212", "-")) for v in labels], fig.caption

    y, caption = ticks(near)
    assert max(y) < 100 and min(y) <= near.min()
    assert 0.35 / (max(y) - min(y)) > 0.01  # a tenth of a pixel on the 25-100 m axis, not here
    assert "max bound 100 m lies far from every sample" in caption
    y, caption = ticks(60 + 35 * np.sin(t / 9))  # 25 .. 95 m: both bounds near
    assert max(y) >= 100 and "lies far" not in caption


def test_a_controller_without_a_gp_is_said_to_have_none(campaign) -> None:
    _, html, _ = campaign
    assert NO_GP in html and "NaN throughout" not in html
    assert not learns("cbf-clf-qp", PAPER)
    assert learns("lbsc", PAPER) and learns("lbsc-n", PAPER) and learns("gpas", PAPER)
    assert learns("someone-elses", PAPER)  # not built here: its record has to say


def test_data_numbers_are_rounded_and_the_json_keeps_them(campaign) -> None:
    assert (_scalar(7.172510548849372), _scalar(1650.0), _scalar(0.015)) == (
        "7.173",
        "1650",
        "0.015",
    )
    assert _scalar(-2.5e-7) == "\u22122.500e-07"
    _, html, out = campaign
    data = "".join(re.findall(r'<section class="case-data">.*?</section>', html, re.S))
    numbers = re.findall(r"(?<![\w.])\d+\.\d+", re.sub(r"<[^>]*>", " ", data))
    significant = [len(n.replace(".", "").lstrip("0")) for n in numbers]
    assert numbers and max(significant) <= 4, numbers  # 7.173, not 7.172510548849372
    summary = json.loads((out / "summary.json").read_text())
    digits = [v for c in summary["counterexamples"] for v in c["margins"].values() if v]
    assert any(len(repr(v)) > 12 for v in digits)  # full precision there


def test_the_worst_case_of_every_violated_requirement_is_listed(campaign) -> None:
    report, html, _ = campaign
    rows = worst_cases(report)
    violated = {rid for rid, _k, _n in report.in_envelope_violations}
    assert violated and {rid for w in rows for rid in w.requirements} == violated
    assert len({w.outcome.key for w in rows}) == len(rows)  # one row per scenario
    table = re.search(r'<table class="worst-cases">.*?</table>', html, re.S)
    assert table
    found = dict(re.findall(r'<tr data-key="(\w+)">(.*?)</tr>', table.group(0), re.S))
    traced = {c.outcome.key: i for i, c in enumerate(report.traced, start=1)}
    for w in rows:
        row = found[w.outcome.key]
        for rid in w.requirements:
            assert f'href="#req-{rid}"' in row
        if w.outcome.key in traced:
            assert f'href="#case-{traced[w.outcome.key]}"' in row
        else:
            assert "lbsc-fmi replay" in row
    # the violated requirements' worst cases are traced before the holding ones' (within the
    # cap), whatever their monitor: a comfort requirement's too
    if len(rows) <= MAX_TRACED:
        assert all(w.outcome.key in traced for w in rows)


def test_the_layout_judges_every_signal_monitor() -> None:
    layout = report_layout(CCC, PAPER)
    by_id = {r.id: judged_column(r, layout) for r in CATALOGUE.requirement}
    assert by_id["SAF-H1"] == by_id["SAF-H2"] == "headway"
    assert by_id["STB-CLF"] == layout.clf.column
    assert by_id["COMF-CHATTER"] == by_id["COMF-JERK"] == "u4"
    assert by_id["GP-COV"] == GP_PLOTS
    assert by_id["RT-BUDGET"] is None and by_id["STL-H1"] is None  # no signal / its own plots


def test_a_gp_coverage_violation_is_marked_on_every_gp_plot() -> None:
    import dataclasses

    from test_report import _columns, _outcome

    from lbsc_fmi.report.judged import requirement_marks
    from lbsc_fmi.report.traced import trace_figures
    from lbsc_fmi.verification.results.outcomes import TracedCase

    outcome = dataclasses.replace(
        _outcome(1, "failed"),
        controller="lbsc",
        margins={"GP-COV": -0.04},
        verdicts={"GP-COV": ScenarioVerdict.FAIL},
    )
    layout = report_layout(CCC, PAPER)
    columns = _columns(600, 1)
    marks = requirement_marks(outcome, CATALOGUE, layout, columns, {})
    assert [m.label for m in marks[GP_PLOTS]] == ["GP-COV violated: \u22120.0400 (over the run)"]
    case = TracedCase(outcome, columns, PAPER, "a GP-COV counterexample")
    figures = trace_figures(case, layout, "lbsc", marks=marks)
    gp = [f for f in figures if f.title.startswith("GP of")]
    assert len(gp) == 2 and all('data-requirement="GP-COV"' in (f.svg or "") for f in gp)
    assert not any('data-requirement="GP-COV"' in (f.svg or "") for f in figures if f not in gp)
