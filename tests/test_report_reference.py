"""A scenario with a reference input u_ref in the run summary and the reports: the filter's
intervention per controlled input (how often and how much u departed from u_ref, and when the
most) in summary.json, the printed table, a campaign's metrics and every report's "Filter
intervention" table, and u_ref drawn beside the input wherever the input is plotted; a run
without a reference input has none of it (its summary.json keeps its layout)."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from lbsc_fmi.binding import load_problem
from lbsc_fmi.cli import main
from lbsc_fmi.experiments import format_phase_table, problem_report, simulate
from lbsc_fmi.master.summary import ACTIVE_TOLERANCE, input_intervention
from lbsc_fmi.report._svg_base import LegendItem, legend
from lbsc_fmi.report.case import render_case
from lbsc_fmi.report.layout import case_layout
from lbsc_fmi.report.svg import Series, line_plot
from lbsc_fmi.verification.campaign.evaluate import _metrics, evaluate
from lbsc_fmi.verification.campaign.tracing import traced_case
from lbsc_fmi.verification.requirements.catalogue import load_catalogue

ROOT = Path(__file__).resolve().parent.parent
HELPER = ROOT / "verification/acc/scenarios/cbf-clf-helper.toml"
AMES = ROOT / "verification/acc/scenarios/ames2014.toml"
F_MAX = 0.3 * 1650.0 * 9.81  # the ACC car's force bounds: -c_d m g <= F_w <= c_a m g
TOLERANCE = ACTIVE_TOLERANCE * 2 * F_MAX
#: the black dashes of u_ref (lbsc_fmi.report.figures.REFERENCE_*)
U_REF_LINE = re.compile(r'<polyline points="[^"]+" fill="none" stroke="#000000" '
                        r'stroke-width="1.6" stroke-linejoin="round" stroke-dasharray="5 3"/>')  # fmt: skip
RAW_FLOAT = re.compile(r"\d\.\d{7,}")  # a number with more digits than the reports print


@pytest.fixture(scope="module")
def acc():
    return load_problem("acc")


@pytest.fixture(scope="module")
def helper(acc):
    """CBF-CLF-Helper's ACC demo (u_ref = F_r(v), 20 s) as published."""
    return acc.load_scenario(HELPER)


@pytest.fixture(scope="module")
def filtered(helper):
    """The demo without its CLF row: a pure safety filter of F_r(v), which keeps u = u_ref
    until the barrier binds (about half the run)."""
    return helper.replace(design=dataclasses.replace(helper.design, clf_row=False))


@pytest.fixture(scope="module")
def unreferenced(acc):
    """A scenario without a reference input (ames2014, shortened)."""
    return acc.load_scenario(AMES).replace(duration=6.0, phases=())


def _expected(traj) -> dict:
    """The intervention figures of F_w, computed here from the record."""
    t = traj["time"]
    change = traj["F_w"] - traj["u_ref_F_w"]  # Gauss-Seidel: the input column is the decision
    np.testing.assert_array_equal(change, traj["intervention_F_w"])
    size = np.abs(change)
    k = int(np.argmax(size))
    return {
        "unit": "N",
        "tolerance": TOLERANCE,
        "steps": len(t),
        "active_steps": int(np.sum(size > TOLERANCE)),
        "active_fraction": float(np.mean(size > TOLERANCE)),
        "mean_abs": float(np.mean(size)),
        "max_abs": float(size[k]),
        "t_max": float(t[k]),
    }


@pytest.mark.parametrize("which", ["helper", "filtered"])
def test_the_summary_states_the_intervention(which, acc, request, tmp_path) -> None:
    scenario = request.getfixturevalue(which)
    result, summary = simulate(scenario, "cbf-clf-qp", tmp_path, problem=acc)
    assert summary.completed and summary.steps == 1000
    d = json.loads((tmp_path / "summary.json").read_text())
    keys = list(d)
    assert keys[keys.index("qp_fallback_steps") + 1] == "intervention"
    assert d["intervention"]["reference_input"] == "problem"
    got = d["intervention"]["inputs"]["F_w"]
    expected = _expected(result.trajectory)
    assert got["tolerance"] == pytest.approx(expected.pop("tolerance"), rel=1e-12)
    assert {k: v for k, v in got.items() if k != "tolerance"} == expected
    assert summary.intervention is not None
    assert summary.intervention.inputs["F_w"].to_dict() == got
    if which == "helper":  # the demo trades its CLF slack against the input cost throughout
        assert got["active_fraction"] == 1.0 and got["t_max"] == 0.0
    else:  # the filter acts only once the barrier binds
        assert 0.3 < got["active_fraction"] < 0.8 and got["t_max"] > 5.0
        free = np.abs(result.trajectory["intervention_F_w"]) <= TOLERANCE
        assert np.all(result.trajectory["time"][free][:100] < got["t_max"])
    table = format_phase_table({"cbf-clf-qp": summary})
    assert "filter intervention (u_ref: problem" in table and "1e-9 (u_max - u_min)" in table
    assert f"{100 * got['active_fraction']:.1f}" in table and f"{got['max_abs']:.4g} N" in table


