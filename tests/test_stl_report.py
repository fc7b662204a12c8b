"""The reports of STL requirements (issue 20, item 2): each formula shown as written (escaped,
monospace) beside its statement, and for every traced case of an STL requirement the
formula's robustness over time, drawn from the trajectory kept from the evaluation, above the
signals it reads; its value at t = 0 is the margin the campaign stored."""

from __future__ import annotations

import json
import re
import sqlite3

import numpy as np
import pytest
from markupsafe import escape
from quick_campaign import quick_campaign

from lbsc_fmi.problems.ccc import binding
from lbsc_fmi.report.campaign import campaign_context
from lbsc_fmi.report.case import render_case
from lbsc_fmi.report.layout import case_layout
from lbsc_fmi.report.stl import node_text, stl_requirements
from lbsc_fmi.verification.campaign.tracing import JudgedCase, worst
from lbsc_fmi.verification.requirements.catalogue import load_catalogue
from lbsc_fmi.verification.requirements.monitors.temporal import signal_names
from lbsc_fmi.verification.requirements.stl import parse_formula
from lbsc_fmi.verification.results.kept import read_kept, stl_signals

CCC = binding()
CATALOGUE = load_catalogue(None, CCC)
STL = stl_requirements(CATALOGUE)
ROBUSTNESS_TITLE = "robustness \u03c1 of the formula over time"


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory):
    """A real small campaign (6 scenarios of 20 s: STL-RECOVER looks 10 s ahead) and its
    report, with the margins the result store holds."""
    out = tmp_path_factory.mktemp("stl") / "c"
    report, html = quick_campaign(out)
    with sqlite3.connect(out / "results.sqlite") as db:
        stored = {
            key: json.loads(text)["margins"]
            for key, text in db.execute("SELECT key, outcome FROM outcomes")
        }
    return report, html, stored, out


def _sections(html: str) -> dict[str, dict[str, str]]:
    """Case key -> {STL requirement id -> its section} in a campaign report."""
    out: dict[str, dict[str, str]] = {}
    for article in re.findall(r'<article class="case".*?</article>', html, flags=re.S):
        key = re.search(r"key <code>(\w+)</code>", article).group(1)  # type: ignore[union-attr]
        found = re.findall(
            r'(<section class="stl-view"[^>]*data-requirement="([^"]+)".*?</section>)',
            article,
            flags=re.S,
        )
        out[key] = {rid: section for section, rid in found}
    return out


def _rho0(section: str) -> float:
    match = re.search(r'data-rho0="([^"]+)"', section)
    assert match, section[:300]
    return float(match.group(1))


def test_the_catalogue_has_stl_requirements_to_report():
    assert {r.id for r in STL} >= {"STL-H1", "STL-RECOVER", "STL-BRAKE"}
    assert any("<" in r.params.formula for r in STL)  # the escaping below is tested


def test_the_formulas_are_shown_as_written_and_escaped(campaign):
    _, html, _, _ = campaign
    requirements = re.search(r'<section id="requirements">.*?</section>', html, re.S)
    assert requirements
    for r in STL:
        row = re.search(rf'<tr id="req-{r.id}">.*?</tr>', requirements.group(0), re.S)
        assert row, r.id
        assert f"<code>{escape(r.params.formula)}</code>" in row.group(0), r.id
        assert r.statement.split()[0] in row.group(0)  # beside its statement
    assert "<= -2" not in html and "&lt;= -2" in html  # never raw, anywhere (SVG text too)
    # one in each STL requirement's row and each STL section, none for another requirement
    sections = sum(len(s) for s in _sections(html).values())
    assert html.count('<p class="formula">') == len(STL) + sections


def test_every_stl_worst_case_draws_its_robustness_from_the_stored_margin(campaign):
    report, html, stored, _ = campaign
    sections = _sections(html)
    traced = {case.outcome.key: case for case in report.traced}
    drawn = 0
    for r in STL:
        least = worst(report.scenarios, r.id)
        assert least is not None, r.id
        if least.key not in traced:
            continue  # beyond MAX_TRACED: not drawn
        section = sections[least.key].get(r.id)
        assert section is not None, f"{r.id}: its worst case {least.key} has no robustness plot"
        assert f"{r.id}: {ROBUSTNESS_TITLE}" in section
        assert "\u03c1 = 0" in section and "the sample deciding \u03c1(0)" in section
        for name in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", r.params.formula):
            if name in signal_names(CCC):
                assert f"{name}, read by {r.id}" in section  # beside the signals it reads
        assert _rho0(section) == pytest.approx(stored[least.key][r.id], abs=1e-9)
        drawn += 1
    assert drawn >= 2, "the quick campaign traces the worst case of STL requirements"
    # every section drawn (a violating case, not only worst ones) holds its stored margin
    checked = [(k, rid, s) for k, views in sections.items() for rid, s in views.items()]
    assert len(checked) >= drawn
    for key, rid, section in checked:
        assert _rho0(section) == pytest.approx(stored[key][rid], abs=1e-9), (key, rid)


def test_the_robustness_comes_from_the_kept_trajectory(campaign):
    report, _, stored, out = campaign
    context = campaign_context(report)
    views = [(case, v) for case in context["traced"] for v in case.stl]
    assert views
    for case, view in views:
        assert view.at_start is not None and view.figures[0].svg
        assert view.at_start == pytest.approx(stored[case.outcome.key][view.id], abs=1e-9)
    needed = set(stl_signals(CATALOGUE, CCC))
    assert {"true_h1", "a3", "a4"} <= needed
    for case in report.traced:
        assert isinstance(case, JudgedCase) and case.catalogue is not None
        kept = read_kept(out / "traces", case.outcome.key)
        assert kept is not None and needed <= kept.keys()  # so the report did not re-run it
        assert kept.keys() == case.columns.keys()
        assert all(np.array_equal(kept[k], case.columns[k], equal_nan=True) for k in kept)


def test_the_case_page_shows_formulas_and_robustness(campaign):
    report, _, stored, _ = campaign
    case = next(c for c in report.traced if any(r.id in c.outcome.margins for r in STL))
    page = render_case(case, CATALOGUE, {}, layout=case_layout(CCC, case), binding=CCC)
    margins = re.search(r'<table class="margins">.*?</table>', page, re.S)
    assert margins
    for r in STL:
        assert f"<code>{escape(r.params.formula)}</code>" in margins.group(0)
        section = re.search(
            rf'<section class="stl-view" id="case-stl-{r.id}".*?</section>', page, re.S
        )
        if case.outcome.margins.get(r.id) is None:
            continue
        assert section, r.id
        assert f"{r.id}: {ROBUSTNESS_TITLE}" in section.group(0)
        assert _rho0(section.group(0)) == pytest.approx(stored[case.outcome.key][r.id], abs=1e-9)


@pytest.mark.parametrize("formula", [r.params.formula for r in STL])
def test_a_subformula_written_out_again_parses_to_itself(formula):
    names = signal_names(CCC)
    tree = parse_formula(formula, names)
    assert parse_formula(node_text(tree), names) == tree