def test_a_run_without_a_reference_input_keeps_its_summary_layout(
    acc, unreferenced, tmp_path
) -> None:
    result, summary = simulate(unreferenced, "cbf-clf-qp", tmp_path, problem=acc)
    assert summary.completed and summary.intervention is None
    d = json.loads((tmp_path / "summary.json").read_text())
    assert "intervention" not in d
    assert list(d) == list(summary.to_dict())
    assert "filter intervention" not in format_phase_table({"cbf-clf-qp": summary})
    assert "intervention" not in _metrics(result, acc)


def test_the_intervention_rule() -> None:
    t = np.arange(6) * 0.1
    change = np.array([0.0, 2e-9, -3.0, np.nan, 3.0, 1.0])
    i = input_intervention(t, change, -1.0, 1.0, np.zeros(6), "N")
    assert i.tolerance == 2e-9 and i.steps == 5 and i.active_steps == 3  # 2e-9 is not above
    assert i.active_fraction == 0.6 and i.max_abs == 3.0 and i.t_max == 0.2  # the first max
    assert i.mean_abs == pytest.approx(7.000000002 / 5)
    # an input without two finite bounds: the largest |u_ref| (at least 1) is the range
    unbounded = input_intervention(t, change, -np.inf, 1.0, np.full(6, -50.0), "N")
    assert unbounded.tolerance == pytest.approx(50e-9, rel=1e-15)
    assert input_intervention(t, change, 0.0, np.inf, np.zeros(6), "").tolerance == 1e-9
    # never departing from u_ref: no time of the max
    quiet = input_intervention(t, np.zeros(6), -1.0, 1.0, np.zeros(6), "N")
    assert quiet.active_fraction == 0.0 and quiet.max_abs == 0.0 and quiet.t_max is None
    nothing = input_intervention(t[:0], change[:0], -1.0, 1.0, np.zeros(0), "N")
    assert (nothing.steps, nothing.active_fraction, nothing.t_max) == (0, None, None)


def test_a_reference_line_has_its_own_colour_and_dashes() -> None:
    svg = line_plot(
        [
            Series("u", [0, 1, 2], [0.0, 1.0, 0.5], 1),
            Series("u_ref (signal)", [0, 1, 2], [0.2, 0.2, 0.2], 1, 1.6, "#000000", "5 3"),
        ],
        title="t",
        x_label="t [s]",
        y_label="u [N]",
    )
    assert (
        'stroke="#D55E00" stroke-width="1.5" stroke-linejoin="round" stroke-dasharray="7 3"' in svg
    )
    assert U_REF_LINE.search(svg) and ">u_ref (signal)</text>" in svg
    parts, _ = legend([LegendItem("u_ref", 1, "line", "#000000", "")], 0.0, 500.0, 0.0)
    assert 'stroke="#000000" stroke-width="2"/>' in parts[0]  # "" overrides to solid


def _intervention_table(page: str) -> str:
    start = page.index("<h2>Filter intervention</h2>")
    return page[start : page.index("</section>", start)]


def test_the_reproduction_report_draws_u_ref_and_tables_the_intervention(
    acc, filtered, tmp_path
) -> None:
    found = problem_report(tmp_path, problem=acc, scenario=filtered)
    page = Path(found["files"]["html"]).read_text(encoding="utf-8")
    summaries = found["summaries"]
    # u_ref beside F_w in each controller's panel, with its legend entry
    assert len(U_REF_LINE.findall(page)) == len(summaries) == 5
    assert page.count(">u_ref (problem)</text>") == 5
    assert "Black dashes: the reference input u_ref (problem)" in page
    # the table: one row per controller, numbers as the report prints them
    assert '<a href="#intervention">Filter intervention</a>' in page
    table = _intervention_table(page)
    assert not RAW_FLOAT.search(table), table
    rows = re.findall(r"<tr><th scope=\"row\">([^<]+?)(?:&nbsp;\*)?</th>", table)
    assert rows == list(summaries)
    lbsc = summaries["lbsc"].intervention.inputs["F_w"]
    assert f"{100 * lbsc.active_fraction:.1f} %" in table
    assert f"{lbsc.mean_abs:.0f} N" in table and f"{lbsc.max_abs:.0f} N" in table
    assert f">{lbsc.t_max:g}</td>" in table
    assert "gpas&nbsp;*" in table and "Solved no QP" in table  # gpas does not use u_ref
    assert "10\u207b\u2079 \u00d7 (u_max \u2212 u_min) (F_w: 9.71e-06 N)" in table
    # summary.json: the runs' figures as simulate writes them
    data = json.loads(Path(found["files"]["summary"]).read_text())
    assert data["controllers"]["lbsc"]["intervention"]["inputs"]["F_w"] == lbsc.to_dict()


def test_a_report_without_a_reference_input_has_neither(acc, unreferenced, tmp_path) -> None:
    found = problem_report(tmp_path, problem=acc, scenario=unreferenced)
    page = Path(found["files"]["html"]).read_text(encoding="utf-8")
    assert "u_ref" not in page and "Filter intervention" not in page
    assert not U_REF_LINE.search(page)
    data = json.loads(Path(found["files"]["summary"]).read_text())
    assert all("intervention" not in s for s in data["controllers"].values())


def test_a_case_page_draws_u_ref_and_tables_the_intervention(acc, filtered) -> None:
    catalogue = load_catalogue(None, acc)
    outcome, result = evaluate(filtered, "lbsc", catalogue, binding=acc)
    figures = outcome.metrics["intervention"]["inputs"]["F_w"]
    expected = _expected(result.trajectory)
    assert figures["tolerance"] == pytest.approx(expected.pop("tolerance"), rel=1e-12)
    assert {k: v for k, v in figures.items() if k != "tolerance"} == expected
    assert figures["active_fraction"] > 0.3
    case = traced_case(outcome, result, filtered, "the test's", acc, catalogue)
    assert {"u_ref_F_w", "intervention_F_w"} <= case.columns.keys()
    page = render_case(case, catalogue, {}, layout=case_layout(acc, case), binding=acc)
    assert len(U_REF_LINE.findall(page)) == 1 and ">u_ref (problem)</text>" in page
    start = page.index("<h2>Filter intervention</h2>")
    table = page[start : page.index("</p>", start)]
    assert not RAW_FLOAT.search(table)
    assert f"{100 * figures['active_fraction']:.1f} %" in table
    assert f"{figures['max_abs']:.0f} N" in table


def test_a_campaign_with_a_reference_input(tmp_path, capsys) -> None:
    campaign = tmp_path / "campaign.toml"
    campaign.write_text(
        f"""schema = "lbsc-fmi/campaign/1"
name = "helper-quick"
problem = "acc"
base = {json.dumps(str(HELPER))}
seed = 3
examples = 2

[space]
duration = 6.0

[space.parameters]
v_init = [15.0, 25.0]
z_init = [60.0, 120.0]

[space.exogenous.v_lead]
initial = [10.0, 25.0]
values = [5.0, 30.0]
rate = [0.2, 2.0]
segments = [1, 3]
"""
    )
    out = tmp_path / "verify"
    code = main(
        ["verify", "--problem", "acc", "--campaign", str(campaign), "--controller", "cbf-clf-qp",
         "--workers", "1", "--no-progress", "--no-compare", "--accept-inconclusive",
         "--out", str(out)]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().out
    page = (out / "report.html").read_text(encoding="utf-8")
    cases = page.count('<article class="case"')
    assert cases >= 1
    assert page.count("<h4>Filter intervention</h4>") == cases
    assert len(U_REF_LINE.findall(page)) == cases
    assert "time of the max [s]" in page  # the metrics' intervention, named for the reader
